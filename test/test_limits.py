# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The physical range of the states: accepted roads never leave it, absurd forces do.

The range comes from the model's peak-to-peak gain (:func:`ride7dof_ros.core.limits.road_gains`);
the roads here are square waves and the worst-case roads built from the impulse responses that
:func:`~ride7dof_ros.core.simulation.propagate` gives, independently of how the gain is summed.
"""

from __future__ import annotations

import numpy as np
import pytest

from ride7dof_ros.core.limits import checked, state_limits, state_problem
from ride7dof_ros.core.simulation import propagate
from ride7dof_ros.core.vehicle import VehicleParams

#: Limits as the node had them before they took the road range into account.
LIMITS = (1.0, 0.5, 0.5, 1.0, 1.0, 1.0, 1.0)


def test_state_problem():
    x = np.zeros(14)
    road = np.zeros(4)
    assert state_problem(x, road, LIMITS) is None
    assert 'finite' in state_problem(np.full(14, np.nan), road, LIMITS)
    big = x.copy()
    big[0] = 1.5
    assert 'heave 1.5 m from the mean road' in state_problem(big, road, LIMITS)
    assert state_problem(big, np.full(4, 1.0), LIMITS) is None  # on a raised road it is fine
    tilted = x.copy()
    tilted[2] = 0.6
    assert 'pitch' in state_problem(tilted, road, LIMITS)
    low = x.copy()
    low[5] = -1.2
    assert 'wheel travel rl -1.2 m' in state_problem(low, road, LIMITS)
    assert state_problem(low, np.array([0.0, 0.0, -0.5, 0.0]), LIMITS) is None


def _checked(states: np.ndarray, road: np.ndarray) -> np.ndarray:
    """Heave from the mean road, roll, pitch, wheels from their roads, at every sample."""
    return np.column_stack([states[:, 0] - road.mean(axis=1), states[:, 1], states[:, 2],
                            states[:, 3:7] - road])


def _assert_in_range(states: np.ndarray, road: np.ndarray, limits) -> np.ndarray:
    ratio = np.abs(_checked(states, road)) / np.array(limits)
    worst = int(np.argmax(ratio.max(axis=1)))
    assert state_problem(states[worst], road[worst], limits) is None
    assert ratio.max() <= 1.0
    return np.abs(_checked(states, road)).max(axis=0)


PATTERNS = {'heave': (1, 1, 1, 1), 'roll': (1, -1, 1, -1), 'pitch': (1, 1, -1, -1),
            'warp': (1, -1, -1, 1), 'one corner': (1, 0, 0, 0)}


@pytest.mark.parametrize('height', [1.0, 0.1])
def test_roads_within_max_road_height_never_leave_the_physical_range(height):
    params = VehicleParams()
    limits = state_limits(params, height)
    n, dt = 8000, 1e-3
    k = np.arange(n)
    # Square waves of +-height from a sign change every step (the case that once tripped the
    # check: 0.5 m to -0.5 m and back) to 4 s periods, through the body and wheel resonances.
    for half in (1, 2, 5, 10, 25, 35, 50, 100, 250, 350, 500, 1000, 2000):
        wave = height * np.where((k // half) % 2 == 0, 1.0, -1.0)
        for signs in PATTERNS.values():
            road = np.outer(wave, signs)
            _assert_in_range(propagate(params, dt, road, np.zeros((n, 4))), road, limits)
    # The worst roads: each height switching between its bounds with the sign of the response
    # of the quantity to it, read backwards, drive that quantity close to its limit, not beyond.
    impulse = np.zeros((n, 4, 7))
    for j in range(4):
        road = np.zeros((n, 4))
        road[0, j] = 1.0
        impulse[:, j] = _checked(propagate(params, dt, road, np.zeros((n, 4)), np.zeros(14)),
                                 road)
    margins = np.array([1.0, 0.5, 0.5, 1.0, 1.0, 1.0, 1.0])
    for q in range(7):
        road = height * np.where(impulse[::-1, :, q] >= 0.0, 1.0, -1.0)
        peak = _assert_in_range(propagate(params, dt, road, np.zeros((n, 4))), road, limits)
        assert peak[q] > 0.97 * (limits[q] - margins[q]), (q, peak[q], limits[q])


@pytest.mark.parametrize('force, height', [(9.9e4, 0.1), (1e6, 1.0)])
def test_an_absurd_force_leaves_the_physical_range(force, height):
    params = VehicleParams()
    limits = state_limits(params, height)
    n = 3000
    forces = np.tile([force, 0.0, 0.0, 0.0], (n, 1))
    states = propagate(params, 1e-3, np.zeros((n, 4)), forces, np.zeros(14))
    problems = [state_problem(x, np.zeros(4), limits) for x in states]
    assert any(problems), np.abs(_checked(states, np.zeros((n, 4)))).max(axis=0)


def _layout_checked(params: VehicleParams, states: np.ndarray, road: np.ndarray) -> np.ndarray:
    """Heave from the mean road, the body angles, each wheel from its road, for any layout."""
    nb = len(params.layout_spec.body)
    return np.column_stack([states[:, 0] - road.mean(axis=1), states[:, 1:nb],
                            states[:, nb:nb + road.shape[1]] - road])


LAYOUT_VEHICLES = {
    'half_pitch': VehicleParams.nominal('half_pitch'),
    'half_roll': VehicleParams.nominal('half_roll').with_changes(ct=300.0),
    'quarter': VehicleParams.nominal('quarter'),
    # the lab rig (config/rig_quarter.yaml): light, with tire damping
    'rig': VehicleParams.from_mapping({'layout': 'quarter', 'mass': 2.45, 'mu': 1.0,
                                       'ks': 900.0, 'cs': 7.5, 'kt': 1250.0, 'ct': 5.0}),
}


@pytest.mark.parametrize('name', list(LAYOUT_VEHICLES))
def test_every_layout_has_its_own_range_that_accepted_roads_never_leave(name):
    params = LAYOUT_VEHICLES[name]
    spec = params.layout_spec
    nc = spec.n_corners
    height = 0.1
    limits = state_limits(params, height)
    assert checked(params.layout)[0] == 'heave' and len(limits) == len(spec.body) + nc
    assert [c.split()[-1] for c in checked(params.layout)[len(spec.body):]] == list(spec.corners)
    n, dt = 8000, 1e-3
    zeros = np.zeros((n, nc))
    # The worst road of each quantity (as above) reaches close to its limit, never beyond. Each
    # sample's response is that to a triangle (the road linear between samples) inside the
    # run: with tire damping its rising edge acts too, so it is taken one sample in.
    impulse = np.zeros((n, nc, len(limits)))
    for j in range(nc):
        road = np.zeros((n + 1, nc))
        road[1, j] = 1.0
        states = propagate(params, dt, road, np.zeros((n + 1, nc)),
                           np.zeros(2 * (len(spec.body) + nc)))
        impulse[:, j] = _layout_checked(params, states, road)[1:]
    margins = np.array([0.5 if q in ('roll', 'pitch') else 1.0 for q in checked(params.layout)])
    for q in range(len(limits)):
        road = height * np.where(impulse[::-1, :, q] >= 0.0, 1.0, -1.0)
        states = propagate(params, dt, road, zeros)
        values = np.abs(_layout_checked(params, states, road))
        worst = int(np.argmax((values / limits).max(axis=1)))
        assert state_problem(states[worst], road[worst], limits, params.layout) is None
        assert values.max(axis=0)[q] > 0.97 * (limits[q] - margins[q]), (q, values.max(axis=0))
        assert np.all(values <= limits)
    # a force far beyond what the body can carry leaves it, and the message names the corner
    forces = np.tile(np.full(nc, 1e4 * params.mass), (n // 4, 1))
    states = propagate(params, dt, np.zeros((n // 4, nc)), forces)
    problems = [state_problem(x, np.zeros(nc), limits, params.layout) for x in states]
    assert any(problems)
    big = np.zeros(2 * (len(spec.body) + nc))
    big[len(spec.body)] = -limits[-nc] - 0.1
    assert f'wheel travel {spec.corners[0]} ' in state_problem(big, np.zeros(nc), limits,
                                                               params.layout)
