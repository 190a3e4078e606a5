# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""Scenarios: built-ins, YAML files, and error messages that name the bad value."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from ride7dof_ros.core import road as roads
from ride7dof_ros.core.scenario import BUILTIN, ForcePulse, Scenario, load_scenario
from ride7dof_ros.errors import ScenarioError

NEEDED = ('paper_pitch_test', 'left_bump', 'iso8608_c', 'sine', 'swept_sine', 'step',
          'actuator_pulse')


@pytest.mark.parametrize('name', NEEDED)
def test_builtin_scenarios_load(name):
    assert name in BUILTIN
    scenario = load_scenario(name)
    assert scenario.duration > 0 and scenario.speed >= 0
    heights = scenario.wheel_heights(np.linspace(0, scenario.duration, 101), 2.6)
    assert heights.shape == (101, 4) and np.all(np.isfinite(heights))


def test_paper_pitch_test_is_the_papers():
    scenario = load_scenario('paper_pitch_test')
    assert scenario.speed == pytest.approx(20 / 3.6)
    bump = scenario.road
    assert isinstance(bump, roads.Bump)
    assert (bump.height, bump.length, bump.ramp, bump.tracks) == (0.075, 0.4, 0.02, 'both')
    events = scenario.events(2.6)
    # Rear wheels reach the bump L / v = 0.468 s after the front wheels.
    assert events['rear_impact'] - events['front_impact'] == pytest.approx(0.468, abs=5e-4)
    t = np.arange(0, scenario.duration, 1e-3)
    wheels = scenario.wheel_heights(t, 2.6)
    assert t[np.argmax(wheels[:, 0] > 0)] == pytest.approx(events['front_impact'], abs=2e-3)
    assert t[np.argmax(wheels[:, 2] > 0)] == pytest.approx(events['rear_impact'], abs=2e-3)


def test_left_bump_is_on_the_left_track_only():
    wheels = load_scenario('left_bump').wheel_heights(np.arange(0, 5, 1e-3), 2.6)
    assert wheels[:, 0].max() == pytest.approx(0.075) and wheels[:, 2].max() > 0
    assert np.all(wheels[:, [1, 3]] == 0)


def test_actuator_pulses_make_forces():
    scenario = Scenario('p', roads.Flat(), speed=0.0, duration=3.0,
                        actuator=(ForcePulse('fr', 1.0, 0.5, 300.0),
                                  ForcePulse('fr', 1.25, 0.5, -100.0)))
    forces = scenario.forces(np.array([0.99, 1.0, 1.3, 1.6, 1.8]))
    np.testing.assert_array_equal(forces[:, 1], [0, 300, 200, -100, 0])
    assert np.all(forces[:, [0, 2, 3]] == 0)


def test_yaml_scenario(tmp_path):
    (tmp_path / 'profile.csv').write_text('distance,left,right\n0,0,0\n10,0.01,0.02\n')
    path = tmp_path / 'mine.yaml'
    path.write_text(textwrap.dedent("""\
        name: my_test
        speed: 8.0
        duration: 2.5
        road: {type: csv, path: profile.csv}
        actuator:
          - {corner: rl, start: 0.5, duration: 0.2, force: 250.0}
        """))
    scenario = load_scenario(path)
    assert (scenario.name, scenario.speed, scenario.duration) == ('my_test', 8.0, 2.5)
    assert isinstance(scenario.road, roads.CsvRoad)
    # Front wheels at 8 m: 0.008 and 0.016; rears 2.6 m behind.
    np.testing.assert_allclose(scenario.wheel_heights(1.0, 2.6), [0.008, 0.016, 0.0054, 0.0108])
    assert scenario.forces(0.6)[2] == 250.0


def test_yaml_bump_scenario(tmp_path):
    path = tmp_path / 'bump.yml'
    path.write_text('road: {type: bump, height: 0.05, start: 2.0, tracks: right}\n'
                    'speed: 4.0\n')
    scenario = load_scenario(str(path))
    assert scenario.road == roads.Bump(height=0.05, start=2.0, tracks='right')
    assert scenario.events(2.6)['front_impact'] == pytest.approx(0.5)


