# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The DDS participant of the simulator's process: one that does not hear its own publications.

The node publishes the road and forces it applied on ``road/wheel_heights`` and
``actuator/forces``, the topics on which it also takes commands. Within one participant Fast DDS
delivers each of those messages to the node's own subscription inside ``publish``, synchronously:
on a 2-core VM that made the road's ``publish`` take 22-34 µs against 6-9 µs for a subscriber in
another process (docs/benchmarks.md), in a loop whose whole publication takes about 100 µs; and
the loop then took each of them from its queue only to drop it. Fast DDS's participant property
``fastdds.ignore_local_endpoints`` stops that match; the node still drops any applied-input
message it receives (another simulator's, say), so without the property it is only slower.

A Fast DDS profile is read from the file that ``FASTRTPS_DEFAULT_PROFILES_FILE`` names when the
first participant is created, so :func:`use_node_profile` must run before ``rclpy.init``. It
leaves a user's own profile in charge (the variable set, or ``DEFAULT_FASTRTPS_PROFILES.xml`` in
the working folder, which Fast DDS reads when the variable is not set), and another RMW alone.

Nothing here imports rclpy.
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping
from importlib import resources
from pathlib import Path

#: The environment variable from which Fast DDS 2 (ROS 2 Jazzy) reads its XML profiles.
PROFILES_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'
#: The file Fast DDS reads from the working folder when :data:`PROFILES_VARIABLE` is not set.
WORKING_FOLDER_PROFILES = 'DEFAULT_FASTRTPS_PROFILES.xml'
#: RMW implementations built on Fast DDS.
FASTDDS_RMWS = ('rmw_fastrtps_cpp', 'rmw_fastrtps_dynamic_cpp')


def node_profile() -> Path:
    """Return the path of the node's Fast DDS profile (installed with the package)."""
    return Path(str(resources.files(__package__) / 'fastdds_profile.xml'))


def use_node_profile(environ: MutableMapping[str, str] | None = None,
                     cwd: Path | None = None) -> str:
    """
    Point Fast DDS at the node's profile unless the user chose one; return what was done.

    Parameters
    ----------
    environ : mapping, optional
        The environment to read and change (:data:`os.environ` by default).
    cwd : Path, optional
        The working folder (the process's by default).

    Returns
    -------
    str
        One sentence for the log: the profile taken, or why not.
    """
    environ = os.environ if environ is None else environ
    cwd = Path.cwd() if cwd is None else cwd
    rmw = environ.get('RMW_IMPLEMENTATION') or FASTDDS_RMWS[0]
    if rmw not in FASTDDS_RMWS:
        return f'RMW {rmw}: its own applied inputs reach the node and are dropped by the loop'
    if environ.get(PROFILES_VARIABLE):
        return (f'Fast DDS profile {environ[PROFILES_VARIABLE]} ({PROFILES_VARIABLE}) is the '
                f"user's: the node's own applied inputs reach it and are dropped by the loop")
    if (cwd / WORKING_FOLDER_PROFILES).is_file():
        return (f"Fast DDS profile {cwd / WORKING_FOLDER_PROFILES} is the user's: the node's "
                f'own applied inputs reach it and are dropped by the loop')
    environ[PROFILES_VARIABLE] = str(node_profile())
    return (f'Fast DDS profile {environ[PROFILES_VARIABLE]}: the participant ignores its own '
            f'endpoints (the applied inputs it publishes do not come back to it)')


__all__ = ['PROFILES_VARIABLE', 'node_profile', 'use_node_profile']
