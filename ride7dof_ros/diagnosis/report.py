# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The gap diagnosis report: ``report.json`` for programs and a self-contained ``report.html``.

This module only renders a :class:`~ride7dof_ros.diagnosis.pipeline.DiagnosisResult`: every
number in the report comes from it (no error, energy or localisation is computed here).

``report.json`` holds the keys INTERFACE.md fixes (``verdict``, ``ranking``,
``localization``: of the nominal model on the train recordings, ``errors``, ``effect_params``,
``ambiguities``) and also
``remaining_localization`` (the same for the model with the accepted effects, None when none
is accepted), ``summary`` (plain-language lines), ``errors`` (NRMSE before and
after the accepted effects, overall and per channel, for every train and holdout recording and
pooled per set), ``unidentifiable`` (effect to reason), ``noise_floor`` (per channel, median
over the train recordings), ``gap_beyond_noise``, ``gap_test`` (how it was decided: the energy,
the structure or the inputs test), ``steps`` (the selection's forward steps),
``calibration`` (the joint re-identification of the linear model, when it ran, else None),
``repeatability`` (the run-to-run spread of repeated tests, None without any), ``versions``,
``inputs`` and ``created``.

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
from ride7dof_ros.diagnosis.localization import Localization, detect_events, group_of
from ride7dof_ros.diagnosis.pipeline import DiagnosisResult, RecordingResult
from ride7dof_ros.errors import DiagnosisError, missing_extra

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


def _versions() -> dict[str, str]:
    matplotlib = _matplotlib()
    return {'ride7dof_ros': __version__, 'python': platform.python_version(),
            'numpy': np.__version__, 'scipy': scipy.__version__,
            'matplotlib': matplotlib.__version__}


def verdict_sentence(verdict: Sequence[str], beyond_noise: bool,
                     ambiguous: Sequence[str] = ()) -> str:
    """Return the verdict as a sentence (``ambiguous``: candidates no recording separates)."""
    if not verdict:
        if not beyond_noise:
            return ('Verdict: no gap beyond the sensor noise; the nominal model matches the '
                    'recordings.')
        if ambiguous:
            return (f'Verdict: [] with a gap beyond noise: it is explained, but these '
                    f'recordings cannot tell which of {", ".join(ambiguous)} explains it (see '
                    f'the ambiguities).')
        return 'Verdict: [] (no effect accepted).'
    if ambiguous:
        return ('Verdict: ' + ', then '.join(verdict) + f'; besides, one of '
                f'{", ".join(ambiguous)} (these recordings cannot tell which).')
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


def _matplotlib():
    """Return matplotlib, or raise MissingExtraError naming the ``plots`` extra."""
    try:  # the optional 'plots' extra
        import matplotlib
    except ModuleNotFoundError as err:
        raise missing_extra('matplotlib', 'plots', 'the gap report') from err
    return matplotlib


def _pyplot():
    matplotlib = _matplotlib()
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


def _spectra(recordings: Sequence[RecordingResult], localization: Localization,
             channels: Sequence[str], fitted: bool) -> str:
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(channels), figsize=(4.2 * len(channels), 3.4),
                             squeeze=False)
    for ax, channel in zip(axes[0], channels):
        for label in ('nominal', 'fitted') if fitted else ('nominal',):
            psds = []
            for rec in recordings:
                pred = getattr(rec, label)
                diff = rec.measured.channels[channel] - pred.channels[channel]
                values = np.nan_to_num(diff - np.nanmean(diff)) / rec.scale[channel]
                nper = min(len(values), int(round(2.0 * rec.measured.rate_hz)))
                freqs, psd = scipy.signal.welch(values, fs=rec.measured.rate_hz, nperseg=nper)
                psds.append(psd)
            ax.loglog(freqs[1:], np.mean(psds, axis=0)[1:], color=COLOURS[label], lw=1.0,
                      label=f'{label} residual')
        # One-sided PSD of white noise of the measured noise floor, in the same units.
        floor = np.mean([(rec.noise[channel] / rec.scale[channel]) ** 2 * 2.0
                         / rec.measured.rate_hz for rec in recordings])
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


def _value(value: Any, unit: str = '') -> str:
    """Return a parameter value with its unit, 4 significant digits."""
    if value is None:
        return '-'
    if isinstance(value, (int, float)) and math.isfinite(float(value)):
        text = f'{float(value):.4g}'
        return f'{text} {_esc(unit)}' if unit and unit != '1' else text
    return _esc(value)


