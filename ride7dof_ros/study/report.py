# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
A study's ``report.html``: comfort maps, the carpet plot and the best setting per criterion.

- **Comfort maps**: ``a_wz`` (mean over road seeds and the other axes) over speed and the first
  swept vehicle parameter, one panel per road class (or fixed scenario), with the bounds of
  ISO 2631-1 Annex C's comfort reactions (:data:`~ride7dof_ros.core.comfort.COMFORT_REACTIONS`)
  drawn as contours. The standard states them for the total value ``a_v``, which ``a_wz``
  dominates on a car.
- **Carpet plot**: comfort (``a_wz``) against road holding (``tire_load_rms``) at the median
  speed on the median road class (means over the seeds), one line per value of each of the
  first two swept parameters (the median scenario for fixed scenarios), the points coloured
  by the r.m.s. suspension travel: the classic trade-off of spring and damper rates.
- **Best settings**: for each criterion, the swept setting with the smallest mean over every
  other input (speeds, roads, seeds), among the settings all of whose runs succeeded.

Self-contained (figures as base64 PNG, style inline); matplotlib is the ``plots`` extra.
"""

from __future__ import annotations

import base64
import html
import io
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from ride7dof_ros.core.comfort import COMFORT_REACTIONS
from ride7dof_ros.errors import missing_extra
from ride7dof_ros.study.spec import Study

#: Criteria of the best-setting table: column, what it measures, unit.
CRITERIA = (('a_wz', 'vertical comfort a_wz', 'm/s^2'), ('a_v', 'total value a_v', 'm/s^2'),
            ('vdv_z', 'vibration dose VDV_z', 'm/s^1.75'),
            ('tire_load_rms', 'road holding (r.m.s. dynamic tire load / static)', '-'),
            ('travel_peak', 'peak suspension travel', 'm'))
#: File name of the report.
REPORT = 'report.html'


def _columns(table: Any) -> dict[str, list]:
    return table.to_pydict()


def _ok(cols: dict[str, list]) -> np.ndarray:
    return np.array([s == 'ok' for s in cols['status']], dtype=bool)


def best_settings(study: Study, table: Any) -> list[str]:
    """
    Return the best swept setting per criterion as printable lines.

    The mean of each criterion over every other input, per setting of the swept vehicle
    parameters; settings with a failed run are left out.
    """
    cols = _columns(table)
    names = study.param_names
    if not names:
        return ['best setting: no vehicle parameter is swept']
    groups: dict[tuple, list[int]] = defaultdict(list)
    for i in range(len(cols['run_id'])):
        groups[tuple(cols[n][i] for n in names)].append(i)
    status = cols['status']
    complete = {key: rows for key, rows in groups.items()
                if all(status[i] == 'ok' for i in rows)}
    if not complete:
        return ['best setting: no setting whose runs all succeeded']
    lines = []
    for column, what, unit in CRITERIA:
        means = {key: float(np.mean([cols[column][i] for i in rows]))
                 for key, rows in complete.items()}
        key = min(means, key=means.get)
        setting = ', '.join(f'{n} = {v:.6g}' for n, v in zip(names, key))
        lines.append(f'best for {what}: {setting} (mean {means[key]:.4g} {unit})')
    return lines


def _matplotlib() -> Any:
    try:
        import matplotlib
    except ModuleNotFoundError as err:
        raise missing_extra('matplotlib', 'plots', 'the study report') from err
    matplotlib.use('Agg', force=True)
    import matplotlib.pyplot as plt

    return plt


def _png(fig: Any) -> str:
    buffer = io.BytesIO()
    fig.savefig(buffer, format='png', dpi=90, bbox_inches='tight')
    fig.clear()
    return base64.b64encode(buffer.getvalue()).decode('ascii')


def _groups(cols: dict[str, list]) -> np.ndarray:
    """Return each row's panel: ``road class C`` for an ISO 8608 road, else its scenario."""
    return np.array([f'road class {c}' if c is not None else str(s)
                     for c, s in zip(cols['road_class'], cols['scenario'])], dtype=object)


def _comfort_maps(plt: Any, study: Study, cols: dict[str, list]) -> str | None:
    names = study.param_names
    if not names or len(set(cols['speed'])) < 2:
        return None
    ok = _ok(cols)
    group = _groups(cols)
    classes = sorted(set(group))
    fig, axes = plt.subplots(1, len(classes), figsize=(5.2 * len(classes), 4.0), squeeze=False,
                             layout='constrained')
    bounds = [b for b, _ in COMFORT_REACTIONS if np.isfinite(b)]
    param = names[0]
    speed = np.array(cols['speed'], dtype=float)
    value = np.array(cols[param], dtype=float)
    a_wz = np.array(cols['a_wz'], dtype=float)
    for ax, title in zip(axes[0], classes):
        mask = ok & (group == title)
        speeds, values = np.unique(speed[mask]), np.unique(value[mask])
        if study.mode == 'grid' and speeds.size >= 2 and values.size >= 2:
            grid = np.full((values.size, speeds.size), np.nan)
            for j, s in enumerate(speeds):
                for i, v in enumerate(values):
                    cell = mask & (speed == s) & (value == v)
                    if cell.any():
                        grid[i, j] = a_wz[cell].mean()
            mesh = ax.pcolormesh(speeds, values, grid, shading='nearest', cmap='viridis')
            levels = [b for b in bounds if np.nanmin(grid) < b < np.nanmax(grid)]
            if levels:
                lines = ax.contour(speeds, values, grid, levels=levels, colors='white',
                                   linewidths=1.0)
                ax.clabel(lines, fmt='%.3g')
        else:
            mesh = ax.scatter(speed[mask], value[mask], c=a_wz[mask], s=10, cmap='viridis')
        fig.colorbar(mesh, ax=ax, label='a_wz (m/s^2)')
        if value[mask].size and value[mask].min() > 0 and (
                value[mask].max() / value[mask].min() > 20):
            ax.set_yscale('log')
        ax.set_xlabel('speed (m/s)')
        ax.set_ylabel(param)
        ax.set_title(title)
    fig.suptitle('ISO 2631-1 a_wz; white: Annex C comfort bounds '
                 f'({", ".join(f"{b:g}" for b in bounds)} m/s^2)')
    return _png(fig)


