# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The four panels of the seed's Figs. 2-5 (the pitch test), computed from any recording.

The seed (Abu Bakar, Mohd Samin & Abd Aziz, 2014) validates its model with four plots of the
pitch test over 0-3.5 s: Fig. 2 jerk, Fig. 3 vertical acceleration, Fig. 4 vertical
displacement, Fig. 5 pitch rate. Only their axis ranges are known (:data:`PAPER_PANELS`). This
module computes the same four quantities from a :class:`~ride7dof_ros.core.trace.Trace` (a
recording, a simulation or a model replay), treating every trace alike, so that a measured and
a simulated test are drawn the same way:

- **Rest levels.** The rest window is the recording before the road (or an actuator) first
  moves, less :attr:`PaperSettings.rest_margin`; when it lasts at least
  :attr:`PaperSettings.min_rest`, the mean of each channel over it is that channel's rest level
  (gravity plus the accelerometer's bias, the gyro's bias). Without one, the rest levels are
  ``gravity`` and 0.
- **Vertical acceleration** (Fig. 3): the body IMU's vertical specific force ``imu_az`` minus
  its rest level.
- **Jerk** (Fig. 2): the vertical acceleration through a zero-phase Butterworth low-pass
  (:attr:`PaperSettings.jerk_order`, cut-off :attr:`PaperSettings.jerk_cutoff_hz`, run forwards
  and backwards, so the magnitude at the cut-off is 1/2 and there is no delay), then a central
  difference. The bump's ramps last 0.02 m / 5.56 m/s = 3.6 ms and the damper passes the
  wheel's velocity straight to the body, so the body's jerk has content far above the ride
  modes: measured on the noise-free pitch test at 1 kHz, a 30 Hz cut-off halves the jerk peak,
  100 Hz lowers it by 4-7 % and 150 Hz by 1-2 %, while 150 Hz still cuts the accelerometer's
  white noise above it (with the node's default noise, 0.05 m/s^2 per sample, the jerk's noise
  is ~12 m/s^3 r.m.s. against 36 m/s^3 without the filter). The cut-off is lowered to 40 % of
  the sample rate for recordings sampled below 375 Hz.
- **Vertical displacement** (Fig. 4): a recording has no heave channel, so the heave comes
  from the measurement itself, not from a model (a model would show the nominal's heave for a
  car that differs from it, which is the very gap the figure should show). The body IMU's
  specific force is turned to the world vertical with the roll and pitch angles integrated from
  its rates (the rest levels removed), minus its rest level, and integrated twice from rest.
  When the road has been still for :attr:`PaperSettings.settle` at the end, the car is at rest
  again over the last :attr:`PaperSettings.end_window`: there its velocity is zero and its heave
  is the static heave on the final road (:meth:`RideModel.equilibrium`); an acceleration error
  ``c0 + c1 t`` (a residual bias and a drift) is fitted to these two conditions and removed.
  Without such an end, only the rest level is removed (:attr:`PaperSignals.heave_anchored`
  is false). Against the simulator's true heave on the 5 s pitch test (measured, see
  ``test/test_paper_figures.py``): noise-free within 0.003 mm for the K_t 230 kN/m car and
  0.6 mm for the published one (its slow tail has not died out at 5 s: -0.24 mm over the last
  0.5 s); with the node's default noise and bias 1-3 mm (10 seeds), against 13 mm expected
  from the rest-level bias alone. Without the fitted drift ``c1`` (bias only) it is 2-6 mm.
- **Pitch rate** (Fig. 5): the body IMU's ``imu_wy`` minus its rest level; nose down is
  positive (INTERFACE.md).

Missing samples (NaN: a sensor published at a fraction of the rate, a lost message) are
interpolated linearly in time first.

Peaks are taken over the whole trace. Nothing here imports rclpy, io or the diagnosis.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.integrate
import scipy.signal

