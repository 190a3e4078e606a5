# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Code style, as ament_flake8 checks it in a ROS 2 package.

flake8 runs with the project's ``setup.cfg`` (99 columns, single quotes through flake8-quotes,
pep257 docstrings through flake8-docstrings) over the package, the tests and the benchmarks.
"""

from __future__ import annotations

import collections
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PATHS = ('ride7dof_ros', 'test', 'bench', 'examples')


def test_flake8_plugins_are_installed():
    result = subprocess.run([sys.executable, '-m', 'flake8', '--version'], cwd=ROOT,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    for plugin in ('flake8-quotes', 'flake8-docstrings'):
        assert plugin in result.stdout, f'{plugin} missing: pip install -r requirements-test.txt'


def test_flake8_is_clean():
    paths = [path for path in PATHS if (ROOT / path).exists()]
    result = subprocess.run([sys.executable, '-m', 'flake8', *paths], cwd=ROOT,
                            env=dict(os.environ), capture_output=True, text=True, timeout=300)
    lines = [line for line in result.stdout.splitlines() if line.strip()]
    per_file = collections.Counter(line.split(':', 1)[0] for line in lines)
    summary = ', '.join(f'{name}: {count}' for name, count in sorted(per_file.items()))
    assert result.returncode == 0 and not lines, (
        f'{len(lines)} flake8 violations ({summary}):\n' + '\n'.join(lines[:60])
        + result.stderr)
