# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The four layouts of the ride model: which coordinates and corners a vehicle has.

Every layout is the full 7-DOF car restricted to a subspace of its coordinates (INTERFACE.md
"Layouts"). A reduced corner stands for the full car's corners it replaces (``members``): the
half-pitch car's front wheel for both front wheels, the quarter car's wheel for all four. With
the corner selection ``P`` (4 x n_c, ``P[i, j] = 1`` when full corner ``i`` is a member of
layout corner ``j``) the full coordinates of a reduced state are ``q_full = S q`` with ``S =
blockdiag(S_b, P)`` and ``S_b`` selecting the kept body coordinates (heave, roll, pitch). The
reduced equations are the full ones projected on that subspace (:mod:`ride7dof_ros.core.model`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ride7dof_ros.errors import ParameterError

#: The full car's corners, in corner order.
FULL_CORNERS = ('fl', 'fr', 'rl', 'rr')
#: The full car's body coordinates.
BODY_COORDINATES = ('z_b', 'phi', 'theta')


@dataclasses.dataclass(frozen=True)
class Layout:
    """
    One layout of the ride model.

    Attributes
    ----------
    name : str
        ``full``, ``half_pitch``, ``half_roll`` or ``quarter``.
    body : tuple of str
        Body coordinates kept, a subset of :data:`BODY_COORDINATES` in that order.
    corners : tuple of str
        Corner names, in corner order.
    members : tuple of tuple of str
        For each corner, the full car's corners it stands for.
    parameters : tuple of str
        Vehicle parameter names this layout uses (INTERFACE.md), besides ``gravity``.
    """

    name: str
    body: tuple[str, ...]
    corners: tuple[str, ...]
    members: tuple[tuple[str, ...], ...]
    parameters: tuple[str, ...]

    @property
    def n_corners(self) -> int:
        """Number of corners (wheels)."""
        return len(self.corners)

    @property
    def copies(self) -> int:
        """How many copies of this layout make the full car (1, 2 or 4)."""
        return len(FULL_CORNERS) // self.n_corners

    @property
    def coordinates(self) -> tuple[str, ...]:
        """Names of the generalised coordinates, in state order."""
        return self.body + tuple(f'z_u_{c}' for c in self.corners)

    @property
    def states(self) -> tuple[str, ...]:
        """Names of the states: coordinates, then their rates."""
        return self.coordinates + tuple(f'd{name}' for name in self.coordinates)

    @property
    def inputs(self) -> tuple[str, ...]:
        """Names of the inputs: road heights under the tires, then actuator forces."""
        return (tuple(f'z_r_{c}' for c in self.corners)
                + tuple(f'u_{c}' for c in self.corners))

    @property
    def corner_selection(self) -> np.ndarray:
        """``P``, shape (4, n_c): full corner ``i`` follows layout corner ``j`` when 1."""
        out = np.zeros((len(FULL_CORNERS), self.n_corners))
        for j, members in enumerate(self.members):
            for corner in members:
                out[FULL_CORNERS.index(corner), j] = 1.0
        return out

    @property
    def body_selection(self) -> np.ndarray:
        """``S_b``, shape (3, n_b): the full body coordinates of the kept ones."""
        out = np.zeros((len(BODY_COORDINATES), len(self.body)))
        for j, name in enumerate(self.body):
            out[BODY_COORDINATES.index(name), j] = 1.0
        return out

    @property
    def selection(self) -> np.ndarray:
        """``S = blockdiag(S_b, P)``, shape (7, n_q): ``q_full = S q``."""
        sb, p = self.body_selection, self.corner_selection
        out = np.zeros((sb.shape[0] + p.shape[0], sb.shape[1] + p.shape[1]))
        out[:sb.shape[0], :sb.shape[1]] = sb
        out[sb.shape[0]:, sb.shape[1]:] = p
        return out

    @property
    def representatives(self) -> tuple[int, ...]:
        """Index in :data:`FULL_CORNERS` of each corner's first member."""
        return tuple(FULL_CORNERS.index(members[0]) for members in self.members)


_AXLE = ('mu', 'ks', 'cs', 'kt', 'ct')

#: The layouts by name.
LAYOUTS = {
    'full': Layout('full', BODY_COORDINATES, FULL_CORNERS,
                   tuple((c,) for c in FULL_CORNERS),
                   ('mass', 'ixx', 'iyy', 'l_f', 'track', 'wheelbase')
                   + tuple(f'{p}_{a}' for p in _AXLE for a in ('front', 'rear')) + _AXLE),
    'half_pitch': Layout('half_pitch', ('z_b', 'theta'), ('f', 'r'),
                         (('fl', 'fr'), ('rl', 'rr')),
                         ('mass', 'iyy', 'l_f', 'wheelbase')
                         + tuple(f'{p}_{a}' for p in _AXLE for a in ('front', 'rear')) + _AXLE),
    'half_roll': Layout('half_roll', ('z_b', 'phi'), ('l', 'r'),
                        (('fl', 'rl'), ('fr', 'rr')), ('mass', 'ixx', 'track') + _AXLE),
    'quarter': Layout('quarter', ('z_b',), ('q',), (FULL_CORNERS,), ('mass',) + _AXLE),
}

#: Layout names, in the order of INTERFACE.md.
LAYOUT_NAMES = tuple(LAYOUTS)


def get_layout(name: str) -> Layout:
    """Return the layout called ``name``; raise :class:`ParameterError` naming it if unknown."""
    try:
        return LAYOUTS[name]
    except (KeyError, TypeError) as err:
        raise ParameterError(f'unknown vehicle layout {name!r}; known: '
                             f'{", ".join(LAYOUT_NAMES)}') from err
