# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The node's run plan and divergence policy, without ROS.

:func:`plan_run` tabulates the scenario and builds what one run of the loop needs (the model's
stepper, its physical limits, the noise, the pacer, the publication periods) into a
:class:`RunPlan`; :func:`step_inputs` combines the scenario with the latest commands into the
road and forces of a step; :func:`divergence` checks the state against its physical range and
:func:`recover` applies ``on_divergence:=reset``. The node (:mod:`ride7dof_ros.ros.node`) wires
them to its topics and its log.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from ride7dof_ros.core.limits import state_limits, state_problem
from ride7dof_ros.core.simulation import Stepper
from ride7dof_ros.errors import ParameterError
from ride7dof_ros.ros.config import SENSOR_GROUPS, SimConfig
from ride7dof_ros.ros.pacing import Pacer

_EVERY_STEP = (1,) * len(SENSOR_GROUPS)
_ALL_DUE = (True,) * len(SENSOR_GROUPS)


@dataclasses.dataclass(eq=False)
class RunPlan:
    """
    The state of one run of the loop: what :func:`plan_run` sets up, and its counters.

    ``scn_road`` and ``scn_forces`` are the scenario's road heights (m) and forces (N) at every
    step, one column per corner; ``every`` the steps between two samples of each sensor group
    (:data:`~ride7dof_ros.ros.config.SENSOR_GROUPS`); ``step_ns`` the step (ns, a float, so
    that stamps ``start + k step_ns`` stay exact); ``k_end`` the last step (None: until
    stopped); ``angles`` the indices of roll and pitch in the state (None where the layout
    lacks them).
    """

    scn_road: np.ndarray
    scn_forces: np.ndarray
    stepper: Stepper
    pacer: Pacer
    noise: object
    k_end: int | None
    speed_every: int
    step_ns: float
    every: tuple[int, ...]
    diag_period_ns: int
    zero: np.ndarray
    angles: tuple[int | None, int | None]
    limits: tuple[float, ...] = ()
    start_ns: int = 0
    diag: object = None
    next_diag: int = 0
    k: int = 0
    forces_active: bool = False
    external_road: bool = False
    timeouts: int = 0

    def due(self, k: int) -> tuple[bool, ...]:
        """Return which sensor groups (:data:`SENSOR_GROUPS`) publish at step ``k``."""
        every = self.every
        if every == _EVERY_STEP:
            return _ALL_DUE
        return tuple(k % e == 0 for e in every)


def plan_run(cfg: SimConfig) -> RunPlan:
    """Tabulate the scenario; build the model, its limits, the noise and the pacer."""
    params = cfg.vehicle
    n_scn = int(round(cfg.scenario.duration * cfg.rate_hz)) + 1
    t_scn = np.arange(n_scn) / cfg.rate_hz
    scn_road = np.atleast_2d(cfg.scenario.wheel_heights(t_scn, params.wheelbase, params.layout))
    # The scenario's own road may be higher than external ones may be.
    limits = state_limits(params, max(cfg.max_road_height, float(np.abs(scn_road).max())))
    stepper = Stepper(params, cfg.rate_hz, cfg.layout, scn_road[0])
    body = params.layout_spec.body
    zero = np.zeros(len(params.corners))
    zero.flags.writeable = False
    return RunPlan(
        scn_road=scn_road,
        scn_forces=np.atleast_2d(cfg.scenario.forces(t_scn, params.layout)),
        stepper=stepper,
        pacer=Pacer(cfg.rate_hz, cfg.real_time_factor, cfg.wait_strategy, cfg.spin_margin,
                    cfg.max_lag),
        noise=cfg.noise.generator(stepper.channels) if cfg.noise is not None else None,
        k_end=int(round(cfg.duration * cfg.rate_hz)) if cfg.duration > 0 else None,
        speed_every=max(1, int(round(cfg.speed_period * cfg.rate_hz))),
        step_ns=1e9 / cfg.rate_hz,
        every=tuple(cfg.every(group) for group in SENSOR_GROUPS),
        diag_period_ns=int(cfg.diagnostics_period * 1e9),
        zero=zero,
        angles=(body.index('phi') if 'phi' in body else None,
                body.index('theta') if 'theta' in body else None),
        limits=limits)


def step_inputs(run: RunPlan, k: int, ext_road: np.ndarray | None,
                command: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the road reached at step ``k + 1`` and the forces held over step ``k``.

    An external road (``ext_road``, the latest valid ``road/wheel_heights``) replaces the
    scenario's from the first one on; an actuator command adds to the scenario's forces. The
    forces are set on the stepper.
    """
    if ext_road is not None:
        run.external_road = True
        road_next = ext_road
    else:
        road_next = run.scn_road[min(k + 1, len(run.scn_road) - 1)]
    forces = run.scn_forces[k] if k < len(run.scn_forces) else run.zero
    if command is not None:
        forces = forces + command
    run.forces_active = run.forces_active or bool(forces.any())
    run.stepper.set_forces(forces)
    return road_next, forces


def divergence(run: RunPlan, layout: str) -> str | None:
    """Return what is outside its physical range in the stepper's state, or None."""
    stepper = run.stepper
    return state_problem(stepper.x, stepper.road, run.limits, layout)


def recover(run: RunPlan) -> np.ndarray:
    """Put the model back at rest on the current road without forces (``reset``); return them."""
    run.stepper.reset()
    run.stepper.set_forces(run.zero)  # reset() leaves four forces, whatever the layout
    return run.zero


def check_record_path(path: Path) -> None:
    """Refuse a recording directory that exists or whose folder does not."""
    if path.exists():
        raise ParameterError(f'record_path {path} already exists; refusing to overwrite a '
                             f'recording')
    if not path.absolute().parent.is_dir():
        raise ParameterError(f'record_path {path}: folder {path.absolute().parent} does not '
                             f'exist')
