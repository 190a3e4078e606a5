# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Where the nominal model's residual lies: by channel, frequency band and time window.

The residual of each channel (:func:`ride7dof_ros.diagnosis.metrics.residuals`, bias removed,
NaN masked) is divided by the channel's scale (:func:`~ride7dof_ros.diagnosis.metrics.
scale_from` with the noise of :func:`~ride7dof_ros.diagnosis.metrics.trace_noise`, as every
error of the diagnosis) so that m/s^2 and rad/s channels are comparable. Its energy is counted per
channel and time window from the samples, per frequency band from the whole record's spectrum
(bands with power-complementary crossovers, :func:`band_weights`, so band energies add up to
the channel's), and per (channel, band, window) cell from band-split signals of the zero-padded
record, for the cross-tab and the summary sentence. From every energy the part white sensor
noise would give (``n_c^2 / s_c^2`` per sample, spread evenly over frequency) is subtracted,
and the result clipped at zero, so that noise is not reported as gap; when nothing is left
beyond noise the raw energies are used and :attr:`Localization.beyond_noise` is False.

Each grouping is normalised to shares that sum to 1:

``channels``
    the sensor channels of the layout (:func:`ride7dof_ros.core.sensors.layout_channels`);
``groups``
    the same summed by sensor group (IMU accelerometer, IMU gyro, body corner and wheel
    accelerometers);
``body``
    a separate grouping of heave, roll and pitch accelerations
    reconstructed from the four body corner accelerometers
    (:func:`~ride7dof_ros.diagnosis.metrics.body_channels`); its shares sum to 1 on their own
    because the same corner signals are already counted in ``channels``;
``bands``
    bands whose edges follow the model's modes (:func:`mode_bands`);
``windows``
    events found in the recorded road (:func:`time_windows`), or fixed spans on a road that is
    active throughout.

Several recordings are aggregated by adding their energies (each recording normalised by its own
channel scales, so a recording weighs by its length); windows with the same label add up.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ride7dof_ros.core.model import RideModel
from ride7dof_ros.core.sensors import ALL_CHANNELS, IMU_CHANNELS, layout_channels
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.diagnosis import metrics
from ride7dof_ros.errors import DiagnosisError

#: Sensor groups of the channels of every layout, in display order: label to channels.
GROUPS = {
    'body IMU accelerometer': IMU_CHANNELS[:3],
    'body IMU gyro': IMU_CHANNELS[3:],
    **{label: tuple(c for c in ALL_CHANNELS if c.rsplit('_', 1)[0] == kind)
       for kind, label in (('sprung', 'body corner accelerometers'),
                           ('unsprung', 'wheel accelerometers'),
                           ('disp_sprung', 'body displacement'),
                           ('disp_unsprung', 'wheel displacement'),
                           ('travel', 'suspension travel'))},
}
#: Reconstructed body channels and their short labels.
BODY_LABELS = dict(zip(metrics.BODY_CHANNELS, ('heave', 'roll', 'pitch')))

#: Window labels of a test over one obstacle.
BEFORE, FRONT, REAR, DECAY = 'before obstacle', 'front impact', 'rear impact', 'free decay'
#: Window labels of an actuator test on a flat road.
BEFORE_ACT, ACTUATION = 'before actuation', 'actuation'
#: Length of the rear impact window after the rear wheels reach the obstacle (s).
REAR_WINDOW = 1.0
#: Quiet time the road must show before and after an obstacle to be treated as one (s).
QUIET_BEFORE, QUIET_AFTER = 0.25, 0.5
#: Longest active stretch of road still treated as a single obstacle (s).
MAX_OBSTACLE = 3.0


@dataclasses.dataclass(frozen=True)
class Band:
    """
    A frequency band ``[low, high)`` (the last band includes the Nyquist frequency).

    Attributes
    ----------
    label : str
        Such as ``'3.5-8 Hz'``.
    low, high : float
        Edges (Hz).
    role : str
        What lies there: ``'below body modes'``, ``'body modes'``, ``'between'``,
        ``'wheel hop'``, ``'above wheel hop'`` or ``'high'``.
    """

    label: str
    low: float
    high: float
    role: str


@dataclasses.dataclass(frozen=True)
class Window:
    """
    A time window ``[start, end)`` of a recording (s from its first sample).

    Attributes
    ----------
    label : str
        An event name (``'front impact'``) or the span (``'0-5 s'``).
    start, end : float
        Edges (s).
    """

    label: str
    start: float
    end: float


def _nice(value: float) -> float:
    """Round a band edge to a readable number (steps of 0.1, 0.5, 1 and 5 Hz)."""
    step = 0.1 if value < 1.0 else 0.5 if value < 5.0 else 1.0 if value < 20.0 else 5.0
    return max(step, round(value / step) * step)


def _fmt(value: float) -> str:
    return f'{value:.1f}'.rstrip('0').rstrip('.')


def _body_wheel_modes(params: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """Return the body and wheel-hop natural frequencies (Hz), by where a mode's energy sits."""
    model = RideModel(params)
    freqs, shapes = model.modes()
    mass = model.mass_matrix
    energy = shapes * (mass @ shapes)
    body_fraction = energy[:len(model.layout.body)].sum(axis=0) / energy.sum(axis=0)
    body = freqs[body_fraction >= 0.5]
    wheel = freqs[body_fraction < 0.5]
    if body.size == 0 or wheel.size == 0:
        raise DiagnosisError(f'cannot tell body from wheel-hop modes of the vehicle: '
                             f'frequencies {np.round(freqs, 2).tolist()} Hz')
    return body, wheel


def mode_bands(params: VehicleParams | None = None, rate_hz: float = 1000.0) -> tuple[Band, ...]:
    """
    Return frequency bands whose edges follow the vehicle's modes.

    With body modes from ``fb_min`` to ``fb_max`` and wheel-hop modes from ``fw_min`` to
    ``fw_max`` the edges are ``0.7 fb_min``, ``1.5 fb_max``, ``0.75 fw_min``, ``1.75 fw_max``,
    ``max(20 Hz, 2.5 * 1.75 fw_max)`` and the Nyquist frequency, rounded to readable numbers
    and dropped where they collide (for the nominal car: 0-0.5, 0.5-2, 2-3.5, 3.5-8, 8-20 and
    20-500 Hz at 1 kHz).
    """
    params = params if params is not None else VehicleParams()
    body, wheel = _body_wheel_modes(params)
    nyquist = 0.5 * rate_hz
    wheel_high = _nice(1.75 * wheel.max())
    raw = [(_nice(0.7 * body.min()), 'below body modes'),
           (_nice(1.5 * body.max()), 'body modes'),
           (_nice(0.75 * wheel.min()), 'between'),
           (wheel_high, 'wheel hop'),
           (_nice(max(20.0, 2.5 * wheel_high)), 'above wheel hop')]
    edges = [0.0]
    roles = []
    for edge, role in raw:
        # An edge that collides with the previous one drops its band (modes too close).
        if edges[-1] < edge < nyquist:
            edges.append(edge)
            roles.append(role)
    roles.append('high')
    edges.append(nyquist)
    return tuple(Band(f'{_fmt(lo)}-{_fmt(hi)} Hz', lo, hi, role)
                 for lo, hi, role in zip(edges[:-1], edges[1:], roles))


def _departure(values: np.ndarray, tol: float) -> tuple[int | None, int | None]:
    """Return the first and last sample where any column leaves its initial / final value."""
    away = np.any(np.abs(values - values[0]) > tol, axis=1)
    unsettled = np.any(np.abs(values - values[-1]) > tol, axis=1)
    first = int(np.argmax(away)) if away.any() else None
    last = int(len(values) - 1 - np.argmax(unsettled[::-1])) if unsettled.any() else None
    return first, last


def _tolerance(values: np.ndarray, floor: float) -> float:
    """Return a change threshold above the survey noise of ``values`` (N, k)."""
    finite = values[np.all(np.isfinite(values), axis=1)]
    if len(finite) < 2:
        return floor
    noise = float(np.max(metrics.noise_std(finite))) if len(finite) > 8 else 0.0
    spread = float(np.max(np.ptp(finite, axis=0)))
    return max(floor, 6.0 * noise, 0.02 * spread)


def detect_events(trace: Trace) -> dict[str, float]:
    """
    Return the times (s) of the test's events, found from the recorded inputs alone.

    ``front_impact`` and ``rear_impact`` are the first times the front and rear corners' road
    leaves its initial height (by more than 2 % of the road's range, the survey noise and
    0.1 mm); ``road_settled`` is when the road last changes. On a flat road,
    ``actuation_start`` and ``actuation_end`` are when the actuator forces first and last
    change. Missing keys mean the event was not seen.
    """
    road = np.asarray(trace.road, dtype=float)
    time = trace.time
    out: dict[str, float] = {}
    tol = _tolerance(road, 1e-4)
    front, _ = _departure(road[:, :2], tol)
    rear, _ = _departure(road[:, 2:], tol)
    _, settled = _departure(road, tol)
    if front is not None:
        out['front_impact'] = float(time[front])
    if rear is not None:
        out['rear_impact'] = float(time[rear])
    if settled is not None:
        out['road_settled'] = float(time[min(settled + 1, len(time) - 1)])
    if front is None and rear is None:
        forces = np.asarray(trace.forces, dtype=float)
        first, last = _departure(forces, _tolerance(forces, 1.0))
        _, back = _departure(forces[::-1], _tolerance(forces, 1.0))
        if first is not None:
            out['actuation_start'] = float(time[first])
            end = len(time) - 1 - back if back is not None else last
            out['actuation_end'] = float(time[min(end + 1, len(time) - 1)])
    return out


def _fixed_windows(duration: float) -> tuple[Window, ...]:
    span = next((s for s in (1.0, 2.0, 5.0, 10.0, 20.0, 30.0, 60.0, 120.0, 300.0)
                 if math.ceil(duration / s - 1e-9) <= 6), duration / 6.0)
    edges = list(np.arange(0.0, duration, span))
    if len(edges) > 1 and duration - edges[-1] < 0.5 * span:
        edges.pop()
    edges.append(duration)
    return tuple(Window(f'{_fmt(a)}-{_fmt(b)} s', float(a), float(b))
                 for a, b in zip(edges[:-1], edges[1:]))


def time_windows(trace: Trace, events: dict[str, float] | None = None) -> tuple[Window, ...]:
    """
    Return the analysis windows of a recording.

    Over a single obstacle (the road quiet for 0.25 s before the front wheels reach it, active
    for at most 3 s and quiet for 0.5 s at the end): ``before obstacle`` up to the front
    impact, ``front impact`` up to the rear impact, ``rear impact`` for 1 s (or until the road
    settles) and ``free decay`` after. An actuator test on a flat road gets ``before
    actuation``, ``actuation`` and ``free decay``. Otherwise fixed spans of 1 to 300 s,
    at most six, labelled like ``'0-5 s'``.
    """
    events = detect_events(trace) if events is None else events
    duration = float(trace.time[-1])
    front, rear = events.get('front_impact'), events.get('rear_impact')
    settled = events.get('road_settled', duration)
    if front is not None and front >= QUIET_BEFORE and settled - front <= MAX_OBSTACLE \
            and duration - settled >= QUIET_AFTER:
        marks = [(BEFORE, 0.0), (FRONT, front)]
        if rear is not None and rear > front:
            marks.append((REAR, rear))
            marks.append((DECAY, max(rear + REAR_WINDOW, settled)))
        else:
            marks.append((DECAY, max(front + REAR_WINDOW, settled)))
        return _close(marks, duration)
    start, end = events.get('actuation_start'), events.get('actuation_end')
    if front is None and start is not None and start >= QUIET_BEFORE:
        marks = [(BEFORE_ACT, 0.0), (ACTUATION, start)]
        if end is not None and duration - end >= QUIET_AFTER:
            marks.append((DECAY, end))
        return _close(marks, duration)
    return _fixed_windows(duration)


def _close(marks: list[tuple[str, float]], duration: float) -> tuple[Window, ...]:
    """Turn (label, start) marks into windows that tile ``[0, duration]``."""
    marks = [(label, start) for label, start in marks if start < duration]
    ends = [start for _, start in marks[1:]] + [duration]
    return tuple(Window(label, float(start), float(end))
                 for (label, start), end in zip(marks, ends) if end > start)


#: Half-width of the band crossovers, as a frequency ratio (an edge f blends over f/r to f*r).
CROSSOVER = 1.25


def band_weights(freqs: np.ndarray, bands: Sequence[Band]) -> np.ndarray:
    """
    Return amplitude weights of each band at ``freqs``, shape (len(freqs), len(bands)).

    Neighbouring bands cross over smoothly (cosine and sine of a ramp in log frequency over
    ``edge / CROSSOVER`` to ``edge * CROSSOVER``), and the squared weights sum to 1 at every
    frequency, so band energies add up exactly to the signal's while a short event leaks less
    into the time before and after it than with brick-wall bands.
    """
    freqs = np.asarray(freqs, dtype=float)
    weights = np.ones((len(freqs), len(bands)))
    logf = np.log(np.maximum(freqs, 1e-12))
    for i, band in enumerate(bands[:-1]):
        edge = band.high
        ramp = np.clip((logf - np.log(edge / CROSSOVER)) / (2.0 * np.log(CROSSOVER)), 0.0, 1.0)
        weights[:, i] *= np.cos(0.5 * np.pi * ramp)
        weights[:, i + 1] *= np.sin(0.5 * np.pi * ramp)
    return weights


@dataclasses.dataclass
class _Energies:
    """
    Residual and expected-noise energies of one recording or a set, for every grouping.

    ``*_raw`` are energies of the normalised residual, ``*_noise`` what white sensor noise
    would contribute: ``time`` per (channel, window) from the samples themselves, ``band``
    per (channel, band) from the whole record's spectrum, ``cell`` per (channel, band, window)
    from the band-split signals.
    """

    channels: list[str]
    bands: list[str]
    windows: list[str]
    time_raw: np.ndarray
    time_noise: np.ndarray
    band_raw: np.ndarray
    band_noise: np.ndarray
    cell_raw: np.ndarray
    cell_noise: np.ndarray

    def add(self, other: _Energies) -> _Energies:
        """Return the sum of two sets of energies (channels and windows matched by label)."""
        if self.bands != other.bands:
            raise DiagnosisError(f'recordings have different frequency bands '
                                 f'({self.bands} and {other.bands}): use one sample rate')
        channels = list(dict.fromkeys(self.channels + other.channels))
        windows = list(dict.fromkeys(self.windows + other.windows))
        nc, nb, nw = len(channels), len(self.bands), len(windows)
        out = {'time_raw': np.zeros((nc, nw)), 'time_noise': np.zeros((nc, nw)),
               'band_raw': np.zeros((nc, nb)), 'band_noise': np.zeros((nc, nb)),
               'cell_raw': np.zeros((nc, nb, nw)), 'cell_noise': np.zeros((nc, nb, nw))}
        for part in (self, other):
            ci = [channels.index(c) for c in part.channels]
            wi = [windows.index(w) for w in part.windows]
            for key in ('time_raw', 'time_noise'):
                out[key][np.ix_(ci, wi)] += getattr(part, key)
            for key in ('band_raw', 'band_noise'):
                out[key][ci] += getattr(part, key)
            for key in ('cell_raw', 'cell_noise'):
                out[key][np.ix_(ci, range(nb), wi)] += getattr(part, key)
        return _Energies(channels, list(self.bands), windows, **out)


def _energies(measured: Trace, predicted: Trace, names: Sequence[str], bands: Sequence[Band],
              windows: Sequence[Window], peers: Sequence[Trace] = ()) -> _Energies:
    names, res = metrics.residuals(measured, predicted, names)
    valid = np.isfinite(res)
    # The scales and noise of the one error definition (metrics.nrmse, the estimator's).
    noise = metrics.trace_noise(measured, names, peers)
    scale = metrics.scale_from(measured.matrix(names), noise, names)
    noise_var = (noise / scale) ** 2
    norm = np.where(valid, res, 0.0) / scale
    n = len(norm)
    time = measured.time
    masks = [(time >= w.start) & ((time < w.end) | (i == len(windows) - 1))
             for i, w in enumerate(windows)]
    time_raw = np.stack([np.sum(norm[m] ** 2, axis=0) for m in masks], axis=1)
    time_noise = np.stack([noise_var * np.sum(valid[m], axis=0) for m in masks], axis=1)
    # Whole-record band energies (Parseval with the one-sided spectrum's bin weights).
    spectrum = np.fft.rfft(norm, axis=0)
    freqs = np.fft.rfftfreq(n, measured.dt)
    bins = np.full(len(freqs), 2.0)
    bins[0] = 1.0
    if n % 2 == 0:
        bins[-1] = 1.0
    power = bins[:, None] * np.abs(spectrum) ** 2 / n
    weights = band_weights(freqs, bands) ** 2
    band_raw = (power.T @ weights)
    fraction = (bins @ weights) / bins.sum()
    band_noise = np.outer(noise_var * valid.sum(axis=0), fraction)
    # Band-split signals over a zero-padded record (no wrap-around from the end to the start).
    padded = np.fft.rfft(norm, n=2 * n, axis=0)
    pad_weights = band_weights(np.fft.rfftfreq(2 * n, measured.dt), bands)
    cell_raw = np.zeros((len(names), len(bands), len(windows)))
    for b in range(len(bands)):
        part = np.fft.irfft(padded * pad_weights[:, b:b + 1], n=2 * n, axis=0)[:n]
        for w, mask in enumerate(masks):
            cell_raw[:, b, w] = np.sum(part[mask] ** 2, axis=0)
    cell_noise = time_noise[:, None, :] * fraction[None, :, None]
    return _Energies(list(names), [b.label for b in bands], [w.label for w in windows],
                     time_raw, time_noise, band_raw, band_noise, cell_raw, cell_noise)


def _shares(values: dict[str, float]) -> dict[str, float]:
    total = sum(values.values())
    if total <= 0:
        return {key: 0.0 for key in values}
    return {key: float(value / total) for key, value in values.items()}


@dataclasses.dataclass
class Localization:
    """
    Shares of the residual energy of the nominal model (see the module notes).

    Attributes
    ----------
    channels, groups, body, bands, windows : dict of str to float
        Shares per grouping; each sums to 1 (or is all zero when there is no residual).
    cells : list of dict
        The cross-tab ``{'group', 'band', 'window', 'share'}``, largest first.
    summary : str
        A plain-language sentence naming where most of the gap lies.
    beyond_noise : bool
        Whether the residual energy clearly exceeds what sensor noise explains; when False the
        shares are of the raw residual energy.
    noise_fraction : float
        Expected noise energy over the raw residual energy.
    band_info : list of Band
        The bands, low to high.
    window_spans : dict of str to list of [float, float]
        Spans of the windows (s); for a set, of the first recording that has the window.
    per_recording : list of dict
        The same for each recording (``name`` and the keys above except ``per_recording``).
    """

    channels: dict[str, float]
    groups: dict[str, float]
    body: dict[str, float]
    bands: dict[str, float]
    windows: dict[str, float]
    cells: list[dict[str, Any]]
    summary: str
    beyond_noise: bool
    noise_fraction: float
    band_info: list[Band]
    window_spans: dict[str, list[float]]
    per_recording: list[dict[str, Any]] = dataclasses.field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """Return a JSON-ready mapping (the ``localization`` key of ``report.json``)."""
        out = {key: getattr(self, key) for key in ('channels', 'groups', 'body', 'bands',
                                                   'windows', 'cells', 'summary',
                                                   'beyond_noise', 'noise_fraction',
                                                   'window_spans', 'per_recording')}
        out['band_info'] = [dataclasses.asdict(b) for b in self.band_info]
        return out


def group_of(channel: str) -> str:
    """Return the sensor group (:data:`GROUPS`) of a channel, ``'other'`` if none."""
    return next((g for g, members in GROUPS.items() if channel in members), 'other')


def _describe_bands(labels: Sequence[str], bands: Sequence[Band]) -> str:
    chosen = [b for b in bands if b.label in labels]
    if len(chosen) == len(bands):
        return ''
    lo, hi = chosen[0].low, chosen[-1].high
    roles = [b.role for b in chosen]
    hint = ''
    if roles == ['body modes']:
        hint = ' (body modes)'
    elif roles == ['wheel hop']:
        hint = ' (wheel hop)'
    if chosen[-1] is bands[-1]:
        return f' above {_fmt(lo)} Hz{hint}'
    if chosen[0] is bands[0]:
        return f' below {_fmt(hi)} Hz{hint}'
    return f' at {_fmt(lo)}-{_fmt(hi)} Hz{hint}'


def _describe_windows(labels: Sequence[str], all_labels: Sequence[str]) -> str:
    if len(labels) == len(all_labels):
        return ''
    if set(labels) == {FRONT, REAR}:
        return ' during the impacts'
    if len(labels) == 1:
        label = labels[0]
        if label in (FRONT, REAR, ACTUATION):
            return f' during the {label}'
        if label in (DECAY,):
            return ' in the free decay'
        if label in (BEFORE, BEFORE_ACT):
            return f' {label}'
        return f' in {label}'
    return ' in ' + ' and '.join(labels)


def _summary(cube3: np.ndarray, groups: list[str], bands: Sequence[Band],
             windows: list[str], beyond_noise: bool) -> tuple[str, float]:
    """
    Return the sentence and share of the sharpest statement about where the energy lies.

    Candidate statements restrict the sensor group (one or all), the band (a contiguous range)
    and the window (one, the two impacts, or all). Among those that hold at least half the
    energy the chosen one maximises ``share * log(1 / size)``, where ``size`` is the fraction
    of the (group, band, window) cells it covers: a large share in a narrow place.
    """
    total = cube3.sum()
    if total <= 0:
        return 'The model matches the recordings: no residual energy.', 0.0
    ng, nb, nw = cube3.shape
    group_sets = [[g] for g in range(ng)] + [list(range(ng))]
    band_sets = [list(range(a, b)) for a in range(nb) for b in range(a + 1, nb + 1)]
    window_sets = [[w] for w in range(nw)] + [list(range(nw))]
    if FRONT in windows and REAR in windows:
        window_sets.append([windows.index(FRONT), windows.index(REAR)])
    best = None
    for gs, bs, ws in itertools.product(group_sets, band_sets, window_sets):
        share = cube3[np.ix_(gs, bs, ws)].sum() / total
        size = len(gs) / ng * len(bs) / nb * len(ws) / nw
        score = (share >= 0.5, share * math.log(1.0 / size), share)
        if best is None or score > best[0]:
            best = (score, share, gs, bs, ws)
    _, share, gs, bs, ws = best
    where = groups[gs[0]] if len(gs) == 1 else 'all sensors'
    text = (f'{100 * share:.0f} % of the gap is in the {where}'
            if len(gs) == 1 else f'{100 * share:.0f} % of the gap is spread over all sensors')
    place = (_describe_bands([bands[b].label for b in bs], bands)
             + _describe_windows([windows[w] for w in ws], windows))
    if not beyond_noise:
        where = f'in the {where}' if len(gs) == 1 else 'spread over all sensors'
        return (f'The residual is within the sensor noise: there is no gap to localise '
                f'({100 * share:.0f} % of its energy is {where}{place}).', float(share))
    return text + place + '.', float(share)


def _excess(raw: np.ndarray, noise: np.ndarray, beyond: bool) -> np.ndarray:
    """Return energies beyond noise clipped at zero, or the raw energies when not ``beyond``."""
    return np.maximum(raw - noise, 0.0) if beyond else raw


def _finish(energy: _Energies, body: _Energies | None, bands: Sequence[Band],
            spans: dict[str, list[float]], beyond_noise: bool | None = None) -> Localization:
    total_raw = float(energy.time_raw.sum())
    total_noise = float(energy.time_noise.sum())
    excess = total_raw - total_noise
    # Beyond noise: the excess is more than a tenth of the noise energy and not a trace of it.
    beyond = excess > 0.1 * total_noise and excess > 1e-12 * max(total_raw, 1e-300)
    if beyond_noise is not None:
        # The caller's gap test decides, unless nothing at all is beyond noise.
        beyond = bool(beyond_noise) and excess > 0
    group_names = [g for g in list(GROUPS) + ['other']
                   if any(group_of(c) == g for c in energy.channels)]
    member = np.array([[group_of(c) == g for c in energy.channels] for g in group_names],
                      dtype=float)
    per_channel = _excess(energy.time_raw.sum(axis=1), energy.time_noise.sum(axis=1), beyond)
    channels = _shares({c: float(v) for c, v in zip(energy.channels, per_channel)})
    groups = _shares({g: float(v) for g, v in zip(
        group_names, _excess(member @ energy.time_raw.sum(axis=1),
                             member @ energy.time_noise.sum(axis=1), beyond))})
    bands_share = _shares({b: float(v) for b, v in zip(
        energy.bands, _excess(energy.band_raw.sum(axis=0), energy.band_noise.sum(axis=0),
                              beyond))})
    windows_share = _shares({w: float(v) for w, v in zip(
        energy.windows, _excess(energy.time_raw.sum(axis=0), energy.time_noise.sum(axis=0),
                                beyond))})
    body_shares: dict[str, float] = {}
    if body is not None:
        body_raw, body_noise = body.time_raw.sum(axis=1), body.time_noise.sum(axis=1)
        body_beyond = beyond and float((body_raw - body_noise).clip(0).sum()) > 0
        body_shares = _shares({BODY_LABELS.get(c, c): float(v) for c, v in zip(
            body.channels, _excess(body_raw, body_noise, body_beyond))})
    cube3 = _excess(np.einsum('gc,cbw->gbw', member, energy.cell_raw),
                    np.einsum('gc,cbw->gbw', member, energy.cell_noise), beyond)
    total = cube3.sum()
    cells = []
    if total > 0:
        for (g, b, w) in itertools.product(*map(range, cube3.shape)):
            cells.append({'group': group_names[g], 'band': energy.bands[b],
                          'window': energy.windows[w], 'share': float(cube3[g, b, w] / total)})
        cells.sort(key=lambda cell: -cell['share'])
    summary, _ = _summary(cube3, group_names, bands, energy.windows, beyond)
    if beyond and body_shares and max(body_shares.values()) > 0.6:
        dof = max(body_shares, key=body_shares.get)
        summary += (f' Of the body motion reconstructed from the corners, '
                    f'{100 * body_shares[dof]:.0f} % is in {dof}.')
    return Localization(channels=channels, groups=groups, body=body_shares, bands=bands_share,
                        windows=windows_share, cells=cells, summary=summary,
                        beyond_noise=bool(beyond),
                        noise_fraction=float(total_noise / total_raw) if total_raw > 0 else 0.0,
                        band_info=list(bands), window_spans=spans)


def localize(measured: Sequence[Trace], predicted: Sequence[Trace],
             params: VehicleParams | None = None,
             names: Sequence[str] | None = None,
             beyond_noise: bool | None = None) -> Localization:
    """
    Return where the residual of ``predicted`` against ``measured`` lies, as energy shares.

    Parameters
    ----------
    measured : sequence of Trace
        Recordings.
    predicted : sequence of Trace
        The nominal model's replay of each recording (same samples), such as
        :func:`ride7dof_ros.core.simulation.replay` gives.
    params : VehicleParams, optional
        The nominal vehicle, for the mode-based bands and the body reconstruction.
    names : sequence of str, optional
        A name per recording for :attr:`Localization.per_recording`.
    beyond_noise : bool, optional
        Whether the aggregate residual counts as beyond noise (such as the diagnosis's own gap
        test decided); by default the excess must exceed a tenth of the expected noise
        energy. Per recording the default test is used.

    Raises
    ------
    DiagnosisError
        When no recording is given or the lists differ in length.
    """
    params = params if params is not None else VehicleParams()
    measured, predicted = list(measured), list(predicted)
    if not measured or len(measured) != len(predicted):
        raise DiagnosisError(f'localisation needs one prediction per recording, got '
                             f'{len(measured)} recordings and {len(predicted)} predictions')
    names = list(names) if names is not None else [f'recording {i + 1}'
                                                   for i in range(len(measured))]
    # One set of bands for all: the top band reaches the highest Nyquist frequency (a slower
    # recording simply has nothing there).
    bands = mode_bands(params, max(m.rate_hz for m in measured))
    total = body_total = None
    spans: dict[str, list[float]] = {}
    per = []
    for name, meas, pred in zip(names, measured, predicted):
        windows = time_windows(meas)
        own_spans = {w.label: [round(w.start, 4), round(w.end, 4)] for w in windows}
        for label, span in own_spans.items():
            spans.setdefault(label, span)
        sensors = [c for c in layout_channels(meas.layout)
                   if c in meas.channels and c in pred.channels]
        if not sensors:
            raise DiagnosisError(f'{name}: measured and predicted traces share no channel')
        cube = _energies(meas, pred, sensors, bands, windows, measured)
        body = None
        meas_b, pred_b = metrics.body_channels(meas, params), metrics.body_channels(pred, params)
        if all(c in meas_b.channels and c in pred_b.channels for c in metrics.BODY_CHANNELS):
            body = _energies(meas_b, pred_b, metrics.BODY_CHANNELS, bands, windows,
                             [metrics.body_channels(m, params) for m in measured])
        result = _finish(cube, body, bands, own_spans)
        entry = {'name': name}
        entry.update({k: v for k, v in result.to_dict().items()
                      if k not in ('per_recording', 'band_info', 'cells')})
        entry['cells'] = result.cells[:10]
        per.append(entry)
        total = cube if total is None else total.add(cube)
        if body is not None:
            body_total = body if body_total is None else body_total.add(body)
    result = _finish(total, body_total, bands, spans, beyond_noise)
    result.per_recording = per
    return result


__all__ = ['BODY_LABELS', 'Band', 'GROUPS', 'Localization', 'Window', 'detect_events', 'group_of',
           'localize', 'mode_bands', 'time_windows']
