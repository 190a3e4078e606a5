# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""Tests of the node's parameter table and validation (no ROS)."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from ride7dof_ros.core.layout import LAYOUTS
from ride7dof_ros.core.sensors import CHANNELS, default_channels
from ride7dof_ros.core.vehicle import FIELD_NAMES, VehicleParams
from ride7dof_ros.errors import ParameterError, ScenarioError
from ride7dof_ros.ros.config import (
    PARAMETERS,
    VEHICLE_NAMES,
    VEHICLE_PARAMETERS,
    config_from_parameters,
    defaults,
    layout_defaults,
)

CONFIG = Path(__file__).resolve().parents[1] / 'config'
PARAMS_FILE = CONFIG / 'ride7dof_sim.yaml'


def test_defaults_are_the_paper_pitch_test_in_real_time_with_the_nominal_vehicle():
    cfg = config_from_parameters({})
    assert cfg.scenario.name == 'paper_pitch_test'
    assert cfg.vehicle == VehicleParams()
    assert cfg.rate_hz == 1000.0 and cfg.real_time_factor == 1.0 and cfg.duration == 0.0
    assert not cfg.clock_published
    assert cfg.layout.sprung_positions is None and cfg.noise is not None


def test_params_file_holds_every_parameter_with_its_default():
    text = PARAMS_FILE.read_text()
    values = yaml.safe_load(text)['/**']['ros__parameters']
    # a parameter the full car does not use (default None) is there as a comment only
    assert set(values) == {spec.name for spec in PARAMETERS if spec.default is not None}
    for spec in PARAMETERS:
        if spec.default is None:
            assert f'    # {spec.name}: ' in text, spec.name
            continue
        expected = list(spec.default) if isinstance(spec.default, tuple) else spec.default
        assert values[spec.name] == expected, spec.name
    assert config_from_parameters(values) == config_from_parameters({})


def test_the_quarter_rig_params_file_is_the_rig_vehicle():
    data = yaml.safe_load((CONFIG / 'ride7dof_rig_quarter.yaml').read_text())
    cfg = config_from_parameters(data['/**']['ros__parameters'])
    assert cfg.vehicle == VehicleParams.from_yaml(CONFIG / 'rig_quarter.yaml')
    assert cfg.vehicle.layout == 'quarter' and cfg.vehicle.ct.tolist() == [5.0]
    assert cfg.layout.channel_names('quarter') == (
        'sprung_q', 'unsprung_q', 'disp_sprung_q', 'disp_unsprung_q', 'travel_q')


def test_each_layout_takes_its_own_vehicle_parameters_with_its_nominal_share():
    for layout in LAYOUTS:
        cfg = config_from_parameters({'vehicle.layout': layout})
        assert cfg.vehicle == VehicleParams.nominal(layout)
        assert cfg.layout.channel_names(layout) == default_channels(layout)
        declared = layout_defaults(layout)
        assert config_from_parameters(declared) == cfg
        for name in VEHICLE_NAMES:
            assert (declared[f'vehicle.{name}'] is None) == \
                (name not in VEHICLE_PARAMETERS[layout]), (layout, name)
    assert layout_defaults('full') == defaults()
    # INTERFACE.md "Layouts": axle-free names for half_roll and quarter, per axle otherwise
    assert VEHICLE_PARAMETERS['quarter'] == ('mass', 'mu', 'ks', 'cs', 'kt', 'ct', 'gravity')
    assert VEHICLE_PARAMETERS['half_roll'] == ('mass', 'ixx', 'track', 'mu', 'ks', 'cs', 'kt',
                                               'ct', 'gravity')
    assert set(VEHICLE_PARAMETERS['half_pitch']) == set(VEHICLE_PARAMETERS['full']) - {
        'ixx', 'track'}
    cfg = config_from_parameters({'vehicle.layout': 'half_roll', 'vehicle.kt': 2e5,
                                  'vehicle.ct': 40, 'vehicle.ixx': 150.0})
    assert cfg.vehicle.kt.tolist() == [2e5, 2e5] and cfg.vehicle.ct.tolist() == [40.0, 40.0]
    assert cfg.vehicle.ixx == 150.0 and cfg.vehicle.mass == VehicleParams().mass / 2
    cfg = config_from_parameters({'vehicle.ct_rear': 250.0})
    assert cfg.vehicle.ct.tolist() == [0.0, 0.0, 250.0, 250.0]