def _fitted_table(ranking: Sequence[Mapping[str, Any]], effects: Sequence[str],
                  effect_params: Mapping[str, Mapping[str, Any]]) -> str:
    """Return fitted values in SI units beside the nominal (no-effect) values."""
    rows = []
    for entry in ranking:
        if entry['effect'] not in effects:
            continue
        params = effect_params.get(entry['effect']) or entry.get('params') or {}
        units, nominal = entry.get('units') or {}, entry.get('nominal') or {}
        bounds = entry.get('at_bound') or []
        for name, value in params.items():
            unit = units.get(name, '')
            shown = _value(value, unit)
            if value is None and isinstance(params.get('scale'), (int, float)):
                # Only the ratio is determined (a scale ambiguity or an undetermined direction).
                shown = f'not determined (ratio to nominal {float(params["scale"]):.4g})'
            rows.append((_esc(entry['effect']), _esc(name), shown,
                         _value(nominal.get(name), unit),
                         _esc('; '.join(b for b in bounds if b.startswith(f'{name} ')))))
    if not rows:
        return '<p>No fitted parameter (an effect without parameters, or none accepted).</p>'
    return _table(['effect', 'parameter', 'fitted', 'nominal (no effect)', 'at a bound'],
                  rows, left=2)


def _steps_table(steps: Sequence[Mapping[str, Any]], shown: int = 4) -> str:
    """Return the forward-selection rounds as a table, the best tried candidates of each."""
    rows = []
    for step in steps:
        tried = sorted(step.get('tried', {}).items(), key=lambda kv: -(kv[1]['gain'] or 0))
        best = '<br>'.join(
            f'{_esc(name)}: {_pct(t["gain"])} [{_pct(t["gain_ci"][0])}, {_pct(t["gain_ci"][1])}]'
            + (' (at a bound)' if t.get('at_bound') else '') for name, t in tried[:shown])
        rows.append((str(step['round']), _esc(', '.join(step['base']) or 'nominal model'),
                     _num(step.get('excess')), best or '-',
                     _esc(step.get('accepted') or '-'),
                     _esc(', '.join(step.get('ambiguous') or []) or '-'),
                     _esc(step.get('reason', ''))))
    return _table(['round', 'model before the round', 'error beyond noise (NRMSE)',
                   f'best {shown} tried: holdout gain [5-95 %]', 'accepted into the model',
                   'cannot be told apart', 'reason'], rows, left=7)


def _ambiguities_table(ambiguities: Sequence[Mapping[str, Any]]) -> str:
    rows = [(_esc(', '.join(a['candidates'])), _esc(a['reason']), _esc(a['separating_test']))
            for a in ambiguities]
    return _table(['candidates', 'why these recordings cannot tell them apart',
                   'a test that would separate them'], rows, left=3)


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
                     _esc(entry.get('identifiable', '-')), _esc(entry.get('accepted', '-')),
                     _esc('; '.join(entry.get('at_bound') or []))))
    return _table(['effect', 'params', 'train before', 'train after', 'holdout before',
                   'holdout after', 'holdout gain [CI]', 'identifiable', 'accepted',
                   'at a bound'], rows, left=2)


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
    ambiguous = [name for a in report.get('ambiguities', []) for name in a['candidates']]
    if report['verdict'] and report['verdict'] != ['unexplained'] or ambiguous:
        out.append('<h3>Fitted values</h3>')
        out.append('<p class="small">Fitted on the train recordings, SI units, beside the '
                   'value of the nominal vehicle (for a parameter) or the value at which the '
                   'effect is absent.</p>')
        out.append(_fitted_table(report['ranking'], list(report['verdict']) + ambiguous,
                                 report.get('effect_params', {})))
    calibration = report.get('calibration')
    if calibration:
        out.append('<h3>Linear model re-identified</h3>')
        out.append(f'<p>{_esc(calibration["reason"])}</p>')
        rows = [(_esc(name), _value(p['value'], p['unit']), _value(p['nominal'], p['unit']),
                 _value(p['sigma'], p['unit']), 'yes' if p['off'] else '',
                 '' if p['determined'] else 'undetermined')
                for name, p in calibration['params'].items()]
        out.append(_table(['rating', 'fitted', 'datasheet', '1 sigma', 'off', ''], rows))
    if report.get('ambiguities'):
        out.append('<h3>What these recordings cannot tell apart</h3>')
        out.append(_ambiguities_table(report['ambiguities']))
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
        out.append('<h2>Selection steps</h2>')
        out.append('<p class="small">Each round fits every remaining candidate on top of the '
                   'model so far and scores it on the holdout recordings; the best is accepted '
                   'when it removes enough of the holdout error beyond noise, with certainty, '
                   'and its fit does not sit on the edge of its physical range.</p>')
        out.append(_steps_table(report['steps']))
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

def summary_lines(result: DiagnosisResult) -> list[str]:
    """Return the plain-language summary: verdict, where the gap lies, what the effects do."""
    errors = result.errors()
    ambiguous = [c for a in result.ambiguities for c in a.candidates
                 if not any(c.startswith(f'{v}.') for v in result.verdict)]
    lines = [verdict_sentence(result.verdict, result.gap_beyond_noise, ambiguous),
             result.localization.summary, shrink_sentence(errors)]
    for amb in result.ambiguities:
        lines.append(f'Cannot tell apart on these recordings: {", ".join(amb.candidates)} '
                     f'({amb.reason}); to separate them: {amb.separating_test}.')
    if result.calibration is not None and result.calibration.warranted:
        lines.append(f'Calibrated first: {result.calibration.reason}.')
    if result.repeatability is not None:
        lines.append(repeatability_sentence(result))
    remaining = result.remaining_localization
    if remaining is not None:
        lines.append('With the accepted effects: ' + (
            remaining.summary if remaining.beyond_noise
            else 'the train residual is within the sensor noise.'))
    if result.unidentifiable:
        lines.append('Not identifiable from these recordings: '
                     + ', '.join(sorted(result.unidentifiable)) + '.')
    return [line for line in lines if line]


