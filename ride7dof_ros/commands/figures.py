# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
``ride7dof figures RECORDING [RECORDING ...] --out PNG``: the seed's Figs. 2-5 from recordings.

Draws the four panels of the seed's pitch-test validation (jerk, vertical acceleration,
vertical displacement, pitch rate; :mod:`ride7dof_ros.core.paper` says how each is computed)
with one line per recording, over the paper's time axis (0-3.5 s). The paper's axis ranges are
the white frame of each panel; where a line leaves it, the panel grows and the outside is
shaded. The peaks of every recording are printed beside the paper's ranges, in the panels and
on stdout.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path

from ride7dof_ros.core.paper import (
    PAPER_PANELS,
    PAPER_TIME_RANGE,
    PaperSettings,
    PaperSignals,
    paper_signals,
    peak_table,
)
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.errors import ParameterError, RecordingError, missing_extra
from ride7dof_ros.io.recording import read_recording

#: Line colours, one per trace in order.
COLOURS = ('tab:blue', 'tab:red', 'tab:green', 'tab:purple', 'tab:orange', 'tab:brown')
#: Scale of each panel's values on the plot (the heave in mm reads better than in m).
_DISPLAY = {'heave': (1000.0, 'mm')}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``figures``."""
    parser.add_argument('recordings', nargs='+', type=Path, metavar='RECORDING',
                        help='recording directories (rosbag2, INTERFACE layout)')
    parser.add_argument('--out', required=True, type=Path, help='PNG file to write')
    parser.add_argument('--label', action='append', default=[], metavar='TEXT',
                        help='legend label of each recording, in order (default: its name)')
    parser.add_argument('--vehicle', type=Path,
                        help='vehicle YAML for the gravity and the static heave (nominal by '
                             'default)')
    parser.add_argument('--jerk-cutoff', type=float, default=PaperSettings().jerk_cutoff_hz,
                        metavar='HZ', help='zero-phase low-pass before the jerk (Hz, default '
                                           '%(default)g)')
    parser.add_argument('--title', help='figure title')
    parser.add_argument('--json', type=Path, metavar='FILE',
                        help='also write the peaks to this JSON file')


def draw_paper_figures(rows: Sequence[tuple[str, PaperSignals]], out: Path, *,
                       title: str | None = None, dashed: Sequence[str] = ()) -> None:
    """
    Draw the four panels of the seed's Figs. 2-5 to a PNG file.

    Parameters
    ----------
    rows : sequence of (str, PaperSignals)
        Legend label and panels of each trace, in drawing order.
    out : Path
        PNG file to write (its folder is created).
    title : str, optional
        Figure title.
    dashed : sequence of str
        Labels drawn dashed (model lines beside a measurement).

    Raises
    ------
    RecordingError
        When the file cannot be written.
    MissingExtraError
        When matplotlib (the ``plots`` extra) is not installed.
    """
    try:  # the optional 'plots' extra
        import matplotlib
    except ModuleNotFoundError as err:
        raise missing_extra('matplotlib', 'plots', 'drawing figures') from err
    matplotlib.use('Agg', force=True)
    import matplotlib.pyplot as plt
    from matplotlib.offsetbox import AnchoredOffsetbox, TextArea, VPacker

    t0, t1 = PAPER_TIME_RANGE
    fig, axes = plt.subplots(2, 2, figsize=(11.0, 7.6), dpi=90)
    handles = []
    for ax, panel in zip(axes.flat, PAPER_PANELS):
        scale, unit = _DISPLAY.get(panel.key, (1.0, panel.unit))
        low, high = panel.low * scale, panel.high * scale
        data_low, data_high = low, high
        notes = [(f'paper axis: {low:g} ... {high:g}', 'black')]
        for i, (label, signals) in enumerate(rows):
            values = getattr(signals, panel.key) * scale
            shown = (signals.time >= t0) & (signals.time <= t1)
            if shown.any():
                data_low = min(data_low, float(values[shown].min()))
                data_high = max(data_high, float(values[shown].max()))
            line, = ax.plot(signals.time, values, color=COLOURS[i % len(COLOURS)], lw=1.1,
                            ls='--' if label in dashed else '-', label=label)
            if panel is PAPER_PANELS[0]:
                handles.append(line)
            top, bottom = (v * scale for v in signals.peaks()[panel.key])
            notes.append((f'{_short(label)}: {_fmt(panel.key, top)} / '
                          f'{_fmt(panel.key, bottom)}', COLOURS[i % len(COLOURS)]))
        pad = 0.04 * (data_high - data_low)
        view = (data_low - pad if data_low < low else low, data_high + pad
                if data_high > high else high)
        for lo, hi in ((view[0], low), (high, view[1])):
            if hi > lo:
                ax.axhspan(lo, hi, color='0.88', zorder=0, lw=0)
        ax.axhline(0.0, color='0.5', lw=0.6, zorder=1)
        ax.set_xlim(t0, t1)
        ax.set_ylim(*view)
        ax.set_title(f'Fig. {panel.figure}: {panel.quantity}', fontsize=11)
        ax.set_xlabel('time (s)')
        ax.set_ylabel(f'{panel.quantity} ({unit})')
        width = max(len(text) for text, _ in notes)
        box = VPacker(children=[TextArea(text.rjust(width), textprops={
            'color': colour, 'fontsize': 8, 'family': 'monospace'}) for text, colour in notes],
            align='right', pad=0, sep=1)
        anchored = AnchoredOffsetbox(loc='upper right', child=box, pad=0.3, borderpad=0.4,
                                     frameon=True)
        anchored.patch.set(boxstyle='round', facecolor='white', edgecolor='0.7', alpha=0.9)
        ax.add_artist(anchored)
    fig.legend(handles=handles, loc='upper center', ncol=min(3, len(handles)), fontsize=9,
               frameon=False, bbox_to_anchor=(0.5, 0.965 if title else 0.995))
    if title:
        fig.suptitle(title, fontsize=12, y=0.995)
    fig.text(0.5, 0.005, "white: the paper's axis ranges; grey: outside them. Jerk: "
             f'zero-phase Butterworth low-pass at {rows[0][1].jerk_cutoff_hz:g} Hz, then a '
             'central difference; displacement: the body IMU integrated twice from rest.',
             ha='center', va='bottom', fontsize=8, color='0.3')
    fig.tight_layout(rect=(0, 0.025, 1, 0.935 if title else 0.96))
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out)
    except OSError as err:
        raise RecordingError(f'cannot write the figure {out}: {err}') from err
    finally:
        plt.close(fig)


def _short(label: str) -> str:
    """Return a label's head for the peak box: up to its first ``:``, `` (`` or ``,``."""
    cuts = [label.find(mark) for mark in (':', ' (', ',') if label.find(mark) > 0]
    head = label[:min(cuts)] if cuts else label
    return head if len(head) <= 24 else head[:23] + '~'