from ride7dof_ros.core.model import RideModel
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.errors import ParameterError, RecordingError

#: The channels the panels need.
PAPER_CHANNELS = ('imu_az', 'imu_wx', 'imu_wy')
#: Road or force change (m or N) that counts as the start of the test.
_MOVE_TOL = 1e-5


@dataclasses.dataclass(frozen=True)
class PaperPanel:
    """
    One of the seed's four validation plots.

    Attributes
    ----------
    figure : int
        Figure number in the seed.
    key : str
        Attribute of :class:`PaperSignals` it shows.
    quantity : str
        What it shows.
    unit : str
        Unit of the values.
    low, high : float
        The paper's axis range (unit above).
    """

    figure: int
    key: str
    quantity: str
    unit: str
    low: float
    high: float


#: The seed's Figs. 2-5 and their axis ranges (the text gives nothing else about them).
PAPER_PANELS: tuple[PaperPanel, ...] = (
    PaperPanel(2, 'jerk', 'jerk', 'm/s^3', -1000.0, 1000.0),
    PaperPanel(3, 'vertical_acceleration', 'vertical acceleration', 'm/s^2', -20.0, 15.0),
    PaperPanel(4, 'heave', 'vertical displacement', 'm', -0.01, 0.04),
    PaperPanel(5, 'pitch_rate', 'pitch rate', 'rad/s', -0.25, 0.35),
)
#: The paper's time axis (s).
PAPER_TIME_RANGE = (0.0, 3.5)


@dataclasses.dataclass(frozen=True)
class PaperSettings:
    """
    How the panels are computed from a trace.

    Attributes
    ----------
    jerk_cutoff_hz : float
        Cut-off of the zero-phase low-pass before the jerk's differentiation (Hz).
    jerk_order : int
        Order of that Butterworth filter (run twice: forwards and backwards).
    rest_margin : float
        Time before the road first moves that is left out of the rest window (s).
    min_rest : float
        Shortest rest window whose mean is used as the rest level (s).
    settle : float
        Time the road must have been still before the end for the car to count as at rest
        again (s).
    end_window : float
        Final span over which the car is taken as at rest again (s).
    """

    jerk_cutoff_hz: float = 150.0
    jerk_order: int = 4
    rest_margin: float = 0.05
    min_rest: float = 0.2
    settle: float = 2.5
    end_window: float = 0.5

    def __post_init__(self) -> None:
        for name in ('jerk_cutoff_hz', 'rest_margin', 'min_rest', 'settle', 'end_window'):
            value = getattr(self, name)
            if (isinstance(value, bool) or not isinstance(value, (int, float))
                    or not math.isfinite(value) or value < 0.0):
                raise ParameterError(f'paper figure setting {name} must be a non-negative '
                                     f'number, got {value!r}')
        if self.jerk_cutoff_hz <= 0.0:
            raise ParameterError(f'paper figure setting jerk_cutoff_hz must be positive, got '
                                 f'{self.jerk_cutoff_hz!r}')
        if not isinstance(self.jerk_order, int) or isinstance(self.jerk_order, bool) \
                or not 1 <= self.jerk_order <= 10:
            raise ParameterError(f'paper figure setting jerk_order must be an integer from 1 '
                                 f'to 10, got {self.jerk_order!r}')
        if self.end_window > self.settle:
            raise ParameterError(f'paper figure setting end_window ({self.end_window} s) must '
                                 f'not exceed settle ({self.settle} s)')


