"""
The physical range of the model's states, from what accepted roads can produce.

A state outside it (or not finite) means the integration has diverged or the inputs are absurd:
the node reports it and resets or stops (``on_divergence``). Pure numpy: the node calls it, the
tests check it without ROS.
"""

from __future__ import annotations

import math

import numpy as np

from ride7dof_ros.core.model import RideModel
from ride7dof_ros.core.vehicle import CORNERS, VehicleParams

#: Margins of the physical range beyond the most that roads in range can produce: heave and
#: wheel travel (m), roll and pitch (rad) (:func:`state_limits`).
MAX_TRAVEL = 1.0
MAX_ANGLE = 0.5
#: The quantities :func:`state_problem` checks, in the order of :func:`state_limits`.
CHECKED = ('heave', 'roll', 'pitch') + tuple(f'wheel travel {c}' for c in CORNERS)


def road_gains(params: VehicleParams, dt: float = 1e-3) -> np.ndarray:
    """
    Return the most each :data:`CHECKED` quantity can move per metre of road height.

    For a road whose four heights stay within +-1 m, in any way over time, a quantity ``y`` of
    the linear model (heave minus the mean road height, roll, pitch, each wheel minus its road
    height) stays within +-(sum over the four roads of ``|D| + integral of |h(t)| dt``), where
    ``h`` is its impulse response to that road and ``D`` its direct part (-1/4 for heave, -1
    for a wheel's own road): the peak-to-peak (L1) gain, reached by a road that switches
    between its bounds with the sign of ``h``. The integral is summed with the trapezoidal rule
    at step ``dt`` (s) until the response has decayed by 1e10.

    Returns
    -------
    ndarray, shape (7,)
        Gains in m/m (heave, wheel travel) and rad/m (roll, pitch), in the order of
        :data:`CHECKED`.
    """
    model = RideModel(params)
    c = np.zeros((len(CHECKED), model.a.shape[0]))
    d = np.zeros((len(CHECKED), 4))
    c[0, 0], d[0] = 1.0, -0.25
    c[1, 1] = c[2, 2] = 1.0
    for i in range(4):
        c[3 + i, 3 + i], d[3 + i, i] = 1.0, -1.0
    phi = model.discretize(dt).phi
    x = model.b[:, :4].copy()  # the response to a unit impulse of each road height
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
    Return the physical range of each :data:`CHECKED` quantity for roads within +-road_height.

    The most that such roads can produce (:func:`road_gains`, 1 % above for the quadrature),
    plus :data:`MAX_TRAVEL` (heave and wheel travel, m) or :data:`MAX_ANGLE` (roll and pitch,
    rad): accepted road inputs never leave it, whatever their timing, while forces that would
    move the vehicle by more than these margins do.
    """
    margins = (MAX_TRAVEL, MAX_ANGLE, MAX_ANGLE) + (MAX_TRAVEL,) * 4
    return tuple(float(m + 1.01 * g * road_height)
                 for m, g in zip(margins, road_gains(params)))


def state_problem(x: np.ndarray, road: np.ndarray, limits: tuple[float, ...]) -> str | None:
    """
    Return what is wrong with state ``x`` on road heights ``road``, or None if it is sane.

    ``limits`` are those of :func:`state_limits`.
    """
    v = x.tolist()  # plain floats: ~10x cheaper than numpy on 14 values
    r = road.tolist()
    if not all(map(math.isfinite, v)):
        return 'state is not finite'
    values = (v[0] - sum(r) / 4.0, v[1], v[2]) + tuple(v[3 + i] - r[i] for i in range(4))
    for name, value, limit in zip(CHECKED, values, limits):
        if abs(value) > limit:
            unit = 'rad' if name in ('roll', 'pitch') else 'm'
            where = ' from the mean road' if name == 'heave' else ''
            return f'{name} {value:.3g} {unit}{where} beyond +-{limit:.3g} {unit}'
    return None


__all__ = ['CHECKED', 'MAX_ANGLE', 'MAX_TRAVEL', 'road_gains', 'state_limits', 'state_problem']
