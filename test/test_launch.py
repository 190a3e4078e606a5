# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The launch files: they parse, and every executable, parameter and file they name exists.

There is no launch wheel here, so each file is loaded against stand-ins of ``launch`` and
``launch_ros`` (put into ``sys.modules``) that record what the file asks for. Its opaque
functions then run on a launch context holding the declared arguments, and the nodes they
return are checked against the package: the executable against setup.py's entry points, the
parameters against those the node declares, the default parameters file against config/.
One configuration is also run as launch would run it, on the node's own command line.
"""

from __future__ import annotations

import ast
import importlib.util
import re
import subprocess
import sys
import types
from pathlib import Path

import pytest

from ride7dof_ros.ros.config import PARAMETER_NAMES

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / 'launch'
PACKAGE = 'ride7dof_ros'
#: Parameters every rclpy node declares itself.
NODE_BUILTIN = {'use_sim_time'}


class _Recorded:
    """A stand-in of a launch class: it keeps what it was built with."""

    def __init__(self, *args, **kwargs) -> None:
        self.args, self.kwargs = args, kwargs


class _LaunchConfiguration(_Recorded):
    def perform(self, context) -> str:
        return context.launch_configurations[self.args[0]]


_CLASSES = {
    'launch': ('LaunchDescription',),
    'launch.actions': ('DeclareLaunchArgument', 'OpaqueFunction', 'IncludeLaunchDescription',
                       'LogInfo'),
    'launch.substitutions': ('PathJoinSubstitution',),
    'launch.launch_description_sources': ('PythonLaunchDescriptionSource',),
    'launch_ros': (),
    'launch_ros.actions': ('Node',),
    'launch_ros.substitutions': ('FindPackageShare',),
}


@pytest.fixture
def load(monkeypatch):
    """Return a loader of a launch file against the stand-ins."""
    for name, classes in _CLASSES.items():
        module = types.ModuleType(name)
        for cls in classes:
            setattr(module, cls, type(cls, (_Recorded,), {}))
        monkeypatch.setitem(sys.modules, name, module)
    sys.modules['launch.substitutions'].LaunchConfiguration = _LaunchConfiguration

    def load(name: str):
        path = LAUNCH / name
        spec = importlib.util.spec_from_file_location(name.replace('.', '_'), path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module

    return load


def _entry_points() -> set[str]:
    """Return the console scripts of setup.py, read from its source."""
    tree = ast.parse((ROOT / 'setup.py').read_text())
    scripts = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values):
                if isinstance(key, ast.Constant) and key.value == 'console_scripts':
                    scripts |= {item.value.split('=')[0].strip() for item in value.elts}
    return scripts


def _arguments(description) -> dict[str, object]:
    """Return the declared launch arguments of a launch description and their defaults."""
    return {entry.args[0]: entry.kwargs['default_value'] for entry in description.args[0]
            if type(entry).__name__ == 'DeclareLaunchArgument'}


def _context(arguments: dict[str, object], **given: str):
    values = {name: value for name, value in arguments.items() if isinstance(value, str)}
    values.update(given)
    return types.SimpleNamespace(launch_configurations=values)


def _share_path(substitution) -> Path:
    """Return the source file a ``PathJoinSubstitution([FindPackageShare(PACKAGE), ...])`` is."""
    share, *parts = substitution.args[0]
    assert type(share).__name__ == 'FindPackageShare' and share.args == (PACKAGE,)
    return ROOT.joinpath(*parts)


def test_every_launch_file_parses_and_has_a_launch_description():
    files = sorted(LAUNCH.glob('*.launch.py'))
    assert {path.name for path in files} >= {'sim.launch.py', 'hil.launch.py'}
    for path in files:
        text = path.read_text()
        tree = ast.parse(text, filename=str(path))
        functions = {node.name for node in tree.body if isinstance(node, ast.FunctionDef)}
        assert 'generate_launch_description' in functions, path.name
        assert text.startswith('# Copyright 2026 The ride7dof_ros authors\n'
                               '# SPDX-License-Identifier: Apache-2.0\n'), path.name


def test_setup_py_installs_the_launch_files_and_package_xml_needs_launch_ros():
    text = (ROOT / 'setup.py').read_text()
    assert re.search(r"\(f'share/\{PACKAGE\}/launch', glob\('launch/\*\.launch\.py'\)\)", text)
    assert '<exec_depend>launch_ros</exec_depend>' in (ROOT / 'package.xml').read_text()


def test_sim_launch_names_the_node_its_parameters_and_an_existing_params_file(load):
    module = load('sim.launch.py')
    description = module.generate_launch_description()
    arguments = _arguments(description)
    assert _share_path(arguments['params_file']) == ROOT / 'config' / 'ride7dof_sim.yaml'
    assert (ROOT / 'config' / 'ride7dof_sim.yaml').is_file()
    (opaque,) = [e for e in description.args[0] if type(e).__name__ == 'OpaqueFunction']
    # the defaults: the file's values only (and use_sim_time)
    (node,) = opaque.kwargs['function'](_context(arguments))
    assert node.kwargs['executable'] in _entry_points()
    assert node.kwargs['package'] == PACKAGE and node.kwargs['namespace'] == ''
    params_file, overrides = node.kwargs['parameters']
    assert params_file.args == ('params_file',)
    assert overrides == {'use_sim_time': False}
    # every argument set: each sets a parameter the node declares, with its type
    (node,) = opaque.kwargs['function'](_context(
        arguments, namespace='car1', use_sim_time='true', layout='quarter',
        record_path='/tmp/x', duration='2.5', ground_truth='true'))
    overrides = node.kwargs['parameters'][1]
    assert overrides == {'use_sim_time': True, 'vehicle.layout': 'quarter',
                         'record_path': '/tmp/x', 'duration': 2.5, 'ground_truth.odom': True,
                         'ground_truth.joint_states': True, 'ground_truth.tire_loads': True}
    named = {param for params in module.NODE_PARAMETERS.values() for param in params}
    assert named <= set(PARAMETER_NAMES) | NODE_BUILTIN
    assert node.kwargs['namespace'] == 'car1'


def test_hil_launch_includes_the_sim_launch_and_names_the_controller(load, monkeypatch):
    sim = load('sim.launch.py')
    sim_arguments = set(_arguments(sim.generate_launch_description()))
    module = load('hil.launch.py')
    description = module.generate_launch_description()
    arguments = _arguments(description)
    (include,) = [e for e in description.args[0]
                  if type(e).__name__ == 'IncludeLaunchDescription']
    assert _share_path(include.args[0].args[0]) == LAUNCH / 'sim.launch.py'
    passed = dict(include.kwargs['launch_arguments'])
    # every argument passed on is one sim.launch.py declares, and one this file declares
    assert set(passed) <= sim_arguments and set(passed) <= set(arguments)
    assert set(passed) == sim_arguments  # none is left at sim.launch.py's default
    (opaque,) = [e for e in description.args[0] if type(e).__name__ == 'OpaqueFunction']
    controller = opaque.kwargs['function']
    # The controller is an entry point of setup.py; outside an install (no ament index) the
    # launch says so instead of naming an executable launch_ros could not find.
    executable = module.CONTROLLER
    assert executable in _entry_points()
    monkeypatch.setattr(module, 'installed', lambda name: False)
    (note,) = controller(_context(arguments))
    assert type(note).__name__ == 'LogInfo' and executable in note.kwargs['msg']
    monkeypatch.setattr(module, 'installed', lambda name: name == executable)
    (node,) = controller(_context(arguments, namespace='car1', use_sim_time='true'))
    assert node.kwargs['executable'] == executable and node.kwargs['namespace'] == 'car1'
    assert node.kwargs['parameters'] == [{'use_sim_time': True, 'law': 'skyhook'}]
    (node,) = controller(_context(arguments, law='lqr', layout='quarter'))
    (parameters,) = node.kwargs['parameters']
    assert parameters == {'use_sim_time': False, 'law': 'lqr', 'vehicle.layout': 'quarter'}
    # every parameter it sets is one the controller declares, every law one it knows
    from ride7dof_ros.core.control import LAWS
    from ride7dof_ros.ros.controller import PARAMETER_NAMES as CONTROLLER_PARAMETERS

    assert set(module.CONTROLLER_PARAMETERS) <= set(CONTROLLER_PARAMETERS)
    assert arguments['law'] in LAWS
    assert controller(_context(arguments, controller='false')) == []


def test_installed_is_false_outside_an_install(load):
    # Outside a colcon install (here) the package is not in the ament index.
    module = load('hil.launch.py')
    assert module.installed(module.CONTROLLER) is False


@pytest.mark.ros
def test_the_node_takes_what_sim_launch_gives_it(load, ros_env):
    """Run the node on the command line launch_ros builds for sim.launch.py's node."""
    module = load('sim.launch.py')
    arguments = _arguments(module.generate_launch_description())
    rig = ROOT / 'config' / 'ride7dof_rig_quarter.yaml'
    context = _context(arguments, params_file=str(rig), namespace='rig1', layout='quarter',
                       duration='0.2')
    (node,) = module.sim_node(context)
    params_file, overrides = node.kwargs['parameters']
    cmd = [sys.executable, '-m', 'ride7dof_ros.ros.node', '--ros-args',
           '-r', f'__node:={node.kwargs["name"]}', '-r', f'__ns:=/{node.kwargs["namespace"]}',
           '--params-file', params_file.perform(context)]
    for name, value in overrides.items():
        cmd += ['-p', f'{name}:={str(value).lower() if isinstance(value, bool) else value}']
    done = subprocess.run(cmd + ['-p', 'rate_hz:=200'], env=ros_env, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert '[rig1.ride7dof_sim]' in done.stderr and 'layout quarter' in done.stderr
