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
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = 'ride7dof_ros'
EXECUTABLES = ('ride7dof_sim', 'ride7dof', 'ride7dof_recorder', 'ride7dof_controller')
COLCON = Path(sys.executable).with_name('colcon')
#: Modules that talk to ROS 2 on purpose; every other module must not pull rclpy in.
ROS_MODULES = {f'{PACKAGE}.ros.node', f'{PACKAGE}.ros.recorder', f'{PACKAGE}.ros.controller',
               f'{PACKAGE}.ros.parameters', f'{PACKAGE}.ros.templates', f'{PACKAGE}.ros.wiring',
               f'{PACKAGE}.demo'}
#: The ROS 2 packages package.xml depends on by name (not rosdep keys of rosdistro's YAML).
ROS_PACKAGES = {'rclpy', 'sensor_msgs', 'std_msgs', 'geometry_msgs', 'diagnostic_msgs',
                'rosgraph_msgs', 'rcl_interfaces', 'builtin_interfaces', 'ament_index_python',
                'nav_msgs', 'tf2_msgs', 'launch', 'launch_ros'}
#: Imported top-level modules whose PyPI distribution has another name (PEP 503 normalised).
DISTRIBUTIONS = {'yaml': 'pyyaml', 'mcap_ros2': 'mcap-ros2-support', 'catkin_pkg': 'catkin-pkg',
                 'pydocstyle': 'pydocstyle', 'importlinter': 'import-linter'}
#: The optional extras of setup.py and the modules they provide (docs/packaging.md).
EXTRA_MODULES = {'mujoco': {'mujoco'}, 'mdf': {'asammdf', 'h5py'}, 'plots': {'matplotlib'},
                 'study': {'dask', 'pyarrow'}, 'control': {'control'}}
#: The rows of docs/packaging.md's key table: kind and where package.xml declares the key.
KINDS = {'binary', 'pip', 'none'}
DECLARED_AS = {'exec_depend', 'test_depend', '-'}