def test_displacement_sensors_are_a_sensor_group():
    cfg = config_from_parameters({'sensors.displacement': True, 'rate_hz': 1000,
                                  'displacement_rate_hz': 250, 'noise.disp_std': 1e-3})
    assert cfg.layout.channel_names('full') == CHANNELS + tuple(
        f'{kind}_{c}' for kind in ('disp_sprung', 'disp_unsprung', 'travel')
        for c in ('fl', 'fr', 'rl', 'rr'))
    assert cfg.every('displacement') == 4 and cfg.noise.disp_std == 1e-3
    assert config_from_parameters({}).layout.channels is None  # the fast full-car path
    with pytest.raises(ParameterError, match='displacement_rate_hz'):
        config_from_parameters({'displacement_rate_hz': 300.0})


@pytest.mark.parametrize('values, words', [
    ({'vehicle.layout': 'semi'}, "'vehicle.layout' must be one of full, half_pitch"),
    ({'vehicle.layout': 3}, "'vehicle.layout'"),
    ({'vehicle.layout': 'quarter', 'vehicle.ixx': 300.0},
     "'vehicle.ixx' is not one of vehicle.layout quarter, which takes vehicle.mass, "
     'vehicle.mu'),
    ({'vehicle.layout': 'half_roll', 'vehicle.ks_front': 1e4}, "'vehicle.ks_front'"),
    ({'vehicle.kt': 1e5}, "'vehicle.kt' is not one of vehicle.layout full"),
    ({'vehicle.layout': 'quarter', 'vehicle.mu': 'heavy'}, "'vehicle.mu' must be a finite"),
    ({'vehicle.layout': 'quarter', 'vehicle.ct': -1.0},
     "parameter 'vehicle.ct' must not be negative, got -1.0"),
    ({'vehicle.layout': 'half_pitch', 'vehicle.l_f': 3.0}, 'l_f must lie strictly'),
    ({'vehicle.layout': 'quarter', 'sprung_offsets': [0.0] * 12},
     "'sprung_offsets' must be a list of 3 numbers"),
    ({'vehicle.layout': 'quarter', 'scenario': 'actuator_pulse'},
     'does not fit vehicle.layout quarter'),
    ({'sensors.displacement': 1}, "'sensors.displacement' must be true or false"),
])
def test_bad_layout_parameters_name_the_parameter(values, words):
    with pytest.raises((ParameterError, ScenarioError)) as info:
        config_from_parameters(values)
    assert words in str(info.value) and '\n' not in str(info.value)


def test_every_vehicle_field_is_a_parameter():
    names = {spec.name for spec in PARAMETERS}
    assert {f'vehicle.{name}' for name in FIELD_NAMES} <= names
    cfg = config_from_parameters({'vehicle.mass': 1400, 'vehicle.kt_front': 180000.0})
    assert cfg.vehicle.mass == 1400.0 and isinstance(cfg.vehicle.mass, float)
    assert cfg.vehicle.kt_front == 180000.0


def test_an_integer_is_accepted_for_a_float():
    cfg = config_from_parameters({'rate_hz': 500, 'real_time_factor': 0, 'duration': 2})
    assert cfg.rate_hz == 500.0 and cfg.real_time_factor == 0.0 and cfg.clock_published


@pytest.mark.parametrize('values, error, words', [
    ({'vehicle.mass': -1250.0}, ParameterError, 'mass'),
    ({'rate_hz': 0}, ParameterError, 'rate_hz'),
    ({'rate_hz': 'fast'}, ParameterError, 'rate_hz'),
    ({'real_time_factor': -1.0}, ParameterError, 'real_time_factor'),
    ({'wait_strategy': 'busy'}, ParameterError, 'wait_strategy'),
    ({'on_divergence': 'explode'}, ParameterError, 'on_divergence'),
    ({'actuator_timeout': 0.0}, ParameterError, 'actuator_timeout'),
    ({'noise.seed': -3}, ParameterError, 'noise.seed'),
    ({'noise.accel_std': -0.1}, ParameterError, 'noise.accel_std'),
    ({'imu_position': [0.0, 0.0]}, ParameterError, 'imu_position'),
    ({'duration': float('nan')}, ParameterError, 'duration'),
    ({'noise': 'yes'}, ParameterError, 'noise'),
    ({'rate_hx': 100.0}, ParameterError, 'rate_hx'),
    ({'scenario': 'no_such_test'}, ScenarioError, 'no_such_test'),
])
def test_invalid_values_name_the_parameter(values, error, words):
    with pytest.raises(error, match=words):
        config_from_parameters(values)