@dataclasses.dataclass(frozen=True)
class PaperSignals:
    """
    The four panels of one trace.

    Attributes
    ----------
    time : ndarray, shape (N,)
        Sample times from the trace's start (s).
    jerk : ndarray, shape (N,)
        Body vertical jerk (m/s^3).
    vertical_acceleration : ndarray, shape (N,)
        Body vertical acceleration, ``imu_az`` minus its rest level (m/s^2).
    heave : ndarray, shape (N,)
        Body vertical displacement from the start, up + (m).
    pitch_rate : ndarray, shape (N,)
        Body pitch rate, nose down + (rad/s).
    jerk_cutoff_hz : float
        The low-pass cut-off actually used for the jerk (Hz).
    rest_until : float or None
        End of the rest window (s); ``None`` when there was none.
    heave_anchored : bool
        Whether the heave's drift was removed with the car at rest at the end.
    """

    time: np.ndarray
    jerk: np.ndarray
    vertical_acceleration: np.ndarray
    heave: np.ndarray
    pitch_rate: np.ndarray
    jerk_cutoff_hz: float
    rest_until: float | None
    heave_anchored: bool

    def peaks(self) -> dict[str, tuple[float, float]]:
        """Return ``{panel key: (largest, smallest)}`` over the whole trace."""
        return {panel.key: (float(np.max(getattr(self, panel.key))),
                            float(np.min(getattr(self, panel.key))))
                for panel in PAPER_PANELS}


def _first_move(trace: Trace) -> float | None:
    """Return the time the road or an actuator first leaves its starting value, or None."""
    moved = np.any(np.abs(trace.road - trace.road[0]) > _MOVE_TOL, axis=1)
    moved |= np.any(np.abs(trace.forces - trace.forces[0]) > _MOVE_TOL, axis=1)
    index = np.flatnonzero(moved)
    return float(trace.time[index[0]]) if index.size else None


def _last_move(trace: Trace) -> float | None:
    """Return the time the road or an actuator last changes, or None when they never do."""
    moved = np.any(np.abs(trace.road - trace.road[-1]) > _MOVE_TOL, axis=1)
    moved |= np.any(np.abs(trace.forces - trace.forces[-1]) > _MOVE_TOL, axis=1)
    index = np.flatnonzero(moved)
    return float(trace.time[index[-1]]) if index.size else None


def _filled(time: np.ndarray, values: np.ndarray, name: str) -> np.ndarray:
    """
    Return a channel with its missing (NaN) samples interpolated linearly in time.

    A recording reads a sensor published at a fraction of the fastest rate, or a lost message,
    as NaN between its samples.
    """
    values = np.asarray(values, dtype=float)
    good = np.isfinite(values)
    if good.all():
        return values
    if good.sum() < 2:
        raise RecordingError(f'channel {name} has fewer than two finite samples')
    return np.interp(time, time[good], values[good])


def _zero_phase_lowpass(values: np.ndarray, cutoff_hz: float, rate_hz: float,
                        order: int) -> np.ndarray:
    """Return ``values`` through a zero-phase Butterworth low-pass."""
    sos = scipy.signal.butter(order, cutoff_hz, fs=rate_hz, output='sos')
    # sosfiltfilt needs more samples than its default padding; shorter traces are not filtered.
    if len(values) <= 3 * (2 * len(sos) + 1):
        return values
    return scipy.signal.sosfiltfilt(sos, values)


def _anchor_heave(time: np.ndarray, acc: np.ndarray, start: float, end_mask: np.ndarray,
                  end_heave: float) -> np.ndarray:
    """
    Integrate ``acc`` twice from rest and remove a fitted drift ``c0 + c1 (t - start)``.

    The drift is fitted so that over ``end_mask`` the mean velocity is 0 and the mean heave is
    ``end_heave``.
    """
    velocity = scipy.integrate.cumulative_trapezoid(acc, time, initial=0.0)
    heave = scipy.integrate.cumulative_trapezoid(velocity, time, initial=0.0)
    tau = np.maximum(time - start, 0.0)
    # Velocity and heave of a unit bias (c0) and of a unit drift (c1) acting from ``start``.
    basis_v = np.column_stack([tau, tau ** 2 / 2.0])
    basis_z = np.column_stack([tau ** 2 / 2.0, tau ** 3 / 6.0])
    lhs = np.vstack([basis_v[end_mask].mean(axis=0), basis_z[end_mask].mean(axis=0)])
    rhs = np.array([velocity[end_mask].mean(), heave[end_mask].mean() - end_heave])
    try:
        coeffs = np.linalg.solve(lhs, rhs)
    except np.linalg.LinAlgError:
        return heave
    return heave - basis_z @ coeffs


