# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""Shared fixtures: an isolated ROS 2 environment per test process."""

from __future__ import annotations

import itertools
import os

import pytest

_COUNTER = itertools.count()


def _worker_index() -> int:
    worker = os.environ.get('PYTEST_XDIST_WORKER', 'gw0')
    return int(worker[2:]) if worker.startswith('gw') and worker[2:].isdigit() else 0


@pytest.fixture
def ros_env() -> dict[str, str]:
    """
    Return an environment for a child ROS 2 process that no other test can see.

    Each call gets its own ``ROS_DOMAIN_ID`` (by xdist worker and a counter, from
    ``RIDE7DOF_TEST_DOMAIN_BASE``, 10 by default, so that two test runs on one machine can be
    kept apart) and discovery is limited to this machine. The environment is a copy of this
    process's, so it keeps the ``LD_LIBRARY_PATH`` the ROS wheels set up together with their
    bootstrap flag.
    """
    base = int(os.environ.get('RIDE7DOF_TEST_DOMAIN_BASE', '10'))
    domain = base + (_worker_index() * 20 + next(_COUNTER) % 20) % 40  # 40 per run
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['PYTHONUNBUFFERED'] = '1'
    return env
