# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Residuals, scales, noise floors and errors shared by every part of the gap diagnosis.

Definitions (used by the candidate fits, the acceptance rule and the report alike):

residual
    ``r_c(t) = m_c(t) - p_c(t) - b_c`` for every channel ``c`` that both the measured trace ``m``
    and the predicted trace ``p`` carry. ``b_c`` is the channel's constant sensor bias, a
    nuisance estimated as the mean of ``m_c - p_c`` over the valid samples of the whole
    recording (the least-squares estimate of a constant offset; a quiet pre-event window is
    often too short to beat it). Samples where either side is NaN are masked (``NaN`` in
    ``R``) and left out of every statistic.
channel scale
    ``s_c = max(RMS(m_c - mean m_c), floor_c)``: the size of the channel's dynamic part. The
    floor is ``max(3 * noise_c, f_c)`` so that a channel that sees only noise (the yaw rate of a
    model without yaw) does not blow up, with ``f_c`` below the resolution of any sensor of its
    kind: 1e-3 m/s^2 or rad/s for accelerometers and gyroscopes, 1e-6 m for displacements and
    travel (an LVDT or an encoder resolves a micrometre; a wheel's whole motion in a drop test
    is about a millimetre).
noise floor
    ``n_c``: the white-noise standard deviation of the measured channel, from the median
    absolute deviation of its third differences (``var(diff^3 e) = 20 var(e)`` for white
    ``e``), which the smooth 1 kHz vehicle motion hardly touches and transients cannot inflate;
    raised to the channel's standard deviation while the vehicle is still at rest (the quiet
    window before the road or the forces first change) where a recording has one, which
    catches coloured noise and drift that differences miss (:func:`trace_noise`).
NRMSE
    per channel ``RMS(r_c) / s_c``; overall the mean over the *active* channels, those whose
    dynamic RMS exceeds three noise floors in the recording or in another recording of the same
    diagnosis (every channel when none is active; :func:`shared_active`). The same
    measured trace gives the same channel set and scales for every model compared on it.

:func:`body_channels` adds heave, roll and pitch accelerations reconstructed by least squares
from the four sprung accelerometers (``body_heave`` m/s^2, ``body_roll`` and ``body_pitch``
rad/s^2, pitch nose down +).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ride7dof_ros.core.model import RideModel
from ride7dof_ros.core.sensors import CHANNELS, DISPLACEMENT_KINDS, SPRUNG_CHANNELS
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.errors import DiagnosisError

#: Names of the reconstructed body channels of :func:`body_channels`.
BODY_CHANNELS = ('body_heave', 'body_roll', 'body_pitch')
#: Absolute lower bound of the scale of an acceleration or angular-rate channel (m/s^2, rad/s).
SCALE_FLOOR = 1e-3
#: Absolute lower bound of the scale of a displacement or travel channel (m).
DISPLACEMENT_SCALE_FLOOR = 1e-6
#: A channel is active when its dynamic RMS exceeds this many noise floors.
ACTIVE_FACTOR = 3.0
#: The quiet window ends this long before the road or the forces first change (s).
QUIET_MARGIN = 0.05
#: Shortest quiet window worth a noise estimate (s).
QUIET_MIN = 0.3
#: Largest distance of a quantised sample from its lattice, in steps (float rounding of a
#: scaled count is ~1e-12 of a step; an interpolated signal is off by up to half a step).
LATTICE_TOLERANCE = 1e-3


def common_channels(measured: Trace, predicted: Trace,
                    channels: Sequence[str] | None = None) -> tuple[str, ...]:
    """
    Return the channels both traces carry, in :data:`CHANNELS` order then any others.

    Raises
    ------
    DiagnosisError
        When the traces differ in length or share no channel.
    """
    if len(measured.time) != len(predicted.time):
        raise DiagnosisError(f'measured and predicted traces differ in length: '
                             f'{len(measured.time)} and {len(predicted.time)} samples')
    if channels is None:
        order = list(CHANNELS) + sorted(set(measured.channels) - set(CHANNELS))
        channels = [c for c in order if c in measured.channels and c in predicted.channels]
    else:
        missing = [c for c in channels
                   if c not in measured.channels or c not in predicted.channels]
        if missing:
            raise DiagnosisError(f'channels {", ".join(missing)} are not in both traces')
    if not channels:
        raise DiagnosisError('measured and predicted traces share no channel')
    return tuple(channels)


