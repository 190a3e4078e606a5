"""
The gap diagnosis report: ``report.json`` for programs and a self-contained ``report.html``.

``report.json`` holds the keys INTERFACE.md fixes (``verdict``, ``ranking``,
``localization``: of the nominal model on the train recordings) and also
``remaining_localization`` (the same for the model with the accepted effects, None when none
is accepted), ``summary`` (plain-language lines), ``errors`` (NRMSE before and
after the accepted effects, overall and per channel, for every train and holdout recording and
pooled per set), ``unidentifiable`` (effect to reason), ``noise_floor`` (per channel, median
over the train recordings), ``gap_beyond_noise``, ``steps`` (the selection's forward steps),
``versions``, ``inputs`` and ``created``.

``report.html`` embeds its figures as base64 PNG and its style inline: no script, no external
file. Sections: verdict and summary; where the gap lies (tables and bar charts); measured,
nominal and fitted traces of the most affected channels around the events; residual spectra;
the ranking with uncertainties; errors before and after per recording.

:func:`check_output` refuses an output directory that already holds a ``report.json`` unless
``force`` is given, so that a finished diagnosis is not overwritten by accident.
"""

from __future__ import annotations

import base64
import dataclasses
import datetime
import html
import io
import json
import math
import platform
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import scipy.signal

from ride7dof_ros import __version__
from ride7dof_ros.core.sensors import CHANNELS
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.diagnosis import metrics
from ride7dof_ros.diagnosis.localization import (
    Localization,
    detect_events,
    group_of,
    localize,
)
from ride7dof_ros.errors import DiagnosisError

#: Channel units for axis labels.
UNITS = {c: ('rad/s' if c.startswith('imu_w') else 'm/s^2') for c in CHANNELS}
#: Keys of every ``ranking`` entry (INTERFACE.md).
RANKING_KEYS = ('effect', 'params', 'train_nrmse_before', 'train_nrmse_after',
                'holdout_nrmse_before', 'holdout_nrmse_after')
#: Colours of the measured, nominal and fitted curves.
COLOURS = {'measured': '#222222', 'nominal': '#d62728', 'fitted': '#1f77b4'}


def check_output(out_dir: str | Path, force: bool = False) -> Path:
    """
    Return ``out_dir`` as a path after checking that a report may be written there.

    Raises
    ------
    DiagnosisError
        When ``out_dir/report.json`` exists and ``force`` is False, or ``out_dir`` is a file.
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise DiagnosisError(f'report output {out} exists and is not a directory')
    if (out / 'report.json').exists() and not force:
        raise DiagnosisError(f'{out / "report.json"} exists; choose another --out or pass '
                             f'--force to overwrite it')
    return out


def jsonable(value: Any) -> Any:
    """Return ``value`` with numpy scalars and arrays, tuples, paths and dataclasses as JSON."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return jsonable(dataclasses.asdict(value))
    if isinstance(value, (list, tuple, set, frozenset)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer, int)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        value = float(value)
        return value if math.isfinite(value) else None
    if isinstance(value, Path):
        return str(value)
    if value is None or isinstance(value, str):
        return value
    return str(value)


def recording_errors(measured: Trace, nominal: Trace, fitted: Trace,
                     peers: Sequence[Trace] = ()) -> dict[str, Any]:
    """
    Return the NRMSE of the nominal and the fitted model on one recording.

    Returns
    -------
    dict
        ``before`` and ``after`` (overall, :func:`~ride7dof_ros.diagnosis.metrics.nrmse`),
        ``shrink`` (``1 - after / before``), ``energy_before``, ``energy_after`` and
        ``noise_energy`` (mean squared normalised residual over the active channels, and what
        the sensor noise gives), ``excess_shrink`` (share of the energy beyond noise that the
        fitted model removes; None when the nominal model is within noise) and ``channels``:
        channel to ``{'before', 'after'}``.
    """
    before, per_before = metrics.nrmse(measured, nominal, peers=peers)
    after, per_after = metrics.nrmse(measured, fitted, peers=peers)
    names = [c for c in per_before if c in per_after]
    values = measured.matrix(names)
    noise = metrics.trace_noise(measured, names, peers)
    scale = metrics.scale_from(values, noise)
    active = metrics.active_mask(values, noise)

    def energy(predicted: Trace) -> float:
        _, res = metrics.residuals(measured, predicted, names)
        return float(np.nanmean((res / scale)[:, active] ** 2))

    e_before, e_after = energy(nominal), energy(fitted)
    e_noise = float(np.mean((noise / scale)[active] ** 2))
    return {'before': before, 'after': after,
            'shrink': 1.0 - after / before if before > 0 else 0.0,
            'energy_before': e_before, 'energy_after': e_after, 'noise_energy': e_noise,
            'excess_shrink': _excess_shrink(e_before, e_after, e_noise),
            'channels': {c: {'before': per_before[c], 'after': per_after.get(c)}
                         for c in per_before}}


