# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Ride-comfort figures of ISO 2631-1:1997 at the body IMU.

The frequency weightings are the analog transfer functions of the standard's Annex A, the
product of a band limit (second-order Butterworth high-pass at ``f1`` and low-pass at ``f2``),
an acceleration-velocity transition and, for ``W_k``, an upward step::

    H_h(s) = s^2 / (s^2 + sqrt(2) w1 s + w1^2)
    H_l(s) = w2^2 / (s^2 + sqrt(2) w2 s + w2^2)
    H_t(s) = (s + w3) w4^2 / ((s^2 + w4 s / Q4 + w4^2) w3)
    H_s(s) = (s^2 + w5 s / Q5 + w5^2) / (s^2 + w6 s / Q6 + w6^2)

with ``w_i = 2 pi f_i``. The step is normalised to unit gain above ``f6`` (``(f5 / f6)^2 ~
0.5`` below ``f5``), which is what reproduces the weighting factors of the standard's Table 3
(``W_k`` 0.482 at 1 Hz, 1.054 at 6.3 Hz).

``W_k`` (vertical, z) has f1 = 0.4, f2 = 100, f3 = f4 = 12.5 Hz, Q4 = 0.63, f5 = 2.37 Hz,
Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91; ``W_d`` (horizontal, x and y) has f1 = 0.4, f2 = 100,
f3 = f4 = 2.0 Hz, Q4 = 0.63 and no upward step.