def residual_matrix(measured: np.ndarray, predicted: np.ndarray) -> np.ndarray:
    """
    Return ``measured - predicted`` with each column's mean removed, NaN where either is NaN.

    Parameters
    ----------
    measured, predicted : ndarray, shape (N, C)
    """
    diff = np.asarray(measured, dtype=float) - np.asarray(predicted, dtype=float)
    valid = np.isfinite(diff)
    count = np.maximum(valid.sum(axis=0), 1)
    bias = np.where(valid, diff, 0.0).sum(axis=0) / count
    return np.where(valid, diff - bias, np.nan)


def residuals(measured: Trace, predicted: Trace,
              channels: Sequence[str] | None = None) -> tuple[tuple[str, ...], np.ndarray]:
    """
    Return the bias-free residual ``measured - predicted`` per common channel.

    Parameters
    ----------
    measured, predicted : Trace
        Traces of the same test with the same samples.
    channels : sequence of str, optional
        Channels to use; by default every channel both carry.

    Returns
    -------
    names : tuple of str
        The channels, in column order.
    R : ndarray, shape (N, C)
        Residuals with each channel's constant offset (sensor bias) removed; NaN where a
        sample of either trace is NaN.
    """
    names = common_channels(measured, predicted, channels)
    return names, residual_matrix(measured.matrix(names), predicted.matrix(names))


def quantum(values: np.ndarray) -> float:
    """
    Return the step of a quantised signal (an encoder's count), 0 when it is not quantised.

    The smallest spacing of its distinct values, when every finite sample lies on that
    lattice (within :data:`LATTICE_TOLERANCE` of a step) and the signal spans at least a few
    steps.
    """
    finite = np.asarray(values, dtype=float)
    finite = finite[np.isfinite(finite)]
    levels = np.unique(finite)
    if finite.size < 8 or levels.size < 3:
        return 0.0
    gaps = np.diff(levels)
    span = float(levels[-1] - levels[0])
    gaps = gaps[gaps > 1e-9 * span]
    if gaps.size == 0:
        return 0.0
    step = float(gaps.min())
    if span / step > 1e6:
        return 0.0  # a continuum of values, not counts
    units = (finite - levels[0]) / step
    if np.max(np.abs(units - np.round(units))) > LATTICE_TOLERANCE:
        return 0.0
    return step


def noise_std(values: np.ndarray) -> np.ndarray:
    """
    Return the white-noise std of each column of ``values`` (N, C) from third differences.

    NaN samples are dropped column by column; a column with fewer than 8 valid samples gets 0.
    A quantised column (:func:`quantum`) has at least the quantisation noise ``q / sqrt(12)``:
    counts that hardly change between samples would otherwise give a noise of 0.
    """
    values = np.atleast_2d(np.asarray(values, dtype=float).T).T
    out = np.zeros(values.shape[1])
    for j in range(values.shape[1]):
        d3 = np.diff(values[:, j], 3)
        d3 = d3[np.isfinite(d3)]
        if d3.size >= 8:
            out[j] = 1.4826 * np.median(np.abs(d3 - np.median(d3))) / np.sqrt(20.0)
        out[j] = max(out[j], quantum(values[:, j]) / np.sqrt(12.0))
    return out


def quiet_slice(trace: Trace) -> slice | None:
    """
    Return the samples before the road or the actuator forces first change, or None.

    The replay starts the model at rest on the first road heights, so before anything excites
    the vehicle the sensors see their noise only: its whole spectrum, coloured or not. The window
    ends :data:`QUIET_MARGIN` before the first change and must last :data:`QUIET_MIN`, else the
    result is None. None also when the inputs never change: then nothing says the vehicle is at
    rest.
    """
    moved = (np.any(np.abs(trace.road - trace.road[0]) > 1e-6, axis=1)
             | np.any(trace.forces != trace.forces[0], axis=1))
    if not moved.any():
        return None  # nothing ever excites it: no sign that the vehicle is at rest
    first = int(np.argmax(moved))
    end = int(np.searchsorted(trace.time, trace.time[first] - QUIET_MARGIN))
    if end < 2 or trace.time[end - 1] - trace.time[0] < QUIET_MIN:
        return None
    return slice(0, end)


