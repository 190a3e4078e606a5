# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""Waiting helpers shared by the tests that drive the node over DDS."""

from __future__ import annotations

import time
from collections.abc import Callable


def until_quiet(count: Callable[[], int], quiet: float, timeout: float) -> bool:
    """
    Wait until ``count()`` has not changed for ``quiet`` s; return False after ``timeout`` s.

    Once the node has exited, this is how a test knows its executor has collected every message
    the node sent: on a loaded machine the executor may be seconds behind.
    """
    end = time.monotonic() + timeout
    last, since = -1, time.monotonic()
    while time.monotonic() < end:
        now, current = time.monotonic(), count()
        if current != last:
            last, since = current, now
        elif now - since >= quiet:
            return True
        time.sleep(0.02)
    return False
