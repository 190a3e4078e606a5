# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Write the import maps of the half-car rig's twelve drop tests: ``map_<run>.yaml``, one per run.

The runs are ``../shared/data/halfcar_rig/*.lvm.gz`` beside the repository (README.md there);
every map is the same template with its run's file name, so this script only keeps the twelve
in step: ``python examples/halfcar_rig/make_maps.py`` (re)writes them next to itself. Import
one with ``ride7dof import examples/halfcar_rig/map_<run>.yaml --out DIR``.
"""

from __future__ import annotations

from pathlib import Path

#: The runs: heave (centre) and roll (lhs) drops, two damper settings, three repeats each.
RUNS = tuple(f'{test}_{k}_{setting}' for test, setting in (
    ('centre_damped_test_3', 'damped_1000'), ('centre_undamped_test_1', 'undamped'),
    ('lhs_damped_test_18', 'damped_1000'), ('lhs_undamped_test_16', 'undamped'))
    for k in (1, 2, 3))

#: Where the runs are, relative to this folder (shared/ beside the repository).
DATA = '../../../shared/data/halfcar_rig'

TEMPLATE = """\
# Import map of the half-car rig's drop test {run}
# (written by make_maps.py; see README.md beside it):
# `ride7dof import examples/halfcar_rig/map_{run}.yaml --out REC`.
# The LabVIEW file (read gzip-compressed) holds four LVDT displacements in mm at 5 kHz, each
# with the X_Value time column; they become the half_roll layout's displacement channels of
# corners l (left, LH) and r (right, RH), in m (scale 0.001). A drop test is a free response:
# no road, the model starts from the measured state (no_road). The recording starts at the
# release (start: release: the last sample before an LVDT leaves its held value by more than
# five noise floors), each position measured from its settled value at the run's end
# (equilibrium: settled), and is decimated to 500 Hz behind the importer's anti-alias FIR.
vehicle: ../../config/rig_halfcar.yaml
rate: 500
no_road: true
start: release
equilibrium: settled
sources:
  - file: {data}/{run}.lvm.gz
    channels:
      disp_sprung_l: {{column: 'Disp Sprung LH (Filtered)', scale: 0.001}}
      disp_sprung_r: {{column: 'Disp Sprung RH (Filtered)', scale: 0.001}}
      disp_unsprung_l: {{column: 'Disp Unsprung LH (Filtered)', scale: 0.001}}
      disp_unsprung_r: {{column: 'Disp Unsprung RH (Filtered)', scale: 0.001}}
"""


def write_maps(folder: Path) -> list[Path]:
    """Write ``map_<run>.yaml`` of every run into ``folder``; return their paths."""
    paths = []
    for run in RUNS:
        path = folder / f'map_{run}.yaml'
        path.write_text(TEMPLATE.format(run=run, data=DATA))
        paths.append(path)
    return paths


if __name__ == '__main__':
    for written in write_maps(Path(__file__).resolve().parent):
        print(written)