def _fmt(key: str, value: float) -> str:
    """Format a peak (display units) with the panel's precision."""
    digits = {'jerk': 0, 'vertical_acceleration': 2, 'heave': 1, 'pitch_rate': 3}[key]
    return f'{value:+.{digits}f}'


def peaks_json(rows: Sequence[tuple[str, PaperSignals]]) -> dict:
    """Return the peaks and the paper's ranges as a JSON-ready mapping (SI units)."""
    return {
        'paper_axis_ranges': {p.key: {'figure': p.figure, 'unit': p.unit,
                                      'low': p.low, 'high': p.high} for p in PAPER_PANELS},
        'traces': {label: {'peaks': {k: {'max': hi, 'min': lo}
                                     for k, (hi, lo) in s.peaks().items()},
                           'jerk_cutoff_hz': s.jerk_cutoff_hz,
                           'rest_until_s': s.rest_until,
                           'heave_anchored': s.heave_anchored}
                   for label, s in rows},
    }


def run(args: argparse.Namespace) -> int:
    """Read the recordings, draw the figures and print the peaks."""
    if args.label and len(args.label) != len(args.recordings):
        raise ParameterError(f'give one --label per recording: {len(args.recordings)} '
                             f'recordings, {len(args.label)} labels')
    if args.out.suffix.lower() != '.png':
        raise ParameterError(f'--out must name a .png file, got {args.out}')
    params = VehicleParams.from_yaml(args.vehicle) if args.vehicle else VehicleParams()
    settings = PaperSettings(jerk_cutoff_hz=args.jerk_cutoff)
    labels = args.label or [path.name for path in args.recordings]
    rows = []
    for label, path in zip(labels, args.recordings):
        trace = read_recording(path)
        signals = paper_signals(trace, params, settings)
        rows.append((label, signals))
        if not signals.heave_anchored:
            print(f'note: {label}: the road was not still for {settings.settle:g} s at the end, '
                  f'so the heave drift was not removed (only the rest level)')
    draw_paper_figures(rows, args.out, title=args.title)
    print(peak_table(dict(rows)))
    print(f'jerk low-pass {", ".join(sorted({f"{s.jerk_cutoff_hz:g}" for _, s in rows}))} Hz; '
          f'wrote {args.out}')
    if args.json:
        try:
            args.json.write_text(json.dumps(peaks_json(rows), indent=2) + '\n')
        except OSError as err:
            raise RecordingError(f'cannot write {args.json}: {err}') from err
    return 0


__all__ = ['add_arguments', 'draw_paper_figures', 'peaks_json', 'run']