def test_unreadable_scenario_yaml(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('road: [unclosed\n')
    with pytest.raises(ScenarioError, match='bad.yaml'):
        config_from_parameters({'scenario': str(bad)})
    with pytest.raises(ScenarioError, match='missing.yaml'):
        config_from_parameters({'scenario': str(tmp_path / 'missing.yaml')})


def test_scenario_from_a_yaml_file(tmp_path):
    spec = tmp_path / 'test.yaml'
    spec.write_text('name: my_step\nspeed: 2.0\nduration: 1.0\n'
                    'road: {type: step, height: 0.01, start: 1.0}\n')
    cfg = config_from_parameters({'scenario': str(spec)})
    assert cfg.scenario.name == 'my_step' and cfg.scenario.speed == 2.0


def test_sensor_offsets_move_the_body_accelerometers_from_the_corners():
    offsets = [0.0] * 12
    offsets[3 * 2 + 2] = 0.25  # rl, 0.25 m above the corner point
    cfg = config_from_parameters({'sprung_offsets': offsets, 'imu_position': [0.1, 0, 0.2]})
    vehicle = VehicleParams()
    positions = cfg.layout.sprung_positions
    assert positions[2] == (vehicle.corner_x[2], vehicle.corner_y[2], 0.25)
    assert positions[0] == (vehicle.corner_x[0], vehicle.corner_y[0], 0.0)
    assert cfg.layout.imu_position == (0.1, 0.0, 0.2)


def test_noise_off_and_seeded():
    assert config_from_parameters({'noise': False}).noise is None
    cfg = config_from_parameters({'noise.seed': 7, 'noise.accel_std': 0.1})
    assert cfg.noise.seed == 7 and cfg.noise.accel_std == 0.1


def test_defaults_mapping_matches_the_table():
    assert defaults() == {spec.name: spec.default for spec in PARAMETERS}


def test_sensor_group_rates_must_divide_the_step_rate():
    cfg = config_from_parameters({'rate_hz': 1000, 'imu_rate_hz': 200.0,
                                  'unsprung_rate_hz': 500})
    assert (cfg.every('imu'), cfg.every('sprung'), cfg.every('unsprung')) == (5, 1, 2)
    assert cfg.imu_rate_hz == 200.0 and cfg.sprung_rate_hz == 1000.0
    for name, value in (('imu_rate_hz', 300.0), ('sprung_rate_hz', 2000.0),
                        ('unsprung_rate_hz', -1.0)):
        with pytest.raises(ParameterError, match=name):
            config_from_parameters({name: value})


@pytest.mark.parametrize('value', [-1, 100, 1.5, True, 'high'])
def test_realtime_priority_is_an_integer_from_0_to_99(value):
    with pytest.raises(ParameterError, match='realtime_priority'):
        config_from_parameters({'realtime_priority': value})
    assert config_from_parameters({'realtime_priority': 50}).realtime_priority == 50


def test_every_range_is_enforced_at_its_bounds():
    from ride7dof_ros.ros.config import PARAMETERS

    ranged = [spec for spec in PARAMETERS if spec.range is not None]
    assert {spec.kind for spec in ranged} == {'double', 'integer'}
    for spec in ranged:
        low, high = spec.range
        step = 1 if spec.kind == 'integer' else 1e-9 * max(1.0, abs(low))
        with pytest.raises(ParameterError, match=spec.name.replace('.', r'\.')):
            config_from_parameters({spec.name: low - step})
        if high != float('inf'):
            with pytest.raises(ParameterError, match=spec.name.replace('.', r'\.')):
                config_from_parameters({spec.name: high + step})
    with pytest.raises(ParameterError, match="'vehicle.mass' must not be negative"):
        config_from_parameters({'vehicle.mass': -1.0})
    with pytest.raises(ParameterError, match="'imu_rate_hz' must be from 0 to 100000"):
        config_from_parameters({'imu_rate_hz': 200_000.0})
