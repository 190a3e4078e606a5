# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The physical range of the model's states, from what accepted roads can produce.

A state outside it (or not finite) means the integration has diverged or the inputs are absurd:
the node reports it and resets or stops (``on_divergence``). Pure numpy: the node calls it, the
tests check it without ROS. Every layout (:mod:`ride7dof_ros.core.layout`) has its own checked
quantities (:func:`checked`): heave, the roll and pitch it has, each of its wheels.
"""

from __future__ import annotations

import math

import numpy as np

from ride7dof_ros.core.layout import LAYOUTS, get_layout
from ride7dof_ros.core.model import RideModel
from ride7dof_ros.core.vehicle import VehicleParams

#: Margins of the physical range beyond the most that roads in range can produce: heave and
#: wheel travel (m), roll and pitch (rad) (:func:`state_limits`).
MAX_TRAVEL = 1.0
MAX_ANGLE = 0.5

_ANGLES = {'phi': 'roll', 'theta': 'pitch'}


def checked(layout: str = 'full') -> tuple[str, ...]:
    """
    Return the quantities :func:`state_problem` checks for ``layout``, in the order of the limits.

    ``heave``, then ``roll`` and ``pitch`` where the layout has them, then ``wheel travel <c>``
    for each corner ``c``.
    """
    spec = get_layout(layout)
    return (('heave',) + tuple(_ANGLES[name] for name in spec.body[1:])
            + tuple(f'wheel travel {c}' for c in spec.corners))


#: The quantities :func:`state_problem` checks for the full car, in the order of
#: :func:`state_limits`.
CHECKED = checked('full')
_CHECKED = {name: checked(name) for name in LAYOUTS}


def road_gains(params: VehicleParams, dt: float = 1e-3) -> np.ndarray:
    """
    Return the most each :func:`checked` quantity can move per metre of road height.

    For a road whose heights stay within +-1 m, in any way over time, a quantity ``y`` of
    the linear model (heave minus the mean road height, roll, pitch, each wheel minus its road
    height) stays within +-(sum over the roads of ``|D| + integral of |h(t)| dt``), where
    ``h`` is its impulse response to that road and ``D`` its direct part (``-1/n`` for heave
    with ``n`` corners, -1 for a wheel's own road): the peak-to-peak (L1) gain, reached by a
    road that switches between its bounds with the sign of ``h``. With tire damping the road's
    rate acts too (``dx/dt = a x + b r + e dr/dt``); the positions are then those of ``x - e r``
    (``e`` moves only rates), whose input matrix is ``a e + b``. The integral is summed with the
    trapezoidal rule at step ``dt`` (s) until the response has decayed by 1e10.

    Returns
    -------
    ndarray, shape (n_checked,)
        Gains in m/m (heave, wheel travel) and rad/m (roll, pitch), in the order of
        :func:`checked` for the vehicle's layout.
    """
    model = RideModel(params)
    nb, nc = len(model.layout.body), len(model.corners)
    n = nb + nc
    c = np.zeros((n, model.n_x))
    d = np.zeros((n, nc))
    c[:nb, :nb] = np.eye(nb)
    d[0] = -1.0 / nc
    for i in range(nc):
        c[nb + i, nb + i], d[nb + i, i] = 1.0, -1.0
    phi = model.discretize(dt).phi
    # the response to a unit impulse of each road height
    x = model.b[:, :nc] + model.a @ model.e[:, :nc]
    total = 0.5 * np.abs(c @ x)
    scale = np.abs(x).max()
    for _ in range(int(600.0 / dt)):  # 10 minutes: far beyond any sane vehicle's decay
        x = phi @ x
        total += np.abs(c @ x)
        if np.abs(x).max() < 1e-10 * scale:
            break
    return np.abs(d).sum(axis=1) + total.sum(axis=1) * dt


def state_limits(params: VehicleParams, road_height: float) -> tuple[float, ...]:
    """
    Return the physical range of each :func:`checked` quantity for roads within +-road_height.

    The most that such roads can produce (:func:`road_gains`, 1 % above for the quadrature),
    plus :data:`MAX_TRAVEL` (heave and wheel travel, m) or :data:`MAX_ANGLE` (roll and pitch,
    rad): accepted road inputs never leave it, whatever their timing, while forces that would
    move the vehicle by more than these margins do. One limit per quantity of
    ``checked(params.layout)``.
    """
    names = _CHECKED[params.layout]
    margins = tuple(MAX_ANGLE if name in ('roll', 'pitch') else MAX_TRAVEL for name in names)
    return tuple(float(m + 1.01 * g * road_height)
                 for m, g in zip(margins, road_gains(params)))


def state_problem(x: np.ndarray, road: np.ndarray, limits: tuple[float, ...],
                  layout: str = 'full') -> str | None:
    """
    Return what is wrong with state ``x`` on road heights ``road``, or None if it is sane.

    ``limits`` are those of :func:`state_limits` for a vehicle of ``layout``; ``x`` and
    ``road`` have that layout's sizes.
    """
    v = x.tolist()  # plain floats: ~10x cheaper than numpy on 14 values
    r = road.tolist()
    if not all(map(math.isfinite, v)):
        return 'state is not finite'
    nc = len(r)
    nb = len(limits) - nc
    values = [v[0] - sum(r) / nc] + v[1:nb] + [v[nb + i] - r[i] for i in range(nc)]
    for i, (value, limit) in enumerate(zip(values, limits)):
        if abs(value) > limit:
            name = _CHECKED[layout][i]
            unit = 'rad' if name in ('roll', 'pitch') else 'm'
            where = ' from the mean road' if name == 'heave' else ''
            return f'{name} {value:.3g} {unit}{where} beyond +-{limit:.3g} {unit}'
    return None


__all__ = ['CHECKED', 'MAX_ANGLE', 'MAX_TRAVEL', 'checked', 'road_gains', 'state_limits',
           'state_problem']