def variance_terms(values: np.ndarray) -> tuple[float, float]:
    """
    Return what a finite, correlated sample does to its variance estimate.

    For a stationary series of ``N`` samples with autocorrelation ``rho_k`` (Bartlett's
    formulas): the share of the variance the removed sample mean takes,
    ``(1 + 2 sum (1 - k/N) rho_k) / N`` (``1/N`` for white noise, more for coloured noise, whose
    slow part a short window's mean absorbs), and the relative standard error of the variance
    estimate, ``sqrt(2 (1 + 2 sum (1 - k/N) rho_k^2) / N)``. The sums run up to the first lag
    at which the estimated autocorrelation is no longer positive (beyond it the estimate is
    mostly its own noise). NaN samples are dropped; fewer than 8 valid samples give ``(0, inf)``.
    """
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    n = x.size
    if n < 8:
        return 0.0, float('inf')
    x = x - x.mean()
    spectrum = np.fft.rfft(x, 2 * n)
    acf = np.fft.irfft(spectrum * np.conj(spectrum))[:n]
    if acf[0] <= 0.0:
        return 0.0, float('inf')
    acf = acf / acf[0]
    stop = int(np.argmax(acf[1:] <= 0.0)) + 1 if np.any(acf[1:] <= 0.0) else n
    lags = np.arange(1, stop)
    taper = 1.0 - lags / n
    mean_share = (1.0 + 2.0 * float(np.sum(taper * acf[lags]))) / n
    relative = np.sqrt(2.0 * (1.0 + 2.0 * float(np.sum(taper * acf[lags] ** 2))) / n)
    return min(mean_share, 0.5), float(relative)


def _quiet_spread(trace: Trace, names: Sequence[str]) -> tuple[np.ndarray, np.ndarray] | None:
    """
    Return the quiet window's std per channel and the relative standard error of its variance.

    The std is corrected for the window's own mean, which takes a share of the variance
    (:func:`variance_terms`) that the whole recording's bias estimate does not. None without a
    quiet window; a channel with fewer than 8 valid samples there gets a std of 0 and an
    infinite error.
    """
    quiet = quiet_slice(trace)
    if quiet is None:
        return None
    rest = trace.matrix(tuple(names))[quiet]
    spread = np.zeros(rest.shape[1])
    error = np.full(rest.shape[1], np.inf)
    for j in range(rest.shape[1]):
        column = rest[:, j]
        column = column[np.isfinite(column)]
        if column.size < 8:
            continue
        share, error[j] = variance_terms(column)
        spread[j] = np.std(column) / np.sqrt(1.0 - share)
    return spread, error


#: Relative standard error of the white-noise variance of :func:`noise_std` times ``sqrt(N)``:
#: a MAD has 1.36/N the relative variance of its std for Gaussian samples, four times that for
#: the variance, and third differences are correlated (``1 + 2 sum rho^2 = 2.31``):
#: ``sqrt(4 * 1.36 * 2.31)``.
WHITE_ERROR = 3.55


def trace_noise(measured: Trace, names: Sequence[str],
                peers: Sequence[Trace] = ()) -> np.ndarray:
    """
    Return the noise std of the named channels of a measured trace (channel units).

    The white-noise estimate of :func:`noise_std`, raised to the standard deviation of the
    channel over the quiet window of :func:`quiet_slice`, so that coloured noise and drift (an
    acquisition filter, a wandering bias) count as noise too. A recording without a quiet window
    (a random road from the first sample) borrows, per channel, the median ratio of quiet spread
    to white estimate of the ``peers`` that have one: the same sensors, the same colour.
    """
    return noise_estimate(measured, names, peers)[0]