def _copy_source(destination: Path) -> None:
    for name in ('package.xml', 'setup.py', 'setup.cfg', 'resource', 'config', 'launch',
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
    launches = sorted(p.name for p in (prefix / 'share' / PACKAGE / 'launch').glob('*.py'))
    assert launches == sorted(p.name for p in (ROOT / 'launch').glob('*.launch.py')) and launches
    # The installed command line runs from the install space, not from the source tree.
    site = next((prefix / 'lib').glob('python3*/site-packages'))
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
    import xml.etree.ElementTree as ElementTree

    text = (ROOT / 'package.xml').read_text(encoding='utf-8')
    root = ElementTree.fromstring(text)  # well-formed XML, or this raises
    assert root.tag == 'package' and root.get('format') == '3', root.attrib
    assert 'package_format3.xsd' in text, 'package.xml lacks the format 3 xml-model schema line'
    package = _package_xml()
    package.validate()
    assert package.package_format == 3
    assert package.name == PACKAGE
    assert package.get_build_type() == 'ament_python'
    assert package.licenses and package.maintainers
    setup = (ROOT / 'setup.py').read_text()
    assert f"version='{package.version}'" in setup


def _normalise(name: str) -> str:
    """Return a distribution name as PEP 503 compares it (``catkin_pkg`` is ``catkin-pkg``)."""
    return re.sub(r'[-_.]+', '-', name).lower()


def _requirements(name: str) -> dict[str, str]:
    """Return the requirements of a requirements file: normalised name -> the whole line."""
    found = {}
    for line in (ROOT / name).read_text().splitlines():
        line = line.split('#', 1)[0].strip()
        if line and not line.startswith('-'):
            found[_normalise(re.split(r'[\[<>=!~; ]', line, maxsplit=1)[0])] = line
    return found


def _setup_constant(name: str):
    """Return a literal module-level constant of setup.py (``INSTALL_REQUIRES``, ...)."""
    tree = ast.parse((ROOT / 'setup.py').read_text())
    for node in tree.body:
        targets = [getattr(target, 'id', None) for target in getattr(node, 'targets', ())]
        if isinstance(node, ast.Assign) and targets == [name]:
            return ast.literal_eval(node.value)
    raise AssertionError(f'setup.py has no module-level {name} = <literal>')


def _key_table() -> dict[str, dict[str, str]]:
    """Return docs/packaging.md's rosdep key table: normalised PyPI name -> its row."""
    text = (ROOT / 'docs' / 'packaging.md').read_text()
    section = text.split('\n## rosdep keys\n', 1)[1].split('\n## ', 1)[0]
    rows = {}
    for line in section.splitlines():
        cells = [cell.strip().strip('`') for cell in line.strip().strip('|').split('|')]
        if not line.startswith('|') or cells[0] in ('package (PyPI)', '---'):
            continue
        name, key, kind, declared = cells[:4]
        rows[_normalise(name)] = {'name': name, 'key': key, 'kind': kind, 'declared': declared}
    assert len(rows) >= 10, 'docs/packaging.md: no rosdep key table found under ## rosdep keys'
    return rows


def _declared() -> dict[str, str]:
    """Return package.xml's dependencies: key -> exec_depend or test_depend."""
    package = _package_xml()
    found = {dep.name: 'exec_depend' for dep in package.exec_depends}
    found.update({dep.name: 'test_depend' for dep in package.test_depends
                  if dep.name not in found})
    return found


def test_the_rosdep_key_table_is_consistent():
    # A binary key has no -pip suffix, a pip key has it, and a package without a key in
    # rosdistro is declared nowhere in package.xml (an unknown key breaks rosdep install).
    bad = []
    for name, row in _key_table().items():
        key, kind, declared = row['key'], row['kind'], row['declared']
        if kind not in KINDS or declared not in DECLARED_AS:
            bad.append(f'{row["name"]}: kind {kind!r} or declared as {declared!r} unknown')
        elif kind == 'none' and (key != '-' or declared != '-'):
            bad.append(f'{row["name"]}: no rosdep key, yet key {key!r} declared as {declared!r}')
        elif kind != 'none' and (key.endswith('-pip') != (kind == 'pip') or declared == '-'):
            bad.append(f'{row["name"]}: key {key!r} of kind {kind!r} declared as {declared!r}')
    assert not bad, 'docs/packaging.md key table: ' + '; '.join(bad)


def test_package_xml_declares_exactly_the_checked_keys():
    table = {row['key']: row['declared'] for row in _key_table().values() if row['key'] != '-'}
    declared = _declared()
    unchecked = sorted(set(declared) - set(table) - ROS_PACKAGES)
    assert not unchecked, (f'package.xml declares {unchecked}, which docs/packaging.md does not '
                           f'list: check the key in rosdistro and add its row')
    wrong = sorted(f'{key} (package.xml: {declared.get(key, "missing")}, docs: {where})'
                   for key, where in table.items() if declared.get(key) != where)
    assert not wrong, f'package.xml and docs/packaging.md disagree on {wrong}'


def test_every_requirement_has_its_package_xml_dependency():
    # requirements.txt is the core: each line an exec_depend (or a package without a rosdep
    # key); requirements-test.txt adds the extras and the test tools: a test_depend or none.
    table, declared = _key_table(), _declared()
    problems = []
    for file, wanted in (('requirements.txt', 'exec_depend'),
                         ('requirements-test.txt', 'test_depend')):
        for name in _requirements(file):
            if name.startswith('ros-jazzy-'):
                key = name.removeprefix('ros-jazzy-').replace('-', '_')
                if declared.get(key) != 'exec_depend':
                    problems.append(f'{file}: {name} has no <exec_depend>{key}</exec_depend>')
                continue
            row = table.get(name)
            if row is None:
                problems.append(f'{file}: {name} is not in the key table of docs/packaging.md')
            elif row['declared'] not in (wanted, '-'):
                problems.append(f'{file}: {name} is declared as {row["declared"]}, not {wanted}')
    assert not problems, '\n'.join(problems)
    listed = set(_requirements('requirements.txt')) | set(_requirements('requirements-test.txt'))
    assert not set(table) - listed, f'in the key table, not required: {set(table) - listed}'


def _imported_top_modules(*folders: str) -> dict[str, set[str]]:
    found: dict[str, set[str]] = {}
    for folder in folders:
        for path in (ROOT / folder).rglob('*.py'):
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


def _third_party(*folders: str) -> dict[str, set[str]]:
    local = {path.stem for folder in ('test', 'bench', 'examples')
             for path in (ROOT / folder).rglob('*.py')}
    return {module: files for module, files in _imported_top_modules(*folders).items()
            if module not in sys.stdlib_module_names and module not in local
            and module not in (PACKAGE, '__future__')}


def test_every_import_of_the_package_is_a_declared_dependency():
    # A ROS 2 module is an exec_depend; any other one is in the core (requirements.txt and
    # setup.py install_requires) or in one of the optional extras.
    declared, core = _declared(), set(_requirements('requirements.txt'))
    extras = set().union(*EXTRA_MODULES.values())
    problems = []
    for module, files in sorted(_third_party(PACKAGE).items()):
        where = ', '.join(sorted(files))
        if module in ROS_PACKAGES:
            if declared.get(module) != 'exec_depend':
                problems.append(f'{module} (in {where}): no <exec_depend>{module}</exec_depend>')
        elif DISTRIBUTIONS.get(module, _normalise(module)) not in core | extras:
            problems.append(f'{module} (in {where}): neither in requirements.txt nor an extra')
    assert not problems, '\n'.join(problems)


def test_every_import_of_the_tests_is_in_requirements_test():
    required = set(_requirements('requirements.txt')) | set(_requirements('requirements-test.txt'))
    ros = {f'ros-jazzy-{name.replace("_", "-")}' for name in ROS_PACKAGES}
    missing = sorted(f'{module} (in {", ".join(sorted(files))})'
                     for module, files in _third_party('test', 'bench').items()
                     if module not in ROS_PACKAGES
                     and DISTRIBUTIONS.get(module, _normalise(module)) not in required | ros)
    assert not missing, f'add these to requirements-test.txt (and docs/packaging.md): {missing}'


def test_setup_py_core_and_extras_match_the_requirements():
    core = {_normalise(name) for name in _setup_constant('INSTALL_REQUIRES')} - {'setuptools'}
    wheels = {name for name in _requirements('requirements.txt') if name.startswith('ros-')}
    assert core == set(_requirements('requirements.txt')) - wheels, (
        'setup.py INSTALL_REQUIRES and requirements.txt (less the ROS 2 wheels) differ')
    extras = _setup_constant('EXTRAS_REQUIRE')
    assert set(extras) == set(EXTRA_MODULES), f'setup.py extras are {sorted(extras)}'
    tests = _requirements('requirements-test.txt')
    for extra, requirements in extras.items():
        names = {_normalise(re.split(r'[\[<>=!~; ]', line, maxsplit=1)[0])
                 for line in requirements}
        assert names == EXTRA_MODULES[extra], f'extra {extra!r}: {sorted(names)}'
        for line in requirements:
            name = _normalise(re.split(r'[\[<>=!~; ]', line, maxsplit=1)[0])
            assert tests.get(name) == line, (
                f'extra {extra!r} requires {line!r}; requirements-test.txt has '
                f'{tests.get(name)!r}: keep them the same, the tests run what the extra installs')
        assert name not in _requirements('requirements.txt'), f'{name} is not an extra then'


#: Runs a snippet with the optional extras made unimportable, as in a lean install; the snippet
#: may call ``outcome(step)``: ``'ok: <repr of what step() returned>'`` or
#: ``'ErrorType: message'``.
_WITHOUT_EXTRAS = """
import importlib.abc, sys
class _NoExtras(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in {blocked!r}:
            raise ModuleNotFoundError(f'No module named {{name!r}}', name=name)
sys.meta_path.insert(0, _NoExtras())
def outcome(step):
    try:
        result = step()
    except Exception as err:
        return f'{{type(err).__name__}}: {{err}}'
    return f'ok: {{result!r}}'
"""

#: The modules that cannot be imported without an extra, and that extra.
NEEDS_EXTRA = {f'{PACKAGE}.emulator.{name}': 'mujoco'
               for name in ('mujoco_car', 'mujoco_model', 'mujoco_forces')}


def _outcomes_without_extras(steps: dict[str, str], cwd: Path,
                             setup: str = '') -> tuple[dict[str, str], list[str]]:
    """
    Run each step (a Python expression) in one lean interpreter; return outcomes and stderr.

    ``setup`` runs first (imports the steps need). Every step runs, whether or not the ones
    before it raised.
    """
    blocked = sorted(set().union(*EXTRA_MODULES.values()))
    code = (setup + 'import json\nresults = {}\n'
            + ''.join(f'results[{key!r}] = outcome(lambda: {step})\n'
                      for key, step in steps.items())
            + 'print(json.dumps(results))\n')
    result = subprocess.run([sys.executable, '-c', _WITHOUT_EXTRAS.format(blocked=blocked) + code],
                            cwd=cwd, env=dict(os.environ), capture_output=True, text=True,
                            timeout=180)
    assert result.returncode == 0, result.stderr
    return (json.loads(result.stdout.strip().splitlines()[-1]),
            result.stderr.strip().splitlines())


def _is_missing_extra(message: str, extra: str) -> bool:
    return message.startswith('MissingExtraError: ') and f"'ride7dof_ros[{extra}]'" in message


def test_the_package_imports_without_the_optional_extras():
    # Every module, the node's included, imports in a lean install; only the MuJoCo emulator
    # needs its extra, and says so in one line.
    modules = _offline_modules() + sorted(ROS_MODULES - {f'{PACKAGE}.demo'})
    assert set(NEEDS_EXTRA) <= set(modules), sorted(set(NEEDS_EXTRA) - set(modules))
    outcomes, _ = _outcomes_without_extras(
        {name: f'importlib.import_module({name!r})' for name in modules}, ROOT,
        setup='import importlib\n')
    failed = {name: said for name, said in outcomes.items() if not said.startswith('ok: ')}
    assert set(failed) == set(NEEDS_EXTRA), failed
    for name, message in failed.items():
        assert _is_missing_extra(message, NEEDS_EXTRA[name]), (name, message)


def test_a_missing_extra_ends_the_command_with_one_line(tmp_path):
    from scipy.io import savemat

    savemat(tmp_path / 'v5.mat', {'t': [0.0, 1.0, 2.0]})
    (tmp_path / 'run.mf4').write_bytes(b'MDF     4.10    ' + bytes(48))
    with (tmp_path / 'v73.mat').open('wb') as stream:  # MATLAB's v7.3 header, then HDF5
        stream.write(b'MATLAB 7.3 MAT-file, HDF5'.ljust(116) + bytes(8) + b'\x00\x02IM'
                     + bytes(384) + b'\x89HDF\r\n\x1a\n' + bytes(64))
    steps = {
        'emulate': "cli.main(['emulate', 'step', '--engine', 'mujoco', '--out', 'run'])",
        'figures': "draw_paper_figures([], Path('figures.png'))",
        'report.json': 'report._versions()', 'report figures': 'report._pyplot()',
        'mdf': "open_measured(Path('run.mf4'))", 'mat v7.3': "open_measured(Path('v73.mat'))",
        'mat v5': "open_measured(Path('v5.mat')).column('t').values.tolist()"}
    outcomes, stderr = _outcomes_without_extras(steps, tmp_path, setup=(
        'from pathlib import Path\n'
        'from ride7dof_ros import cli\n'
        'from ride7dof_ros.commands.figures import draw_paper_figures\n'
        'from ride7dof_ros.diagnosis import report\n'
        'from ride7dof_ros.io.readers import open_measured\n'))
    # The command prints one line and ends with exit code 2, before it writes anything.
    assert outcomes['emulate'] == 'ok: 2' and not (tmp_path / 'run').exists(), outcomes
    assert len(stderr) == 1 and stderr[0].startswith('ride7dof emulate: error: '), stderr
    assert "pip install 'ride7dof_ros[mujoco]'" in stderr[0], stderr
    for step, extra in (('figures', 'plots'), ('report.json', 'plots'),
                        ('report figures', 'plots'), ('mdf', 'mdf'), ('mat v7.3', 'mdf')):
        assert _is_missing_extra(outcomes[step], extra), (step, outcomes[step])
    assert outcomes['mat v5'] == 'ok: [0.0, 1.0, 2.0]', outcomes['mat v5']  # scipy alone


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