def paper_signals(trace: Trace, params: VehicleParams | None = None,
                  settings: PaperSettings | None = None) -> PaperSignals:
    """
    Compute the four panels of the seed's Figs. 2-5 from a trace (see the module notes).

    Parameters
    ----------
    trace : Trace
        A recording, simulation or replay with the body IMU channels (:data:`PAPER_CHANNELS`).
    params : VehicleParams, optional
        The vehicle, for the gravity (when there is no rest window) and the static heave on the
        final road; nominal by default.
    settings : PaperSettings, optional
        Filtering and rest windows; the defaults by default.

    Returns
    -------
    PaperSignals

    Raises
    ------
    RecordingError
        When the trace lacks a body IMU channel.
    """
    params = params if params is not None else VehicleParams()
    settings = settings if settings is not None else PaperSettings()
    missing = [name for name in PAPER_CHANNELS if name not in trace.channels]
    if missing:
        raise RecordingError(f'the paper figures need the body IMU channels '
                             f'{", ".join(PAPER_CHANNELS)}; the trace lacks '
                             f'{", ".join(missing)}')
    time = np.asarray(trace.time, dtype=float)
    az, wx, wy = (_filled(time, trace.channels[name], name) for name in PAPER_CHANNELS)

    first = _first_move(trace)
    rest_until = None
    if first is not None and first - settings.rest_margin >= settings.min_rest:
        rest_until = first - settings.rest_margin
    elif first is None and time[-1] >= settings.min_rest:
        rest_until = float(time[-1])
    rest = time <= rest_until if rest_until is not None else None

    def rest_level(values: np.ndarray, default: float) -> float:
        return float(np.mean(values[rest])) if rest is not None else default

    vertical = az - rest_level(az, params.gravity)
    pitch_rate = wy - rest_level(wy, 0.0)

    rate = trace.rate_hz
    cutoff = min(settings.jerk_cutoff_hz, 0.4 * rate)
    smooth = _zero_phase_lowpass(vertical, cutoff, rate, settings.jerk_order)
    jerk = np.gradient(smooth, time)

    # World-vertical specific force: the third row of R = Ry(theta) Rx(phi) applied to the
    # IMU's specific force, with small-angle roll and pitch from the rates (lateral and
    # longitudinal forces are small in a ride test; the x and y axes are used when recorded).
    roll = scipy.integrate.cumulative_trapezoid(wx - rest_level(wx, 0.0), time, initial=0.0)
    pitch = scipy.integrate.cumulative_trapezoid(pitch_rate, time, initial=0.0)
    fx, fy = (_filled(time, trace.channels[name], name) if name in trace.channels
              else np.zeros_like(az) for name in ('imu_ax', 'imu_ay'))
    world = (-np.sin(pitch) * fx + np.cos(pitch) * np.sin(roll) * fy
             + np.cos(pitch) * np.cos(roll) * az)
    world_acc = world - rest_level(world, params.gravity)

    start = rest_until if rest_until is not None else 0.0
    last = _last_move(trace)
    still_since = last if last is not None else 0.0
    anchored = (first is not None and time[-1] - still_since >= settings.settle
                and time[-1] - settings.end_window > start)
    if anchored:
        model = RideModel(params)
        end_heave = float(model.equilibrium(trace.road[-1], trace.forces[-1])[0]
                          - model.equilibrium(trace.road[0], trace.forces[0])[0])
        end_mask = time >= time[-1] - settings.end_window
        heave = _anchor_heave(time, world_acc, start, end_mask, end_heave)
    else:
        velocity = scipy.integrate.cumulative_trapezoid(world_acc, time, initial=0.0)
        heave = scipy.integrate.cumulative_trapezoid(velocity, time, initial=0.0)
    return PaperSignals(time=time, jerk=jerk, vertical_acceleration=vertical, heave=heave,
                        pitch_rate=pitch_rate, jerk_cutoff_hz=float(cutoff),
                        rest_until=rest_until, heave_anchored=bool(anchored))