def noise_estimate(measured: Trace, names: Sequence[str], peers: Sequence[Trace] = ()
                   ) -> tuple[np.ndarray, np.ndarray, tuple[int, ...]]:
    """
    Return the noise std of :func:`trace_noise`, how uncertain it is and where it comes from.

    Per channel, the relative standard error of the noise *variance*: that of the quiet
    window's variance (:func:`variance_terms`) when the recording has one, else the median of
    the peers' it borrowed from, else that of the white estimate (:data:`WHITE_ERROR` over
    ``sqrt(N)``). The third item lists the indices in ``peers`` of the recordings borrowed from
    (empty for a recording with its own quiet window): their errors are this one's too.
    """
    names = tuple(names)
    values = measured.matrix(names)
    noise = noise_std(values)
    white_error = np.full(len(names), WHITE_ERROR / np.sqrt(max(len(values), 1)))
    own = _quiet_spread(measured, names)
    if own is not None:
        spread, error = own
        # A channel the quiet window does not show (a dropout) keeps the white estimate's error.
        return np.maximum(noise, spread), np.where(np.isfinite(error), error, white_error), ()
    ratios, errors, sources = [], [], []
    for k, peer in enumerate(peers):
        if peer is measured or not all(name in peer.channels for name in names):
            continue
        peer_spread = _quiet_spread(peer, names)
        if peer_spread is not None:
            white = noise_std(peer.matrix(names))
            ratios.append(np.where(white > 0, peer_spread[0] / np.where(white > 0, white, 1),
                                   1.0))
            errors.append(peer_spread[1])
            sources.append(k)
    if not ratios:
        return noise, white_error, ()
    spread = noise * np.median(ratios, axis=0)
    error = np.median(errors, axis=0)
    return (np.maximum(noise, spread), np.where(np.isfinite(error), error, white_error),
            tuple(sources))


def noise_floor(measured: Trace, channels: Sequence[str] | None = None) -> dict[str, float]:
    """Return the noise std estimate of each measured channel (channel units), see trace_noise."""
    names = tuple(channels) if channels is not None else tuple(measured.channels)
    std = trace_noise(measured, names)
    return {name: float(value) for name, value in zip(names, std)}


def dynamic_rms(values: np.ndarray) -> np.ndarray:
    """Return the RMS of each column of ``values`` (N, C) about its mean, ignoring NaN."""
    values = np.atleast_2d(np.asarray(values, dtype=float).T).T
    centred = values - np.nanmean(values, axis=0)
    return np.sqrt(np.nanmean(centred ** 2, axis=0))


def scale_floor(names: Sequence[str] | None, count: int) -> np.ndarray:
    """
    Return the absolute floor of each of ``count`` channel scales, by the channel's unit.

    :data:`DISPLACEMENT_SCALE_FLOOR` for the displacement and travel channels of ``names``,
    :data:`SCALE_FLOOR` for the others (and for every channel when ``names`` is None).
    """
    if names is None:
        return np.full(count, SCALE_FLOOR)
    return np.array([DISPLACEMENT_SCALE_FLOOR if name.startswith(DISPLACEMENT_KINDS)
                     else SCALE_FLOOR for name in names])


def _floor(noise: np.ndarray, names: Sequence[str] | None) -> np.ndarray:
    """Return ``max(3 noise_c, f_c)``: the dynamic RMS an active channel exceeds."""
    noise = np.atleast_1d(noise)
    return np.maximum(ACTIVE_FACTOR * noise, scale_floor(names, noise.size))


def scale_from(values: np.ndarray, noise: np.ndarray | None = None,
               names: Sequence[str] | None = None) -> np.ndarray:
    """
    Return the channel scales (see the module notes) of measured columns ``values``.

    ``names``: the columns' channel names, for the floor of their unit (:func:`scale_floor`).
    """
    noise = noise_std(values) if noise is None else np.asarray(noise, dtype=float)
    return np.maximum(dynamic_rms(values), _floor(noise, names))


def channel_scale(measured: Trace, channels: Sequence[str] | None = None) -> dict[str, float]:
    """Return each measured channel's normaliser: the RMS of its dynamic part, floored."""
    names = tuple(channels) if channels is not None else tuple(measured.channels)
    scale = scale_from(measured.matrix(names), names=names)
    return {name: float(value) for name, value in zip(names, scale)}


def active_mask(values: np.ndarray, noise: np.ndarray | None = None,
                names: Sequence[str] | None = None) -> np.ndarray:
    """Return which measured columns are active (dynamic RMS above three noise floors)."""
    noise = noise_std(values) if noise is None else np.asarray(noise, dtype=float)
    active = dynamic_rms(values) > _floor(noise, names)
    return active if active.any() else np.ones_like(active)


