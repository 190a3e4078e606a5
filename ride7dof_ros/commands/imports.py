# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
``ride7dof import MAP.yaml --out DIR``: measured files (CSV, LVM, MAT, MDF4) in, a recording out.

The map (INTERFACE.md "Import map") names the vehicle, the files and which column is which
channel; :mod:`ride7dof_ros.io.importer` reads them, brings them onto one sample grid (anti-alias
polyphase decimation, interpolation otherwise; gaps and NaN kept as NaN) and writes the
recording. Prints each channel's source and resampling and every warning.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ride7dof_ros.errors import RecordingError
from ride7dof_ros.io.importer import write_import


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``import``."""
    parser.add_argument('map', type=Path, help='import map YAML (INTERFACE.md "Import map")')
    parser.add_argument('--out', required=True, type=Path, help='new recording directory')


def run(args: argparse.Namespace) -> int:
    """Import the mapped files and write the recording."""
    try:
        args.out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise RecordingError(f'cannot create the folder of {args.out}: {err}') from err
    trace, data = write_import(args.map, args.out)
    free = ', no road: a free response' if trace.meta.get('no_road') else ''
    print(f'wrote {args.out} ({trace.layout}, {len(trace.time)} samples, {trace.time[-1]:.3f} s '
          f'at {data.rate:.6g} Hz{free})')
    for name, how in data.resampling.items():
        print(f'  {name}: {how}')
    for line in data.warnings:
        print(f'warning: {line}')
    return 0
