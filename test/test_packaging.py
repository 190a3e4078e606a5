# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Packaging of the ament_python package.

colcon builds and installs it, package.xml is valid, and the model core and offline tools
import without rclpy.
"""

from __future__ import annotations

import ast
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = 'ride7dof_ros'
EXECUTABLES = ('ride7dof_sim', 'ride7dof', 'ride7dof_recorder')
COLCON = Path(sys.executable).with_name('colcon')
#: Modules that talk to ROS 2 on purpose; every other module must not pull rclpy in.
ROS_MODULES = {f'{PACKAGE}.ros.node', f'{PACKAGE}.ros.recorder', f'{PACKAGE}.demo'}
#: Top-level Python modules the package imports and the package.xml keys that provide them.
DEPENDENCY_KEYS = {
    'rclpy': 'rclpy', 'sensor_msgs': 'sensor_msgs', 'std_msgs': 'std_msgs',
    'geometry_msgs': 'geometry_msgs', 'diagnostic_msgs': 'diagnostic_msgs',
    'rosgraph_msgs': 'rosgraph_msgs', 'rcl_interfaces': 'rcl_interfaces',
    'builtin_interfaces': 'builtin_interfaces', 'ament_index_python': 'ament_index_python',
    'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
    'numba': 'python3-numba', 'matplotlib': 'python3-matplotlib', 'tqdm': 'python3-tqdm',
    'rosbags': 'python3-rosbags-pip', 'mcap': 'python3-mcap-pip',
    'mcap_ros2': 'python3-mcap-ros2-support-pip', 'psutil': 'python3-psutil',
    'zstandard': 'python3-zstandard', 'lz4': 'python3-lz4',
    'h5py': 'python3-h5py', 'asammdf': 'python3-asammdf-pip', 'mujoco': 'python3-mujoco-pip',
}


def _copy_source(destination: Path) -> None:
    for name in ('package.xml', 'setup.py', 'setup.cfg', 'resource', 'config',
                 PACKAGE):
        source = ROOT / name
        if source.is_dir():
            shutil.copytree(source, destination / name,
                            ignore=shutil.ignore_patterns('__pycache__', '*.pyc', '*.nbi',
                                                          '*.nbc'))
        elif source.exists():
            shutil.copy2(source, destination / name)


@pytest.mark.slow
def test_colcon_build_installs_the_package(tmp_path):
    if not COLCON.exists():
        pytest.fail(f'colcon not found next to {sys.executable}; install '
                    f'colcon-common-extensions (requirements-test.txt)')
    source = tmp_path / 'src' / PACKAGE
    source.mkdir(parents=True)
    _copy_source(source)
    env = dict(os.environ)
    result = subprocess.run(
        [str(COLCON), '--log-base', str(tmp_path / 'log'), 'build', '--base-paths',
         str(tmp_path / 'src'), '--build-base', str(tmp_path / 'build'), '--install-base',
         str(tmp_path / 'install')],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    prefix = tmp_path / 'install' / PACKAGE
    for executable in EXECUTABLES:
        path = prefix / 'lib' / PACKAGE / executable
        assert path.is_file() and os.access(path, os.X_OK), path
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / PACKAGE).is_file()
    assert (prefix / 'share' / PACKAGE / 'package.xml').is_file()
    configs = sorted(p.name for p in (prefix / 'share' / PACKAGE / 'config').glob('*.yaml'))
    assert configs == sorted(p.name for p in (ROOT / 'config').glob('*.yaml')) and configs
    # The installed command line runs from the install space, not from the source tree.
    site = next((prefix / 'lib').glob('python3*/site-packages'))
    assert (site / PACKAGE / 'ros' / 'fastdds_profile.xml').is_file()  # the node's profile
    env['PYTHONPATH'] = f'{site}{os.pathsep}{env.get("PYTHONPATH", "")}'
    probe = subprocess.run([sys.executable, '-c', f'import {PACKAGE}; print({PACKAGE}.__file__)'],
                           cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert probe.returncode == 0, probe.stderr
    assert str(tmp_path) in probe.stdout
    help_run = subprocess.run([str(prefix / 'lib' / PACKAGE / 'ride7dof'), '--help'],
                              cwd=tmp_path, env=env, capture_output=True, text=True,
                              timeout=60)
    assert help_run.returncode == 0 and 'simulate' in help_run.stdout, help_run.stderr


def _package_xml():
    from catkin_pkg.package import parse_package

    return parse_package(str(ROOT / 'package.xml'))


def test_package_xml_is_valid_format_3():
    package = _package_xml()
    package.validate()
    assert package.package_format == 3
    assert package.name == PACKAGE
    assert package.get_build_type() == 'ament_python'
    assert package.licenses and package.maintainers
    setup = (ROOT / 'setup.py').read_text()
    assert f"version='{package.version}'" in setup


def _imported_top_modules() -> dict[str, set[str]]:
    found: dict[str, set[str]] = {}
    for path in (ROOT / PACKAGE).rglob('*.py'):
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                found.setdefault(name.split('.')[0], set()).add(path.name)
    return found


def test_package_xml_declares_the_dependencies_used():
    package = _package_xml()
    declared = {dep.name for dep in package.exec_depends + package.build_export_depends}
    missing, unknown = [], []
    for module, files in sorted(_imported_top_modules().items()):
        if module in sys.stdlib_module_names or module in (PACKAGE, '__future__'):
            continue
        key = DEPENDENCY_KEYS.get(module)
        if key is None:
            unknown.append(f'{module} (in {", ".join(sorted(files))})')
        elif key not in declared:
            missing.append(f'{key} for {module} (in {", ".join(sorted(files))})')
    assert not unknown, f'add these imports to DEPENDENCY_KEYS: {unknown}'
    assert not missing, f'package.xml lacks exec_depend {missing}'


def _offline_modules() -> list[str]:
    names = []
    for path in sorted((ROOT / PACKAGE).rglob('*.py')):
        parts = path.relative_to(ROOT).with_suffix('').parts
        if parts[-1] == '__init__':
            parts = parts[:-1]
        name = '.'.join(parts)
        if name not in ROS_MODULES:
            names.append(name)
    return names


def test_offline_modules_import_without_rclpy():
    modules = _offline_modules()
    for needed in ('core.vehicle', 'core.model', 'core.road', 'core.scenario', 'core.sensors',
                   'core.simulation', 'core.trace', 'core.limits', 'io.recording', 'io.cdr',
                   'core.comfort', 'cli', 'commands.simulate'):
        assert f'{PACKAGE}.{needed}' in modules
    code = (
        'import importlib, json, sys\n'
        f'culprits = []\n'
        f'for name in {modules!r}:\n'
        '    importlib.import_module(name)\n'
        "    if 'rclpy' in sys.modules and not culprits:\n"
        '        culprits.append(name)\n'
        "print(json.dumps({'culprits': culprits, 'rclpy': 'rclpy' in sys.modules}))\n")
    result = subprocess.run([sys.executable, '-c', code], cwd=ROOT, env=dict(os.environ),
                            capture_output=True, text=True, timeout=180)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report == {'culprits': [], 'rclpy': False}, report


#: Pages whose examples run in the tests, each in a scratch directory of its own.
EXAMPLE_PAGES = ('README.md', 'docs/model.md', 'docs/node.md', 'docs/recordings.md',
                 'docs/diagnosis.md', 'docs/architecture.md', 'docs/testing.md',
                 'docs/benchmarks.md')


def _blocks(page: str, language: str) -> list[str]:
    text = (ROOT / page).read_text()
    blocks = text.split(f'```{language}\n')[1:]
    return [block.split('```', 1)[0] for block in blocks]


def _commands(page: str, executable: str) -> list[str]:
    lines = [line.split('#', 1)[0].strip() for block in _blocks(page, 'sh')
             for line in block.splitlines()]
    return [line for line in lines if line.startswith(f'.venv/bin/{executable} ')]


def _scratch(tmp_path: Path, page: str) -> Path:
    folder = tmp_path / Path(page).stem
    folder.mkdir()
    shutil.copytree(ROOT / 'config', folder / 'config')
    return folder


@pytest.mark.slow
def test_readme_offline_examples_run(tmp_path):
    # Every `ride7dof` shell line and every Python block of README.md and the docs pages, run
    # for real, in order, in a scratch directory per page that has the repository's config/;
    # every scenario YAML block loads.
    from ride7dof_ros.core.scenario import load_scenario

    env = dict(os.environ)
    venv_bin = str(Path(sys.executable).parent)
    assert len(_commands('README.md', 'ride7dof')) >= 3
    assert _blocks('README.md', 'python')
    ran = 0
    for page in EXAMPLE_PAGES:
        folder = _scratch(tmp_path, page)
        for command in _commands(page, 'ride7dof'):
            argv = command.split()
            argv[0] = os.path.join(venv_bin, 'ride7dof')
            result = subprocess.run(argv, cwd=folder, env=env, capture_output=True, text=True,
                                    timeout=300)
            assert result.returncode == 0, (page, command, result.stderr)
            out = Path(folder, argv[argv.index('--out') + 1])
            made = out if out.suffix else out / ('report.json' if argv[1] == 'gap'
                                                 else 'metadata.yaml')
            assert made.is_file(), (page, command)
            ran += 1
        for block in _blocks(page, 'python'):
            result = subprocess.run([sys.executable, '-c', block], cwd=folder, env=env,
                                    capture_output=True, text=True, timeout=300)
            assert result.returncode == 0, (page, block, result.stderr)
            ran += 1
        for block in _blocks(page, 'yaml'):
            (folder / 'example.yaml').write_text(block)
            assert load_scenario(folder / 'example.yaml').duration > 0, (page, block)
            ran += 1
    assert ran >= 10


@pytest.mark.ros
def test_readme_node_examples_run(tmp_path, ros_env):
    # Every `ride7dof_sim` shell line of README.md and the docs pages ends by itself with exit
    # code 0, and a `record_path` it names is a recording that reads back.
    from ride7dof_ros.io.recording import read_recording

    assert len(_commands('README.md', 'ride7dof_sim')) >= 2
    for page in EXAMPLE_PAGES:
        folder = _scratch(tmp_path, page)
        for command in _commands(page, 'ride7dof_sim'):
            argv = command.split()
            argv[0] = os.path.join(str(Path(sys.executable).parent), 'ride7dof_sim')
            result = subprocess.run(argv, cwd=folder, env=ros_env, capture_output=True,
                                    text=True, timeout=120)
            assert result.returncode == 0, (page, command, result.stderr[-2000:])
            for arg in argv:
                if arg.startswith('record_path:='):
                    trace = read_recording(folder / arg.split(':=', 1)[1])
                    assert trace.time[-1] > 0, (page, command)
