"""
Where the nominal model's residual lies: by channel, frequency band and time window.

The residual of each channel (:func:`ride7dof_ros.diagnosis.metrics.residuals`, bias removed,
NaN masked) is divided by the channel's scale (:func:`~ride7dof_ros.diagnosis.metrics.
channel_scale`) so that m/s^2 and rad/s channels are comparable, then split exactly into
frequency bands (brick-wall bands of its discrete Fourier transform, which are orthogonal so
their energies add up to the channel's) and summed over time windows. That gives an energy
cube ``E[channel, band, window]``. The energy white sensor noise would put in each cell,
``n_c^2 / s_c^2 * samples_in_window * bins_in_band / bins``, is subtracted (cells are clipped
at zero) so that noise is not reported as gap; when nothing is left beyond noise the raw
energies are used and :attr:`Localization.beyond_noise` is False.

Every grouping is a marginal of the cube, normalised to shares that sum to 1:

``channels``
    the 14 sensor channels of :data:`ride7dof_ros.sensors.CHANNELS`;
``groups``
    the same summed by sensor group (IMU accelerometer, IMU gyro, body corner and wheel
    accelerometers);
``body``
    a separate grouping, with its own cube, of heave, roll and pitch accelerations
    reconstructed from the four body corner accelerometers
    (:func:`~ride7dof_ros.diagnosis.metrics.body_channels`); its shares sum to 1 on their own
    because the same corner signals are already counted in ``channels``;
``bands``
    bands whose edges follow the model's modes (:func:`mode_bands`);
``windows``
    events found in the recorded road (:func:`time_windows`), or fixed spans on a road that is
    active throughout.

Several recordings are aggregated by adding their cubes (each recording normalised by its own
channel scales, so a recording weighs by its length); windows with the same label add up.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ride7dof_ros.diagnosis import metrics
from ride7dof_ros.errors import DiagnosisError
from ride7dof_ros.model import RideModel
from ride7dof_ros.sensors import CHANNELS, IMU_CHANNELS, SPRUNG_CHANNELS, UNSPRUNG_CHANNELS
from ride7dof_ros.trace import Trace
from ride7dof_ros.vehicle import VehicleParams

#: Sensor groups of the channels, in display order: label to channels.
GROUPS = {
    'body IMU accelerometer': IMU_CHANNELS[:3],
    'body IMU gyro': IMU_CHANNELS[3:],
    'body corner accelerometers': SPRUNG_CHANNELS,
    'wheel accelerometers': UNSPRUNG_CHANNELS,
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
    body_fraction = energy[:3].sum(axis=0) / energy.sum(axis=0)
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


@dataclasses.dataclass
class _Cube:
    """Excess energies of one recording or a set: ``energy[channel][band][window]``."""

    channels: list[str]
    bands: list[str]
    windows: list[str]
    energy: np.ndarray
    raw: np.ndarray
    noise: np.ndarray

    def add(self, other: _Cube) -> _Cube:
        channels = list(dict.fromkeys(self.channels + other.channels))
        windows = list(dict.fromkeys(self.windows + other.windows))
        if self.bands != other.bands:
            raise DiagnosisError(f'recordings have different frequency bands '
                                 f'({self.bands} and {other.bands}): use one sample rate')
        out = [np.zeros((len(channels), len(self.bands), len(windows))) for _ in range(3)]
        for cube in (self, other):
            ci = [channels.index(c) for c in cube.channels]
            wi = [windows.index(w) for w in cube.windows]
            for target, source in zip(out, (cube.energy, cube.raw, cube.noise)):
                target[np.ix_(ci, range(len(self.bands)), wi)] += source
        return _Cube(channels, list(self.bands), windows, *out)


def _cube(measured: Trace, predicted: Trace, names: Sequence[str], bands: Sequence[Band],
          windows: Sequence[Window]) -> _Cube:
    names, res = metrics.residuals(measured, predicted, names)
    valid = np.isfinite(res)
    scale = metrics.scale_from(measured.matrix(names))
    noise = metrics.noise_std(measured.matrix(names))
    norm = np.where(valid, res, 0.0) / scale
    n = len(norm)
    spectrum = np.fft.rfft(norm, axis=0)
    freqs = np.fft.rfftfreq(n, measured.dt)
    time = measured.time
    win_masks = [(time >= w.start) & ((time < w.end) | (w is windows[-1])) for w in windows]
    raw = np.zeros((len(names), len(bands), len(windows)))
    expected = np.zeros_like(raw)
    for b, band in enumerate(bands):
        inside = (freqs >= band.low) & ((freqs < band.high) | (b == len(bands) - 1))
        if not inside.any():
            continue
        part = np.fft.irfft(np.where(inside[:, None], spectrum, 0.0), n=n, axis=0)
        fraction = inside.sum() / len(freqs)
        for w, mask in enumerate(win_masks):
            raw[:, b, w] = np.sum(part[mask] ** 2, axis=0)
            expected[:, b, w] = (noise / scale) ** 2 * np.sum(valid[mask], axis=0) * fraction
    return _Cube(list(names), [b.label for b in bands], [w.label for w in windows],
                 np.maximum(raw - expected, 0.0), raw, expected)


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


def _group_of(channel: str) -> str:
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
    text += _describe_bands([bands[b].label for b in bs], bands)
    text += _describe_windows([windows[w] for w in ws], windows)
    if not beyond_noise:
        text = ('The residual is within the sensor noise; of what there is, '
                + text[0].lower() + text[1:])
    return text + '.', float(share)


def _finish(cube: _Cube, body: _Cube | None, bands: Sequence[Band],
            spans: dict[str, list[float]]) -> Localization:
    total_raw = float(cube.raw.sum())
    total_noise = float(cube.noise.sum())
    excess = float(cube.energy.sum())
    # Beyond noise: the excess is more than a tenth of the noise energy and not a trace of it.
    beyond = excess > 0.1 * total_noise and excess > 1e-12 * max(total_raw, 1e-300)
    energy = cube.energy if beyond else cube.raw
    body_energy = None
    if body is not None:
        body_energy = body.energy if beyond and body.energy.sum() > 0 else body.raw
    group_names = [g for g in list(GROUPS) + ['other']
                   if any(_group_of(c) == g for c in cube.channels)]
    cube3 = np.zeros((len(group_names), len(cube.bands), len(cube.windows)))
    for i, channel in enumerate(cube.channels):
        cube3[group_names.index(_group_of(channel))] += energy[i]
    channels = _shares({c: float(energy[i].sum()) for i, c in enumerate(cube.channels)})
    groups = _shares({g: float(cube3[i].sum()) for i, g in enumerate(group_names)})
    band_shares = _shares({b: float(energy[:, i].sum()) for i, b in enumerate(cube.bands)})
    window_shares = _shares({w: float(energy[:, :, i].sum())
                             for i, w in enumerate(cube.windows)})
    body_shares = {} if body_energy is None else _shares(
        {BODY_LABELS.get(c, c): float(body_energy[i].sum()) for i, c in enumerate(body.channels)})
    total = cube3.sum()
    cells = []
    if total > 0:
        for (g, b, w) in itertools.product(*map(range, cube3.shape)):
            cells.append({'group': group_names[g], 'band': cube.bands[b],
                          'window': cube.windows[w], 'share': float(cube3[g, b, w] / total)})
        cells.sort(key=lambda cell: -cell['share'])
    summary, _ = _summary(cube3, group_names, bands, cube.windows, beyond)
    if beyond and body_shares and max(body_shares.values()) > 0.5:
        dof = max(body_shares, key=body_shares.get)
        summary += (f' Of the body motion reconstructed from the corners, '
                    f'{100 * body_shares[dof]:.0f} % is in {dof}.')
    return Localization(channels=channels, groups=groups, body=body_shares, bands=band_shares,
                        windows=window_shares, cells=cells, summary=summary,
                        beyond_noise=bool(beyond),
                        noise_fraction=float(total_noise / total_raw) if total_raw > 0 else 0.0,
                        band_info=list(bands), window_spans=spans)


def localize(measured: Sequence[Trace], predicted: Sequence[Trace],
             params: VehicleParams | None = None,
             names: Sequence[str] | None = None) -> Localization:
    """
    Return where the residual of ``predicted`` against ``measured`` lies, as energy shares.

    Parameters
    ----------
    measured : sequence of Trace
        Recordings.
    predicted : sequence of Trace
        The nominal model's replay of each recording (same samples), such as
        :func:`ride7dof_ros.simulation.replay` gives.
    params : VehicleParams, optional
        The nominal vehicle, for the mode-based bands and the body reconstruction.
    names : sequence of str, optional
        A name per recording for :attr:`Localization.per_recording`.

    Raises
    ------
    DiagnosisError
        When no recording is given, the lists differ in length or the sample rates differ.
    """
    params = params if params is not None else VehicleParams()
    measured, predicted = list(measured), list(predicted)
    if not measured or len(measured) != len(predicted):
        raise DiagnosisError(f'localisation needs one prediction per recording, got '
                             f'{len(measured)} recordings and {len(predicted)} predictions')
    names = list(names) if names is not None else [f'recording {i + 1}'
                                                   for i in range(len(measured))]
    rates = {round(m.rate_hz, 3) for m in measured}
    if len(rates) > 1:
        raise DiagnosisError(f'recordings have different sample rates {sorted(rates)} Hz; '
                             f'resample them to one rate')
    bands = mode_bands(params, measured[0].rate_hz)
    total = body_total = None
    spans: dict[str, list[float]] = {}
    per = []
    for name, meas, pred in zip(names, measured, predicted):
        windows = time_windows(meas)
        own_spans = {w.label: [round(w.start, 4), round(w.end, 4)] for w in windows}
        for label, span in own_spans.items():
            spans.setdefault(label, span)
        sensors = [c for c in CHANNELS if c in meas.channels and c in pred.channels]
        if not sensors:
            raise DiagnosisError(f'{name}: measured and predicted traces share no channel')
        cube = _cube(meas, pred, sensors, bands, windows)
        body = None
        meas_b, pred_b = metrics.body_channels(meas, params), metrics.body_channels(pred, params)
        if all(c in meas_b.channels and c in pred_b.channels for c in metrics.BODY_CHANNELS):
            body = _cube(meas_b, pred_b, metrics.BODY_CHANNELS, bands, windows)
        result = _finish(cube, body, bands, own_spans)
        entry = {'name': name}
        entry.update({k: v for k, v in result.to_dict().items()
                      if k not in ('per_recording', 'band_info', 'cells')})
        entry['cells'] = result.cells[:10]
        per.append(entry)
        total = cube if total is None else total.add(cube)
        if body is not None:
            body_total = body if body_total is None else body_total.add(body)
    result = _finish(total, body_total, bands, spans)
    result.per_recording = per
    return result


__all__ = ['BODY_LABELS', 'Band', 'GROUPS', 'Localization', 'Window', 'detect_events',
           'localize', 'mode_bands', 'time_windows']
