# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The layers of the package and the directions allowed between them (``.importlinter``).

``lint-imports`` (import-linter, from PyPI) checks every import of the package, including those
inside functions: ``core`` imports no other layer, only ``ros`` imports rclpy and ROS message
packages, the emulator never imports the model it is meant to test. A broken contract fails
here with import-linter's report, which names the offending import and line.
"""

from __future__ import annotations

import configparser
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LINT_IMPORTS = Path(sys.executable).with_name('lint-imports')


def test_every_subpackage_is_a_layer_of_the_contract():
    config = configparser.ConfigParser()
    config.read(ROOT / '.importlinter')
    layers = config['importlinter:contract:layers']['layers']
    named = {name.strip() for line in layers.splitlines() for name in line.split('|')
             if name.strip()}
    subpackages = {path.parent.name for path in (ROOT / 'ride7dof_ros').glob('*/__init__.py')}
    assert subpackages <= named, f'subpackages outside the layers contract: {subpackages - named}'


def test_imports_follow_the_layer_contract(tmp_path):
    assert LINT_IMPORTS.exists(), f'{LINT_IMPORTS} missing: pip install -r requirements-test.txt'
    result = subprocess.run([str(LINT_IMPORTS), '--no-cache', str(ROOT / '.importlinter')],
                            cwd=ROOT, env=dict(os.environ), capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-2000:]
    assert 'Contracts: 3 kept, 0 broken.' in result.stdout, result.stdout[-2000:]