@pytest.mark.parametrize('text,words', [
    ('road: {type: gravel}\n', ['gravel']),
    ('road: {type: bump}\nduration: -3\n', ['duration', '-3']),
    ('road: {type: bump}\nspeed: fast\n', ['speed', 'fast']),
    ('road: {type: bump, hieght: 0.1}\n', ['hieght']),
    ('road: {type: flat}\nwheels: 4\n', ['wheels']),
    ('speed: 3\n', ['road']),
    ('road: {type: flat}\nactuator:\n  - {corner: xx, start: 0, duration: 1, force: 1}\n',
     ['xx']),
    ('road: {type: flat}\nactuator:\n  - {corner: fl, start: 0, duration: 0, force: 1}\n',
     ['duration', '0']),
    ('road: {type: iso8608, road_class: Q}\n', ["'Q'"]),
    ('road: {type: csv, path: missing.csv}\n', ['missing.csv']),
    ('road: [unclosed\n', ['bad.yaml']),
])
def test_bad_yaml_names_the_bad_value(tmp_path, text, words):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    for word in words:
        assert word in str(info.value)


def test_unknown_scenario_name_lists_the_builtins():
    with pytest.raises(ScenarioError) as info:
        load_scenario('no_such_test')
    assert 'no_such_test' in str(info.value) and 'paper_pitch_test' in str(info.value)


def test_reduced_layouts_see_the_road_under_their_first_member():
    scenario = load_scenario('left_bump')
    t = np.arange(0, scenario.duration, 1e-3)
    full = scenario.wheel_heights(t, 2.6)
    np.testing.assert_array_equal(scenario.wheel_heights(t, 2.6, 'quarter'), full[:, [0]])
    np.testing.assert_array_equal(scenario.wheel_heights(t, 2.6, 'half_roll'), full[:, [0, 1]])
    np.testing.assert_array_equal(scenario.wheel_heights(t, 2.6, 'half_pitch'), full[:, [0, 2]])
    # the left bump: the half-roll car's left wheel climbs it, its right one does not
    half_roll = scenario.wheel_heights(t, 2.6, 'half_roll')
    assert half_roll[:, 0].max() == pytest.approx(0.075) and half_roll[:, 1].max() == 0.0


def test_pulses_name_the_layouts_corners():
    pulse = Scenario('q', roads.Flat(), speed=0.0, duration=2.0,
                     actuator=(ForcePulse('q', 0.5, 0.5, 3.0),))
    t = np.array([0.4, 0.6, 1.1])
    np.testing.assert_array_equal(pulse.forces(t, 'quarter'), [[0.0], [3.0], [0.0]])
    with pytest.raises(ScenarioError, match="pulse at corner 'q', but a full vehicle has"):
        pulse.forces(t)
    rear = Scenario('r', roads.Flat(), actuator=(ForcePulse('r', 0.5, 0.5, 9.0),))
    assert rear.forces(t, 'half_pitch')[1].tolist() == [0.0, 9.0]
    assert rear.forces(t, 'half_roll')[1].tolist() == [0.0, 9.0]
    with pytest.raises(ScenarioError, match="corner must be one of.*got 'x'"):
        ForcePulse('x', 0.0, 1.0, 1.0)


def test_a_road_in_time_is_a_rig_standing_still(tmp_path):
    """road_in_time reads the profile's metres as seconds, at speed 0; a speed is refused."""
    path = tmp_path / 'rig.yaml'
    path.write_text('name: rig\nroad_in_time: true\nduration: 2.0\n'
                    'road: {type: sine, amplitude: 0.003, wavelength: 0.5}\n')
    scenario = load_scenario(path)
    assert scenario.speed == 0.0 and scenario.road_in_time
    t = np.linspace(0.0, 2.0, 401)
    heights = scenario.wheel_heights(t, 2.6, 'quarter')[:, 0]
    np.testing.assert_allclose(heights, roads.Sine(amplitude=0.003, wavelength=0.5).heights(t)[0],
                               atol=1e-12)
    with pytest.raises(ScenarioError, match='speed must be 0'):
        Scenario('x', roads.Flat(), speed=2.0, road_in_time=True)
