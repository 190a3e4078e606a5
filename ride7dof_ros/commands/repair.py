# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
``ride7dof repair DIR [--out NEW]``: make a killed recording readable by rosbags again.

Reads what the MCAP file of ``DIR`` still holds (up to the first cut-off record) and writes a
complete MCAP file and ``metadata.yaml``. In place by default, keeping the original file as
``<name>.mcap.orig``; with ``--out`` into a new folder, leaving ``DIR`` untouched. Prints how
many messages per topic were recovered. See :mod:`ride7dof_ros.io.repair`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ride7dof_ros.io.repair import repair


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``repair``."""
    parser.add_argument('recording', type=Path, help='recording folder (or its .mcap file)')
    parser.add_argument('--out', type=Path,
                        help='write the repaired recording to this new folder instead of in '
                             'place')


def run(args: argparse.Namespace) -> int:
    """Repair the recording and print what was recovered."""
    result = repair(args.recording, args.out)
    print(result.summary())
    return 0
