# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The sample rates the simulators accept.

Its own module so that the emulator, which must not import the model it tests, checks rates
the same way the simulator does.
"""

from __future__ import annotations

import math

from ride7dof_ros.errors import ParameterError


def check_rate(rate_hz: float) -> float:
    """Return ``rate_hz`` as a float, or raise :class:`ParameterError` if it is not usable."""
    if isinstance(rate_hz, bool) or not isinstance(rate_hz, (int, float)) \
            or not math.isfinite(rate_hz) or not 1.0 <= rate_hz <= 100000.0:
        raise ParameterError(f'rate_hz must be a number from 1 to 100000 Hz, got {rate_hz!r}')
    return float(rate_hz)


__all__ = ['check_rate']