def plausibility(params: VehicleParams) -> dict[str, float]:
    """
    Return the figures that tell a plausible passenger car's parameters from a misprint.

    Per front corner (its static load from the CG position): ``tire_sag_m``, the static tire
    deflection under the corner's weight (m; 0.01-0.03 for a car tire); ``wheel_hop_hz``, the
    wheel's frequency on spring and tire with the body held, ``sqrt((K_s + K_t) / m_u) / 2 pi``
    (Hz; 10-15 for a car); ``body_hz``, the body's on the spring and tire in series with the
    corner's share of the sprung mass (Hz; 1-1.5); ``body_damping_ratio``, ``C_s / (2 sqrt(k m))``
    with that series rate ``k``. For the whole body: ``dynamic_index``, ``I_yy / (M l_f l_r)``
    (about 1 for a car: front and rear then move nearly independently).

    Parameters
    ----------
    params : VehicleParams
        The vehicle.
    """
    loads = RideModel(params).static_loads()
    corner_mass = params.mass * params.l_r / params.wheelbase / 2.0
    series = params.ks_front * params.kt_front / (params.ks_front + params.kt_front)
    return {
        'tire_sag_m': float(loads['tire_sag'][0]),
        'wheel_hop_hz': math.sqrt((params.ks_front + params.kt_front) / params.mu_front)
        / (2.0 * math.pi),
        'body_hz': math.sqrt(series / corner_mass) / (2.0 * math.pi),
        'body_damping_ratio': params.cs_front / (2.0 * math.sqrt(series * corner_mass)),
        'dynamic_index': params.iyy / (params.mass * params.l_f * params.l_r),
    }


def peak_table(rows: dict[str, PaperSignals]) -> str:
    """
    Return a plain-text table of each trace's peaks beside the paper's axis ranges.

    Parameters
    ----------
    rows : dict of str to PaperSignals
        Label to panels, in the order to print.
    """
    names = {'jerk': 'jerk', 'vertical_acceleration': 'vert. accel.',
             'heave': 'vert. displ.', 'pitch_rate': 'pitch rate'}
    width = min(max([len('paper axis range')] + [len(label) for label in rows]), 48) + 2
    lines = [' ' * width + ''.join(f'{f"Fig. {p.figure} {names[p.key]} ({p.unit})":>30s}'
                                   for p in PAPER_PANELS),
             f'{"paper axis range":{width}s}' + ''.join(
                 f'{_fmt_pair(p.key, p.high, p.low):>30s}' for p in PAPER_PANELS)]
    for label, signals in rows.items():
        peaks = signals.peaks()
        lines.append(f'{label[:width - 2]:{width}s}' + ''.join(
            f'{_fmt_pair(p.key, *peaks[p.key]):>30s}' for p in PAPER_PANELS))
    return '\n'.join(lines)


def _fmt_pair(key: str, high: float, low: float) -> str:
    """Format a (largest, smallest) pair with the panel's precision."""
    digits = {'jerk': 0, 'vertical_acceleration': 2, 'heave': 4, 'pitch_rate': 3}[key]
    return f'{high:+.{digits}f} / {low:+.{digits}f}'


__all__ = ['PAPER_CHANNELS', 'PAPER_PANELS', 'PAPER_TIME_RANGE', 'PaperPanel', 'PaperSettings',
           'PaperSignals', 'paper_signals', 'peak_table', 'plausibility']