def repeatability_sentence(result: DiagnosisResult) -> str:
    """Return the held-out error against the run-to-run spread of the repeated tests."""
    spread = result.repeatability.nrmse
    pooled = result.pooled('holdout')
    after = pooled.after if pooled is not None else float('nan')
    held = result.role('holdout')
    # The NRMSE the sensor noise alone leaves (the root of its normalised energy).
    noise = float(np.sqrt(np.mean([r.noise_energy for r in held]))) if held else 0.0
    if spread < noise:
        return (f'Repeated tests differ by {spread:.3g} NRMSE run to run '
                f'({len(result.repeatability.pairs)} pairs), less than their sensor noise '
                f'({noise:.2g}): they are not independent runs (the same recording, or the '
                f'same noise), so the held-out error is judged against the noise alone.')
    where = ('within the rig repeatability' if after <= spread
             else f'{after / spread:.2g} times the rig repeatability')
    return (f'Repeated tests differ by {spread:.3g} NRMSE run to run '
            f'({len(result.repeatability.pairs)} pairs); the held-out error after the diagnosis, '
            f'{after:.3g}, is {where}.')


def build_report(result: DiagnosisResult) -> dict[str, Any]:
    """Return the content of ``report.json`` (see the module notes) as a JSON-ready mapping."""
    remaining = result.remaining_localization
    inputs = dict(result.inputs)
    inputs['recordings'] = [{'path': r.name, 'set': r.role, 'samples': len(r.measured.time),
                             'duration_s': float(r.measured.time[-1]),
                             'rate_hz': float(r.measured.rate_hz),
                             'start_ns': int(r.measured.start_ns)} for r in result.recordings]
    report = {
        'verdict': list(result.verdict),
        'ranking': [c.to_dict() for c in result.ranking],
        'localization': result.localization.to_dict(),
        'remaining_localization': remaining.to_dict() if remaining is not None else None,
        'summary': summary_lines(result),
        'errors': result.errors(),
        'effect_params': result.effect_params,
        'ambiguities': [a.to_dict() for a in result.ambiguities],
        'unidentifiable': dict(result.unidentifiable),
        'gap_beyond_noise': result.gap_beyond_noise,
        'gap_test': dict(result.gap_test),
        'noise_floor': dict(result.noise_floor),
        'steps': [s.to_dict() for s in result.steps],
        'calibration': (result.calibration.to_dict() if result.calibration is not None
                        else None),
        'repeatability': (result.repeatability.to_dict() if result.repeatability is not None
                          else None),
        'diagnosis_seconds': result.seconds,
        'vehicle': dataclasses.asdict(result.vehicle),
        'versions': _versions(),
        'inputs': inputs,
        'created': datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds'),
    }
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


def write_report(out_dir: str | Path, result: DiagnosisResult,
                 force: bool = False) -> dict[str, Any]:
    """
    Write ``out_dir/report.json`` and ``out_dir/report.html`` and return the report mapping.

    ``force`` allows overwriting an existing report (see :func:`check_output`).

    Raises
    ------
    DiagnosisError
        When the report exists and ``force`` is False, or it cannot be written.
    """
    out = check_output(out_dir, force)
    report = build_report(result)
    fitted = result.remaining_localization is not None
    train, holdout = result.role('train'), result.role('holdout')
    channels = _most_affected(result.localization)
    figures = {'shares': _share_bars(result.localization)}
    # The most affected channels, on the train recording with the largest nominal error and
    # on the first holdout recording.
    worst = max(train, key=lambda r: r.before)
    figures['overlay_train'] = _overlay(
        worst.measured, worst.nominal, worst.fitted if fitted else None, channels,
        f'train recording {_short(worst.name)} (largest nominal error)')
    if holdout:
        figures['overlay_holdout'] = _overlay(
            holdout[0].measured, holdout[0].nominal, holdout[0].fitted if fitted else None,
            channels, f'holdout recording {_short(holdout[0].name)}')
    figures['spectra'] = _spectra(train, result.localization, channels, fitted)
    figures['before_after'] = _before_after(report['errors'])
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / 'report.json').write_text(json.dumps(report, indent=1) + '\n')
        (out / 'report.html').write_text(_html(report, figures))
    except OSError as err:
        raise DiagnosisError(f'cannot write the report to {out}: {err}') from err
    return report


__all__ = ['build_report', 'check_output', 'jsonable', 'shrink_sentence', 'summary_lines',
           'verdict_sentence', 'write_report']