def _carpet(plt: Any, study: Study, cols: dict[str, list]) -> str | None:
    names = study.param_names
    if not names:
        return None
    ok = _ok(cols)
    speed = np.array(cols['speed'], dtype=float)
    speeds = np.unique(speed[ok])
    if not speeds.size:
        return None
    middle = speeds[len(speeds) // 2]
    group = _groups(cols)
    classes = sorted(set(group))
    road_class = classes[len(classes) // 2]
    mask = ok & (speed == middle) & (group == road_class)
    keys = defaultdict(list)
    for i in np.flatnonzero(mask):
        keys[tuple(cols[n][i] for n in names[:2])].append(i)
    points = {key: (np.mean([cols['tire_load_rms'][i] for i in rows]),
                    np.mean([cols['a_wz'][i] for i in rows]),
                    np.mean([cols['travel_rms'][i] for i in rows])) for key, rows in keys.items()}
    fig, ax = plt.subplots(figsize=(6.5, 4.8), layout='constrained')
    for axis in range(min(2, len(names))):
        lines = defaultdict(list)
        for key, point in points.items():
            lines[key[axis]].append((key[1 - axis] if len(key) == 2 else 0.0, point))
        style = '-' if axis == 0 else '--'
        for _, members in lines.items():
            members.sort(key=lambda m: m[0])
            if len(members) > 1:
                ax.plot([m[1][0] for m in members], [m[1][1] for m in members], style,
                        color='grey', linewidth=0.8)
    if len(names) == 1:
        ordered = sorted(points.items())
        ax.plot([p[0] for _, p in ordered], [p[1] for _, p in ordered], '-', color='grey')
    xy = np.array(list(points.values()))
    dots = ax.scatter(xy[:, 0], xy[:, 1], c=xy[:, 2] * 1e3, cmap='plasma', zorder=3)
    fig.colorbar(dots, ax=ax, label='r.m.s. suspension travel (mm)')
    ax.set_xlabel('road holding: r.m.s. dynamic tire load / static (-)')
    ax.set_ylabel('comfort: a_wz (m/s^2)')
    what = ' and '.join(names[:2])
    ax.set_title(f'carpet plot ({road_class}, {middle:g} m/s): lines of constant {what}')
    return _png(fig)


def write_report(out: str | Path, study: Study, table: Any) -> Path:
    """
    Write ``OUT/report.html`` for a study's results table; return its path.

    Raises
    ------
    MissingExtraError
        When matplotlib (the ``plots`` extra) is not installed.

    """
    plt = _matplotlib()
    cols = _columns(table)
    ok = _ok(cols)
    figures = [('Comfort maps', _comfort_maps(plt, study, cols)),
               ('Comfort, road holding and travel', _carpet(plt, study, cols))]
    plt.close('all')
    esc = html.escape
    parts = ['<!DOCTYPE html><html><head><meta charset="utf-8">',
             f'<title>ride7dof sweep: {esc(study.name)}</title>',
             '<style>body{font-family:sans-serif;max-width:1200px;margin:auto}'
             'td,th{padding:2px 8px;border-bottom:1px solid #ddd}img{max-width:100%}</style>',
             '</head><body>', f'<h1>Study {esc(study.name)}</h1>',
             f'<p>{len(ok)} runs, {int(ok.sum())} ok, {int((~ok).sum())} failed; vehicle '
             f'{esc(study.vehicle_source)} ({esc(study.vehicle.layout)} layout); '
             f'{study.rate_hz:g} Hz; ISO 8608 runs of {study.duration:g} s on roads of '
             f'{study.road_length:g} m; sweep: {esc(study.mode)} over '
             f'{esc(", ".join(a.name for a in study.axes) or "nothing")}.</p>']
    for title, png in figures:
        if png is not None:
            parts.append(f'<h2>{esc(title)}</h2><img alt="{esc(title)}" '
                         f'src="data:image/png;base64,{png}">')
    parts.append('<h2>Best setting per criterion</h2><ul>')
    parts += [f'<li>{esc(line)}</li>' for line in best_settings(study, table)]
    parts.append('</ul>')
    failed = [(cols['run_id'][i], cols['reason'][i]) for i in np.flatnonzero(~ok)]
    if failed:
        parts.append('<h2>Failed runs</h2><table><tr><th>run</th><th>reason</th></tr>')
        parts += [f'<tr><td>{esc(r)}</td><td>{esc(why)}</td></tr>' for r, why in failed[:50]]
        parts.append('</table>')
    parts.append('</body></html>')
    path = Path(out) / REPORT
    path.write_text('\n'.join(parts))
    return path


__all__ = ['CRITERIA', 'REPORT', 'best_settings', 'write_report']