def shared_active(measured: Trace, names: Sequence[str], peers: Sequence[Trace] = (),
                  noise: np.ndarray | None = None) -> np.ndarray:
    """
    Return which channels of a recording are active among its peers.

    A channel is active when its dynamic RMS exceeds three noise floors in this recording or in
    any of ``peers`` that carries it (the other recordings of a diagnosis): every recording
    weighs the same channels, so an error living in a channel one test barely moves (an IMU
    offset's vertical reading on a one-track bump) is not dropped from that test. ``noise``:
    this recording's :func:`trace_noise`, when already known.
    """
    names = tuple(names)
    values = measured.matrix(names)
    noise = trace_noise(measured, names, peers) if noise is None else noise
    active = dynamic_rms(values) > _floor(noise, names)
    for peer in peers:
        if peer is measured:
            continue
        carried = [name in peer.channels for name in names]
        if not any(carried):
            continue
        shown = [n for n, c in zip(names, carried) if c]
        peer_values = peer.matrix(shown)
        theirs = dynamic_rms(peer_values) > _floor(trace_noise(peer, shown, peers), shown)
        active[np.flatnonzero(carried)] |= theirs
    return active if active.any() else np.ones_like(active)


def nrmse_matrix(residual: np.ndarray, scale: np.ndarray,
                 active: np.ndarray) -> tuple[float, np.ndarray]:
    """Return the overall and per-column NRMSE of a residual matrix (see the module notes)."""
    per = np.sqrt(np.nanmean(np.asarray(residual) ** 2, axis=0)) / scale
    return float(np.mean(per[active])), per


def nrmse(measured: Trace, predicted: Trace, channels: Sequence[str] | None = None,
          peers: Sequence[Trace] = ()) -> tuple[float, dict[str, float]]:
    """
    Return the normalised RMS error of ``predicted`` against ``measured``.

    Scales and active channels use the noise of :func:`trace_noise` (``peers`` as there), the
    same as the estimator's.

    Returns
    -------
    overall : float
        Mean of the per-channel NRMSE over the active channels.
    per_channel : dict of str to float
        ``RMS(residual_c) / scale_c`` for every common channel.
    """
    names, res = residuals(measured, predicted, channels)
    values = measured.matrix(names)
    noise = trace_noise(measured, names, peers)
    overall, per = nrmse_matrix(res, scale_from(values, noise, names),
                                shared_active(measured, names, peers, noise))
    return overall, {name: float(value) for name, value in zip(names, per)}


def body_matrix(params: VehicleParams | None = None,
                positions: np.ndarray | None = None) -> np.ndarray:
    """
    Return the (3, 4) least-squares map from sprung corner accelerations to body accelerations.

    ``positions`` (4, 3) are the accelerometers' (x, y, z) from the CG; by default the corner
    points. Rows give heave (m/s^2), roll and pitch (rad/s^2) accelerations.
    """
    params = params if params is not None else VehicleParams()
    if positions is None:
        t_map = RideModel(params).corner_map
    else:
        positions = np.asarray(positions, dtype=float)
        t_map = np.column_stack([np.ones(4), positions[:, 1], -positions[:, 0]])
    return np.linalg.pinv(t_map)


def body_channels(trace: Trace, params: VehicleParams | None = None) -> Trace:
    """
    Return a copy of ``trace`` with :data:`BODY_CHANNELS` added from the sprung accelerometers.

    The four sprung readings minus gravity are mapped by least squares through the corner map
    ``z_s = z_b + y phi - x theta`` to heave, roll and pitch accelerations (small angles).
    A trace without all four sprung channels is returned unchanged.
    """
    params = params if params is not None else VehicleParams()
    if not all(c in trace.channels for c in SPRUNG_CHANNELS):
        return trace
    sprung = trace.matrix(SPRUNG_CHANNELS) - params.gravity
    body = sprung @ body_matrix(params).T
    channels = dict(trace.channels)
    for i, name in enumerate(BODY_CHANNELS):
        channels[name] = body[:, i]
    return Trace(time=trace.time, start_ns=trace.start_ns, channels=channels, road=trace.road,
                 speed=trace.speed, forces=trace.forces, orientation=trace.orientation,
                 states=trace.states, meta=trace.meta)


__all__ = ['ACTIVE_FACTOR', 'BODY_CHANNELS', 'DISPLACEMENT_SCALE_FLOOR', 'LATTICE_TOLERANCE',
           'SCALE_FLOOR', 'WHITE_ERROR',
           'active_mask', 'body_channels', 'body_matrix', 'channel_scale', 'common_channels',
           'dynamic_rms', 'noise_estimate', 'noise_floor', 'noise_std', 'nrmse', 'nrmse_matrix',
           'quantum', 'quiet_slice', 'residual_matrix', 'residuals', 'scale_floor', 'scale_from',
           'shared_active', 'trace_noise', 'variance_terms']
