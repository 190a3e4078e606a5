"""
The physical range of the states: accepted roads never leave it, absurd forces do.

The range comes from the model's peak-to-peak gain (:func:`ride7dof_ros.core.limits.road_gains`);
the roads here are square waves and the worst-case roads built from the impulse responses that
:func:`~ride7dof_ros.core.simulation.propagate` gives, independently of how the gain is summed.
"""

from __future__ import annotations

import numpy as np
import pytest

from ride7dof_ros.core.limits import state_limits, state_problem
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