A signal is weighted in the frequency domain: its zero-padded FFT is multiplied by the analog
response at the FFT bins, which applies the standard's filter exactly below the Nyquist
frequency (no bilinear warping), with the filter's own phase. From the weighted acceleration
``a_w(t)`` follow the r.m.s. value, the vibration dose value ``VDV = (int a_w^4 dt)^(1/4)``, the
crest factor (peak over r.m.s.) and the vibration total value
``a_v = sqrt(kx^2 a_wx^2 + ky^2 a_wy^2 + kz^2 a_wz^2)`` (comfort: ``kx = ky = kz = 1``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from ride7dof_ros.errors import ParameterError


@dataclasses.dataclass(frozen=True)
class Weighting:
    """
    Constants of one ISO 2631-1 Annex A frequency weighting.

    Attributes
    ----------
    name : str
        ``'W_k'`` or ``'W_d'`` (or a custom name).
    f1, f2 : float
        Band-limiting high-pass and low-pass corner frequencies (Hz).
    f3, f4 : float
        Acceleration-velocity transition frequencies (Hz).
    q4 : float
        Quality factor of the transition.
    f5, f6 : float or None
        Upward-step frequencies (Hz); ``None`` for no step.
    q5, q6 : float or None
        Quality factors of the upward step.
    """

    name: str
    f1: float
    f2: float
    f3: float
    f4: float
    q4: float
    f5: float | None = None
    q5: float | None = None
    f6: float | None = None
    q6: float | None = None

    def __post_init__(self) -> None:
        for field in ('f1', 'f2', 'f3', 'f4', 'q4', 'f5', 'q5', 'f6', 'q6'):
            value = getattr(self, field)
            if value is None and field in ('f5', 'q5', 'f6', 'q6'):
                continue
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ParameterError(f'weighting {self.name}: {field} must be a positive '
                                     f'number, got {value!r}')
        step = [getattr(self, f) is None for f in ('f5', 'q5', 'f6', 'q6')]
        if any(step) and not all(step):
            raise ParameterError(f'weighting {self.name}: give all of f5, q5, f6, q6 or none')

    def response(self, frequency: np.ndarray) -> np.ndarray:
        """
        Return the complex frequency response at ``frequency`` (Hz).

        Parameters
        ----------
        frequency : ndarray
            Frequencies (Hz), zero or positive.

        Returns
        -------
        ndarray of complex
            ``H(j 2 pi f)``; its modulus is the weighting factor of ISO 2631-1 Table 3.
        """
        s = 2j * np.pi * np.asarray(frequency, dtype=float)
        w1, w2, w3, w4 = (2 * np.pi * f for f in (self.f1, self.f2, self.f3, self.f4))
        high = s ** 2 / (s ** 2 + math.sqrt(2.0) * w1 * s + w1 ** 2)
        low = w2 ** 2 / (s ** 2 + math.sqrt(2.0) * w2 * s + w2 ** 2)
        transition = (s + w3) * w4 ** 2 / ((s ** 2 + w4 * s / self.q4 + w4 ** 2) * w3)
        out = high * low * transition
        if self.f5 is not None:
            w5, w6 = 2 * np.pi * self.f5, 2 * np.pi * self.f6
            out = out * ((s ** 2 + w5 * s / self.q5 + w5 ** 2)
                         / (s ** 2 + w6 * s / self.q6 + w6 ** 2))
        return out

    def factor(self, frequency: np.ndarray) -> np.ndarray:
        """Return the weighting factor ``|H(j 2 pi f)|`` at ``frequency`` (Hz)."""
        return np.abs(self.response(frequency))


#: ISO 2631-1 W_k: vertical (z) acceleration, seated, for health, comfort and perception.
W_K = Weighting('W_k', f1=0.4, f2=100.0, f3=12.5, f4=12.5, q4=0.63,
                f5=2.37, q5=0.91, f6=3.35, q6=0.91)
#: ISO 2631-1 W_d: horizontal (x, y) acceleration, seated.
W_D = Weighting('W_d', f1=0.4, f2=100.0, f3=2.0, f4=2.0, q4=0.63)

#: Comfort reactions of ISO 2631-1 Annex C.3 (public transport), by upper bound of a_v (m/s^2).
#: The standard's ranges overlap; the label here is the range whose lower bound is passed last.
COMFORT_REACTIONS = ((0.315, 'not uncomfortable'), (0.63, 'a little uncomfortable'),
                     (1.0, 'fairly uncomfortable'), (1.6, 'uncomfortable'),
                     (2.5, 'very uncomfortable'), (math.inf, 'extremely uncomfortable'))


def _check_signal(signal: np.ndarray, rate_hz: float) -> np.ndarray:
    signal = np.asarray(signal, dtype=float)
    if signal.ndim != 1 or signal.size < 2:
        raise ParameterError(f'a comfort figure needs a 1-D signal of at least two samples, '
                             f'got shape {signal.shape}')
    if not np.all(np.isfinite(signal)):
        raise ParameterError('a comfort figure needs a finite signal; it holds NaN or Inf')
    if isinstance(rate_hz, bool) or not (isinstance(rate_hz, (int, float))
                                         and math.isfinite(rate_hz) and rate_hz > 0):
        raise ParameterError(f'sample rate must be a positive number of Hz, got {rate_hz!r}')
    return signal


def weighted(signal: np.ndarray, rate_hz: float, weighting: Weighting,
             pad: float = 10.0) -> np.ndarray:
    """
    Return the frequency-weighted acceleration ``a_w(t)`` of ``signal``.

    Parameters
    ----------
    signal : ndarray, shape (N,)
        Acceleration samples (m/s^2) at a fixed rate.
    rate_hz : float
        Sample rate (Hz).
    weighting : Weighting
        :data:`W_K` or :data:`W_D`.
    pad : float
        Zeros appended before the FFT (s), longer than the filter's memory, so that the end
        of the signal does not wrap onto its start.

    Returns
    -------
    ndarray, shape (N,)
        The weighted signal, as the analog weighting filter would give it starting at rest.
    """
    signal = _check_signal(signal, rate_hz)
    n = signal.size + int(math.ceil(max(pad, 0.0) * rate_hz))
    n_fft = 1 << int(math.ceil(math.log2(n)))
    spectrum = np.fft.rfft(signal, n_fft)
    response = weighting.response(np.fft.rfftfreq(n_fft, 1.0 / rate_hz))
    if n_fft % 2 == 0:
        # The Nyquist bin of a real signal must stay real.
        response[-1] = np.abs(response[-1])
    return np.fft.irfft(spectrum * response, n_fft)[:signal.size]


def rms(signal: np.ndarray) -> float:
    """Return the r.m.s. value of ``signal``."""
    signal = np.asarray(signal, dtype=float)
    return float(np.sqrt(np.mean(signal ** 2)))


def vdv(signal: np.ndarray, rate_hz: float) -> float:
    """Return the fourth-power vibration dose value ``(sum a^4 dt)^(1/4)`` (m/s^1.75)."""
    signal = _check_signal(signal, rate_hz)
    return float((np.sum(signal ** 4) / rate_hz) ** 0.25)


def crest_factor(signal: np.ndarray) -> float:
    """Return the crest factor, peak over r.m.s. (0 for a zero signal)."""
    value = rms(signal)
    return float(np.max(np.abs(signal)) / value) if value > 0 else 0.0


def total_value(a_wx: float, a_wy: float, a_wz: float, k: tuple[float, float, float] = (
        1.0, 1.0, 1.0)) -> float:
    """Return the vibration total value ``sqrt(sum (k_i a_wi)^2)`` (comfort: k = 1)."""
    return float(math.sqrt((k[0] * a_wx) ** 2 + (k[1] * a_wy) ** 2 + (k[2] * a_wz) ** 2))


def comfort_reaction(a_v: float) -> str:
    """Return the ISO 2631-1 Annex C comfort reaction label for a total value (m/s^2)."""
    for bound, label in COMFORT_REACTIONS:
        if a_v < bound:
            return label
    return COMFORT_REACTIONS[-1][1]


def axis_figures(signal: np.ndarray, rate_hz: float, weighting: Weighting) -> dict[str, float]:
    """
    Return the comfort figures of one axis, after removing the signal's mean.

    Returns
    -------
    dict
        ``a_w`` (weighted r.m.s., m/s^2), ``vdv`` (m/s^1.75), ``crest`` (-) and ``peak``
        (largest weighted value, m/s^2).
    """
    signal = _check_signal(signal, rate_hz)
    a_w = weighted(signal - np.mean(signal), rate_hz, weighting)
    return {'a_w': rms(a_w), 'vdv': vdv(a_w, rate_hz), 'crest': crest_factor(a_w),
            'peak': float(np.max(np.abs(a_w)))}


def comfort_summary(trace: Any) -> dict[str, Any]:
    """
    Return the ISO 2631-1 comfort figures at the body IMU of a trace.

    The x and y specific forces are weighted with ``W_d``, z with ``W_k``; each axis's mean
    (gravity and any static tilt) is removed first. The total value uses the comfort k factors
    (all 1).

    Parameters
    ----------
    trace : Trace
        A :class:`ride7dof_ros.core.trace.Trace` with the channels ``imu_ax``, ``imu_ay``,
        ``imu_az``.

    Returns
    -------
    dict
        ``a_wx, a_wy, a_wz`` (m/s^2), ``vdv_x, vdv_y, vdv_z`` (m/s^1.75), ``crest_x, crest_y,
        crest_z``, ``a_v`` (m/s^2), ``vdv_total`` (fourth-root sum of the fourth powers,
        m/s^1.75), ``comfort`` (Annex C label), ``duration`` (s) and ``weightings``.
    """
    rate = float(trace.rate_hz)
    out: dict[str, Any] = {}
    for axis, weighting in (('x', W_D), ('y', W_D), ('z', W_K)):
        figures = axis_figures(trace.channels[f'imu_a{axis}'], rate, weighting)
        out[f'a_w{axis}'] = figures['a_w']
        out[f'vdv_{axis}'] = figures['vdv']
        out[f'crest_{axis}'] = figures['crest']
    out['a_v'] = total_value(out['a_wx'], out['a_wy'], out['a_wz'])
    out['vdv_total'] = float(sum(out[f'vdv_{a}'] ** 4 for a in 'xyz') ** 0.25)
    out['comfort'] = comfort_reaction(out['a_v'])
    out['duration'] = float(trace.time[-1] - trace.time[0])
    out['weightings'] = {'x': W_D.name, 'y': W_D.name, 'z': W_K.name}
    return out


__all__ = ['COMFORT_REACTIONS', 'W_D', 'W_K', 'Weighting', 'axis_figures', 'comfort_reaction',
           'comfort_summary', 'crest_factor', 'rms', 'total_value', 'vdv', 'weighted']