def _excess_shrink(before: float, after: float, noise: float) -> float | None:
    """Return the share of the energy beyond noise removed, None when none is beyond noise."""
    if before <= noise:
        return None
    return 1.0 - max(after - noise, 0.0) / (before - noise)


def _pooled(entries: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Return the mean overall and per-channel errors over a set of recordings."""
    if not entries:
        return {}
    before = float(np.mean([e['before'] for e in entries]))
    after = float(np.mean([e['after'] for e in entries]))
    energies = {k: float(np.sum([e[k] for e in entries]))
                for k in ('energy_before', 'energy_after', 'noise_energy')}
    channels = {}
    for c in entries[0]['channels']:
        values = [e['channels'][c] for e in entries if c in e['channels']]
        channels[c] = {k: float(np.mean([v[k] for v in values if v[k] is not None]))
                       for k in ('before', 'after')}
    return {'before': before, 'after': after,
            'shrink': 1.0 - after / before if before > 0 else 0.0,
            'excess_shrink': _excess_shrink(energies['energy_before'], energies['energy_after'],
                                            energies['noise_energy']),
            'channels': channels}


def _versions() -> dict[str, str]:
    import matplotlib

    return {'ride7dof_ros': __version__, 'python': platform.python_version(),
            'numpy': np.__version__, 'scipy': scipy.__version__,
            'matplotlib': matplotlib.__version__}


def verdict_sentence(verdict: Sequence[str], beyond_noise: bool) -> str:
    """Return the verdict as a sentence."""
    if not verdict:
        return ('Verdict: no gap beyond the sensor noise; the nominal model matches the '
                'recordings.' if not beyond_noise else
                'Verdict: [] (no effect accepted).')
    if list(verdict) == ['unexplained']:
        return ('Verdict: unexplained. There is a gap beyond noise, but no candidate effect '
                'explains it.')
    return 'Verdict: ' + ', then '.join(verdict) + '.'


def shrink_sentence(errors: Mapping[str, Any]) -> str:
    """Return how far the holdout (or else train) error shrinks, as a sentence."""
    for key, word in (('holdout', 'holdout'), ('train', 'train')):
        pooled = errors.get(f'{key}_pooled') or {}
        if pooled:
            text = (f'{word.capitalize()} NRMSE {pooled["before"]:.3f} -> {pooled["after"]:.3f}'
                    f' ({100 * pooled["shrink"]:.0f} % shrink, mean over {len(errors[key])} '
                    f'recordings)')
            if pooled.get('excess_shrink') is not None:
                text += (f'; {100 * pooled["excess_shrink"]:.0f} % of the error beyond sensor '
                         f'noise removed')
            return text + '.'

    return ''


# ----------------------------------------------------------------------------------- figures

def _short(name: str) -> str:
    """Return the last path component of a recording name."""
    return Path(str(name)).name or str(name)


def _figure_png(fig) -> str:
    buffer = io.BytesIO()
    fig.savefig(buffer, format='png', dpi=90, bbox_inches='tight')
    import matplotlib.pyplot as plt

    plt.close(fig)
    return base64.b64encode(buffer.getvalue()).decode('ascii')


def _pyplot():
    import matplotlib

    matplotlib.use('Agg', force=True)
    import matplotlib.pyplot as plt

    return plt


def _share_bars(localization: Localization) -> str:
    plt = _pyplot()
    groupings = [('channels', 'sensor channels'), ('body', 'body motion (from corners)'),
                 ('bands', 'frequency bands'), ('windows', 'time windows')]
    fig, axes = plt.subplots(1, 4, figsize=(15, 3.6),
                             gridspec_kw={'width_ratios': [3.2, 1, 1.8, 1.5]})
    for ax, (key, title) in zip(axes, groupings):
        shares = getattr(localization, key)
        labels = list(shares)
        ax.bar(range(len(labels)), [100 * shares[k] for k in labels], color='#4c72b0')
        ax.set_xticks(range(len(labels)))
        ax.set_xticklabels(labels, rotation=60, ha='right', fontsize=8)
        ax.set_title(title, fontsize=10)
        ax.set_ylim(0, 100)
        ax.grid(axis='y', alpha=0.3)
    axes[0].set_ylabel('share of residual energy (%)')
    return _figure_png(fig)


def _overlay(measured: Trace, nominal: Trace, fitted: Trace | None, channels: Sequence[str],
             title: str) -> str:
    plt = _pyplot()
    events = detect_events(measured)
    t = measured.time
    if 'front_impact' in events:
        lo = max(0.0, events['front_impact'] - 0.3)
        hi = min(t[-1], events.get('rear_impact', events['front_impact']) + 1.7)
    else:
        lo, hi = 0.0, min(t[-1], 5.0)
    sel = (t >= lo) & (t <= hi)
    fig, axes = plt.subplots(len(channels), 1, figsize=(10, 2.3 * len(channels)), sharex=True,
                             squeeze=False)
    for ax, channel in zip(axes[:, 0], channels):
        m = measured.channels[channel]
        p = nominal.channels[channel]
        bias = np.nanmean(m - p)
        ax.plot(t[sel], (m - bias)[sel], color=COLOURS['measured'], lw=0.8,
                label='measured (bias removed)')
        ax.plot(t[sel], p[sel], color=COLOURS['nominal'], lw=1.1, label='nominal model')
        if fitted is not None and channel in fitted.channels:
            ax.plot(t[sel], fitted.channels[channel][sel], color=COLOURS['fitted'], lw=1.1,
                    ls='--', label='fitted model')
        for name, when in events.items():
            if name in ('front_impact', 'rear_impact') and lo <= when <= hi:
                ax.axvline(when, color='#888888', lw=0.8, ls=':')
        ax.set_ylabel(f'{channel}\n({UNITS.get(channel, "")})', fontsize=8)
        ax.grid(alpha=0.3)
    axes[0, 0].set_title(title, fontsize=10)
    axes[0, 0].legend(fontsize=8, loc='upper right')
    axes[-1, 0].set_xlabel('time from first sample (s); dotted: front and rear impact')
    return _figure_png(fig)


def _spectra(measured: Sequence[Trace], nominal: Sequence[Trace],
             fitted: Sequence[Trace] | None, localization: Localization,
             channels: Sequence[str]) -> str:
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(channels), figsize=(4.2 * len(channels), 3.4),
                             squeeze=False)
    for ax, channel in zip(axes[0], channels):
        for label, predictions in (('nominal', nominal), ('fitted', fitted)):
            if predictions is None:
                continue
            psds = []
            for meas, pred in zip(measured, predictions):
                _, res = metrics.residuals(meas, pred, [channel])
                scale = metrics.scale_from(meas.matrix([channel]))[0]
                values = np.nan_to_num(res[:, 0]) / scale
                nper = min(len(values), int(round(2.0 * meas.rate_hz)))
                freqs, psd = scipy.signal.welch(values, fs=meas.rate_hz, nperseg=nper)
                psds.append(psd)
            ax.loglog(freqs[1:], np.mean(psds, axis=0)[1:], color=COLOURS[label], lw=1.0,
                      label=f'{label} residual')
        # One-sided PSD of white noise of the measured noise floor, in the same units.
        floor = np.mean([(metrics.noise_std(m.matrix([channel]))[0]
                          / metrics.scale_from(m.matrix([channel]))[0]) ** 2 * 2.0 / m.rate_hz
                         for m in measured])
        ax.axhline(floor, color='#777777', lw=0.9, ls='--', label='sensor noise')
        for band in localization.band_info[1:]:
            ax.axvline(band.low, color='#ff7f0e', lw=0.9, ls=':')
        ax.set_title(channel, fontsize=10)
        ax.set_xlabel('frequency (Hz); dotted: band edges')
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel('PSD of residual / scale (1/Hz)')
    axes[0, 0].legend(fontsize=8)
    return _figure_png(fig)


def _before_after(errors: Mapping[str, Any]) -> str:
    plt = _pyplot()
    rows = [(f'train: {_short(e["name"])}', e) for e in errors.get('train', [])]
    rows += [(f'holdout: {_short(e["name"])}', e) for e in errors.get('holdout', [])]
    fig, ax = plt.subplots(figsize=(max(5.0, 1.2 * len(rows) + 2), 3.4))
    x = np.arange(len(rows))
    ax.bar(x - 0.2, [e['before'] for _, e in rows], 0.4, color=COLOURS['nominal'],
           label='nominal model')
    ax.bar(x + 0.2, [e['after'] for _, e in rows], 0.4, color=COLOURS['fitted'],
           label='with accepted effects')
    ax.set_xticks(x)
    ax.set_xticklabels([label for label, _ in rows], rotation=30, ha='right', fontsize=8)
    ax.set_ylabel('NRMSE (mean over active channels)')
    ax.legend(fontsize=8)
    ax.grid(axis='y', alpha=0.3)
    return _figure_png(fig)


# -------------------------------------------------------------------------------------- html

_CSS = """
body { font-family: sans-serif; max-width: 1200px; margin: 1em auto; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.5em 0; font-size: 0.85em; }
td, th { border: 1px solid #ccc; padding: 2px 6px; text-align: right; }
th { background: #f0f0f0; } td.l, th.l { text-align: left; }
.verdict { font-size: 1.2em; font-weight: bold; }
img { max-width: 100%; }
.small { color: #666; font-size: 0.85em; }
"""


def _esc(value: Any) -> str:
    return html.escape(str(value))


def _num(value: Any, digits: int = 3) -> str:
    if value is None:
        return '-'
    if isinstance(value, (int, float, np.floating)) and math.isfinite(float(value)):
        return f'{float(value):.{digits}f}'
    return _esc(value)


def _pct(value: Any) -> str:
    return '-' if value is None else f'{100 * float(value):.0f} %'


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]], left: int = 1) -> str:
    head = ''.join(f'<th class="l">{_esc(h)}</th>' if i < left else f'<th>{_esc(h)}</th>'
                   for i, h in enumerate(header))
    body = []
    for row in rows:
        cells = ''.join(f'<td class="l">{c}</td>' if i < left else f'<td>{c}</td>'
                        for i, c in enumerate(row))
        body.append(f'<tr>{cells}</tr>')
    return f'<table><tr>{head}</tr>{"".join(body)}</table>'


def _shares_table(shares: Mapping[str, float], title: str) -> str:
    rows = [(_esc(k), f'{100 * v:.1f}') for k, v in shares.items()]
    return _table([title, 'share (%)'], rows)


def _img(data: str, alt: str) -> str:
    return f'<img alt="{_esc(alt)}" src="data:image/png;base64,{data}">'


def _params_text(params: Any) -> str:
    if not params:
        return ''
    if isinstance(params, Mapping):
        return ', '.join(f'{k}={_num(v, 4) if isinstance(v, (int, float)) else _esc(v)}'
                         for k, v in params.items())
    return _esc(params)


def _ranking_table(ranking: Sequence[Mapping[str, Any]]) -> str:
    rows = []
    for entry in ranking:
        ci = entry.get('gain_ci')
        gain = _num(entry.get('gain'))
        if isinstance(ci, (list, tuple)) and len(ci) == 2:
            gain += f' [{_num(ci[0])}, {_num(ci[1])}]'
        rows.append((_esc(entry.get('effect')), _params_text(entry.get('params')),
                     _num(entry.get('train_nrmse_before')), _num(entry.get('train_nrmse_after')),
                     _num(entry.get('holdout_nrmse_before')),
                     _num(entry.get('holdout_nrmse_after')), gain,
                     _esc(entry.get('identifiable', '-')), _esc(entry.get('accepted', '-'))))
    return _table(['effect', 'params', 'train before', 'train after', 'holdout before',
                   'holdout after', 'holdout gain [CI]', 'identifiable', 'accepted'], rows,
                  left=2)


def _errors_tables(errors: Mapping[str, Any]) -> str:
    parts = []
    rows = []
    for key in ('train', 'holdout'):
        for entry in errors.get(key, []):
            rows.append((f'{key}: {_esc(entry["name"])}', _num(entry['before']),
                         _num(entry['after']), f'{100 * entry["shrink"]:.0f} %',
                         _pct(entry.get('excess_shrink'))))
        pooled = errors.get(f'{key}_pooled')
        if pooled:
            rows.append((f'<b>{key}, mean</b>', _num(pooled['before']), _num(pooled['after']),
                         f'{100 * pooled["shrink"]:.0f} %', _pct(pooled.get('excess_shrink'))))
    parts.append(_table(['recording', 'NRMSE before', 'NRMSE after', 'shrink',
                         'beyond-noise error removed'], rows))
    entries = [(f'{k}: {e["name"]}', e) for k in ('train', 'holdout') for e in errors.get(k, [])]
    if entries:
        channels = list(entries[0][1]['channels'])
        header = ['channel'] + [f'{label} before/after' for label, _ in entries]
        rows = []
        for c in channels:
            row = [_esc(c)]
            for _, e in entries:
                v = e['channels'].get(c, {})
                row.append(f'{_num(v.get("before"))} / {_num(v.get("after"))}')
            rows.append(row)
        parts.append('<p class="small">Per channel NRMSE (residual RMS over the channel\'s '
                     'scale), nominal / with the accepted effects:</p>')
        parts.append(_table(header, rows))
    return '\n'.join(parts)


def _html(report: Mapping[str, Any], figures: Mapping[str, str]) -> str:
    loc = report['localization']
    out = [f'<!DOCTYPE html><html><head><meta charset="utf-8"><title>ride7dof gap report'
           f'</title><style>{_CSS}</style></head><body>',
           '<h1>Sim-to-real gap diagnosis</h1>',
           f'<p class="small">Created {_esc(report["created"])} by ride7dof_ros '
           f'{_esc(report["versions"]["ride7dof_ros"])}. Train: '
           f'{_esc(", ".join(report["inputs"]["train"]))}; holdout: '
           f'{_esc(", ".join(report["inputs"]["holdout"]))}.</p>',
           '<h2>Verdict</h2>',
           f'<p class="verdict">verdict = {_esc(json.dumps(report["verdict"]))}</p>']
    out += [f'<p>{_esc(line)}</p>' for line in report['summary']]
    if report.get('unidentifiable'):
        rows = [(_esc(k), _esc(v)) for k, v in report['unidentifiable'].items()]
        out.append('<p>These effects cannot be revealed by the given recordings:</p>')
        out.append(_table(['effect', 'reason'], rows, left=2))
    out.append('<h2>Where the gap lies (nominal model)</h2>')
    out.append(f'<p>{_esc(loc["summary"])}</p>')
    out.append('<p class="small">Shares of the residual energy of the nominal model on the '
               'train recordings, each channel divided by its scale, with the energy of the '
               'sensor noise removed; each grouping sums to 100 %. Body motion is reconstructed '
               'from the four corner accelerometers and counted on its own.</p>')
    out.append(_img(figures['shares'], 'localisation bar charts'))
    spans = loc.get('window_spans', {})
    windows = {f'{k} ({spans[k][0]:.2f}-{spans[k][1]:.2f} s)' if k in spans else k: v
               for k, v in loc['windows'].items()}
    out.append('<div style="display:flex;gap:2em;flex-wrap:wrap">')
    out += [_shares_table(loc['groups'], 'sensor group'), _shares_table(loc['bands'], 'band'),
            _shares_table(windows, 'window'), _shares_table(loc['body'], 'body motion')]
    out.append('</div>')
    per = loc.get('per_recording', [])
    if per:
        out.append('<p>Per recording:</p>')
        out.append(_table(['recording', 'set', 'where'],
                          [(_esc(_short(r['name'])), _esc(r.get('set', '')), _esc(r['summary']))
                           for r in per], left=3))
    cells = loc.get('cells', [])[:8]
    if cells:
        out.append('<p>Largest cells (group x band x window):</p>')
        out.append(_table(['group', 'band', 'window', 'share (%)'],
                          [(_esc(c['group']), _esc(c['band']), _esc(c['window']),
                            f'{100 * c["share"]:.1f}') for c in cells], left=3))
    remaining = report.get('remaining_localization')
    if remaining:
        out.append('<h3>What remains with the accepted effects</h3>')
        out.append(f'<p>{_esc(remaining["summary"])}</p>')
        out.append('<div style="display:flex;gap:2em;flex-wrap:wrap">')
        out += [_shares_table(remaining['groups'], 'sensor group'),
                _shares_table(remaining['bands'], 'band'),
                _shares_table(remaining['windows'], 'window')]
        out.append('</div>')
    out.append('<h2>Measured, nominal and fitted traces</h2>')
    out += [_img(data, 'overlay') for key, data in figures.items() if key.startswith('overlay')]
    out.append('<h2>Residual spectra</h2>')
    out.append(_img(figures['spectra'], 'residual spectra'))
    out.append('<h2>Candidate ranking</h2>')
    out.append('<p class="small">Every candidate tried, best first: fitted on the train '
               'recordings, scored on the holdout recordings. NRMSE is the mean over the active '
               'channels of the residual RMS over the channel scale. Gain is the share of the '
               'holdout residual energy beyond sensor noise that the candidate removes, with '
               'its 5-95 % bootstrap interval.</p>')
    out.append(_ranking_table(report['ranking']))
    if report.get('steps'):
        out.append(f'<p class="small">Selection steps: {_esc(json.dumps(report["steps"]))}'
                   f'</p>')
    out.append('<h2>Errors before and after, per recording</h2>')
    out.append(_img(figures['before_after'], 'before and after'))
    out.append(_errors_tables(report['errors']))
    noise = report.get('noise_floor', {})
    if noise:
        out.append('<p class="small">Noise floor (median over train recordings): '
                   + ', '.join(f'{_esc(k)} {v:.3g}' for k, v in noise.items() if v is not None)
                   + '</p>')
    out.append('</body></html>')
    return '\n'.join(out)


# -------------------------------------------------------------------------------------- main

def build_report(diagnosis: Any, localization: Localization, train: Sequence[Trace],
                 holdout: Sequence[Trace], *, train_names: Sequence[str],
                 holdout_names: Sequence[str], nominal_train: Sequence[Trace],
                 nominal_holdout: Sequence[Trace], fitted_train: Sequence[Trace] | None = None,
                 fitted_holdout: Sequence[Trace] | None = None,
                 params: VehicleParams | None = None,
                 inputs: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """
    Return the content of ``report.json`` (see the module notes) as a JSON-ready mapping.

    ``diagnosis`` is a fitted :class:`~ride7dof_ros.diagnosis.selection.GapDiagnosis` (its
    ``verdict_``, ``ranking_``, ``unidentifiable_``, ``gap_beyond_noise_`` and ``steps_`` are
    read); the nominal and fitted predictions are given per recording (fitted defaults to
    nominal when the verdict accepts nothing).
    """
    fitted_train = list(fitted_train) if fitted_train is not None else list(nominal_train)
    fitted_holdout = (list(fitted_holdout) if fitted_holdout is not None
                      else list(nominal_holdout))
    errors: dict[str, Any] = {'train': [], 'holdout': []}
    for key, names, meas, nom, fit in (('train', train_names, train, nominal_train, fitted_train),
                                       ('holdout', holdout_names, holdout, nominal_holdout,
                                        fitted_holdout)):
        for name, m, p, f in zip(names, meas, nom, fit):
            entry = {'name': name}
            entry.update(recording_errors(m, p, f, list(train) + list(holdout)))
            errors[key].append(entry)
        errors[f'{key}_pooled'] = _pooled(errors[key])
    floors = [metrics.noise_floor(m, [c for c in CHANNELS if c in m.channels]) for m in train]
    noise = {c: float(np.median([f[c] for f in floors if c in f]))
             for c in CHANNELS if any(c in f for f in floors)}
    verdict = list(getattr(diagnosis, 'verdict_', []))
    beyond = bool(getattr(diagnosis, 'gap_beyond_noise_', localization.beyond_noise))
    summary = [verdict_sentence(verdict, beyond), localization.summary, shrink_sentence(errors)]
    remaining = None
    if verdict and verdict != ['unexplained']:
        # Where the residual of the model with the accepted effects lies.
        remaining = localize(train, fitted_train, params, names=list(train_names))
        summary.append('With the accepted effects: ' + (
            remaining.summary if remaining.beyond_noise
            else 'the train residual is within the sensor noise.'))
    unidentifiable = dict(getattr(diagnosis, 'unidentifiable_', {}) or {})
    if unidentifiable:
        summary.append('Not identifiable from these recordings: '
                       + ', '.join(sorted(unidentifiable)) + '.')
    # Every ranking entry carries the INTERFACE keys (None where a candidate was not fitted,
    # such as an unidentifiable one).
    ranking = [dict({key: None for key in RANKING_KEYS}, **entry)
               for entry in getattr(diagnosis, 'ranking_', [])]
    report = {
        'verdict': verdict,
        'ranking': ranking,
        'localization': localization.to_dict(),
        'remaining_localization': remaining.to_dict() if remaining is not None else None,
        'summary': [line for line in summary if line],
        'errors': errors,
        'unidentifiable': unidentifiable,
        'gap_beyond_noise': beyond,
        'noise_floor': noise,
        'steps': list(getattr(diagnosis, 'steps_', []) or []),
        'effect_params': dict(getattr(diagnosis, 'effect_params_', {}) or {}),
        'diagnosis_seconds': getattr(diagnosis, 'seconds_', None),
        'vehicle': dataclasses.asdict(params if params is not None else VehicleParams()),
        'versions': _versions(),
        'inputs': dict(inputs or {}),
        'created': datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds'),
    }
    report['inputs'].setdefault('train', list(train_names))
    report['inputs'].setdefault('holdout', list(holdout_names))
    return jsonable(report)


def _most_affected(localization: Localization, count: int = 3) -> list[str]:
    """Return the channels with the largest shares, one per sensor group first."""
    ranked = sorted(localization.channels, key=lambda c: -localization.channels[c])
    chosen: list[str] = []
    groups: set[str] = set()
    for channel in ranked:
        group = group_of(channel)
        if group not in groups:
            chosen.append(channel)
            groups.add(group)
    chosen = chosen[:count]
    chosen += [c for c in ranked if c not in chosen][:count - len(chosen)]
    return sorted(chosen, key=ranked.index)


def write_report(out_dir: str | Path, diagnosis: Any, localization: Localization,
                 train: Sequence[Trace], holdout: Sequence[Trace], *,
                 train_names: Sequence[str], holdout_names: Sequence[str],
                 nominal_train: Sequence[Trace], nominal_holdout: Sequence[Trace],
                 fitted_train: Sequence[Trace] | None = None,
                 fitted_holdout: Sequence[Trace] | None = None,
                 params: VehicleParams | None = None, inputs: Mapping[str, Any] | None = None,
                 force: bool = False) -> dict[str, Any]:
    """
    Write ``out_dir/report.json`` and ``out_dir/report.html`` and return the report mapping.

    Parameters are those of :func:`build_report`; ``force`` allows overwriting an existing
    report (see :func:`check_output`).

    Raises
    ------
    DiagnosisError
        When the report exists and ``force`` is False, or it cannot be written.
    """
    out = check_output(out_dir, force)
    report = build_report(diagnosis, localization, train, holdout, train_names=train_names,
                          holdout_names=holdout_names, nominal_train=nominal_train,
                          nominal_holdout=nominal_holdout, fitted_train=fitted_train,
                          fitted_holdout=fitted_holdout, params=params, inputs=inputs)
    fitted_train = list(fitted_train) if fitted_train is not None else None
    fitted_holdout = list(fitted_holdout) if fitted_holdout is not None else None
    channels = _most_affected(localization)
    figures = {'shares': _share_bars(localization)}
    # The most affected channels, on the train recording with the largest nominal error and
    # on the first holdout recording.
    worst = int(np.argmax([e['before'] for e in report['errors']['train']]))
    figures['overlay_train'] = _overlay(
        train[worst], nominal_train[worst], fitted_train[worst] if fitted_train else None,
        channels, f'train recording {_short(train_names[worst])} (largest nominal error)')
    if holdout:
        figures['overlay_holdout'] = _overlay(
            holdout[0], nominal_holdout[0], fitted_holdout[0] if fitted_holdout else None,
            channels, f'holdout recording {_short(holdout_names[0])}')
    figures['spectra'] = _spectra(train, nominal_train, fitted_train, localization, channels)
    figures['before_after'] = _before_after(report['errors'])
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / 'report.json').write_text(json.dumps(report, indent=1) + '\n')
        (out / 'report.html').write_text(_html(report, figures))
    except OSError as err:
        raise DiagnosisError(f'cannot write the report to {out}: {err}') from err
    return report


__all__ = ['build_report', 'check_output', 'jsonable', 'recording_errors', 'shrink_sentence',
           'verdict_sentence', 'write_report']
