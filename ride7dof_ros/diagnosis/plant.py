# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The diagnosis plant: the model with effects of :mod:`ride7dof_ros.core.plant` on a recording.

The model, its effects and their implementation live in the model layer
(:class:`~ride7dof_ros.core.effects.PlantConfig`, :func:`ride7dof_ros.core.plant.simulate`),
the one ``ride7dof simulate --model`` and the node run too; this module adds what is specific to
replaying a recording: its inputs with missing samples filled (:func:`clean_inputs`), the
channels it predicts (:func:`output_channels`), the measured initial state of a free response,
and the predicted :class:`~ride7dof_ros.core.trace.Trace` (:func:`predict`). The model's names
are re-exported here for the diagnosis modules that use them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ride7dof_ros.core import plant as core_plant
from ride7dof_ros.core.effects import BUMP_REF, PlantConfig
from ride7dof_ros.core.layout import LAYOUTS
from ride7dof_ros.core.model import N_Q
from ride7dof_ros.core.plant import (
    CAM_POINTS,
    MAXWELL_MIN_STEPS,
    N_IN,
    actuator_forces,
    delay,
    envelope_road,
    is_maxwell,
    lowpass,
)
from ride7dof_ros.core.sensors import (
    SensorLayout,
    channel_kind,
    default_channels,
    full_coordinates,
    layout_channels,
)
from ride7dof_ros.core.simulation import measured_initial_state
from ride7dof_ros.core.trace import Trace
from ride7dof_ros.core.vehicle import VehicleParams
from ride7dof_ros.errors import DiagnosisError, ParameterError


def clean_inputs(trace: Trace) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return the trace's road, forces and speed with NaN samples filled (interpolated/0)."""
    def fill(values: np.ndarray, default: float) -> np.ndarray:
        values = np.array(values, dtype=float)
        flat = values.reshape(len(values), -1)
        idx = np.arange(len(values))
        for j in range(flat.shape[1]):
            good = np.isfinite(flat[:, j])
            if not good.any():
                flat[:, j] = default
            elif not good.all():
                flat[:, j] = np.interp(idx, idx[good], flat[good, j])
        return flat.reshape(values.shape)
    return fill(trace.road, 0.0), fill(trace.forces, 0.0), fill(trace.speed, 0.0)


def output_channels(trace: Trace) -> tuple[str, ...]:
    """
    Return the channels the plant predicts for a trace, in canonical order.

    The accelerometer and gyro channels of the trace's layout
    (:func:`~ride7dof_ros.core.sensors.default_channels`) and every displacement channel the
    trace holds.
    """
    known = layout_channels(trace.layout)
    default = default_channels(trace.layout)
    return tuple(c for c in known if c in default
                 or (c in trace.channels and channel_kind(c) == 'displacement'))


def _initial_state(trace: Trace, params: VehicleParams) -> np.ndarray | None:
    """
    Return the full car's initial coordinates (7) of a free response, else None.

    They depend on the measured positions and the corners' geometry only, not on the
    ratings a fit varies: remembered by those (:data:`_INITIAL`).
    """
    if trace.meta.get('initial_state') != 'measured':
        return None
    full = params.full_car()
    key = (params.layout, tuple(full.corner_x), tuple(full.corner_y),
           tuple(sorted((k, repr(v)) for k, v in trace.meta.items() if k.startswith('initial_'))))
    if key not in _INITIAL:
        try:
            x0 = measured_initial_state(trace, params)
        except ParameterError as err:
            raise DiagnosisError(f'cannot start the model from the measured state of the '
                                 f'trace at its first sample: {err}') from err
        if len(_INITIAL) >= 256:
            _INITIAL.clear()
        _INITIAL[key] = full_coordinates(params, x0)[0][:N_Q]
        _INITIAL[key].setflags(write=False)
    return _INITIAL[key]


#: Initial coordinates of free responses already computed, by positions and geometry.
_INITIAL: dict[tuple, np.ndarray] = {}


def simulate(trace: Trace, config: PlantConfig | None = None,
             layout: SensorLayout | None = None, return_states: bool = False,
             channels: Sequence[str] | None = None):
    """
    Return the sensor readings (N, C) of the model ``config`` on the inputs of ``trace``.

    The trace may be of any layout (``config.params`` must be of the same one): a reduced
    layout is simulated as the full car it is the exact restriction of
    (:meth:`~ride7dof_ros.core.vehicle.VehicleParams.full_car`), every full corner driven by
    its layout corner's road and force, and read at the layout's corners. Columns follow
    ``channels`` (by default :func:`output_channels`); displacement channels read from the
    first sample, plus ``config.drift`` times the time. The model starts at rest on the first
    road sample, or in the measured initial positions of a free response
    (``trace.meta['initial_state'] == 'measured'``). With ``return_states`` also return the
    full car's states (N, 14). :func:`ride7dof_ros.core.plant.simulate` runs the model.

    Raises
    ------
    DiagnosisError
        For a trace without a usable sample interval, a vehicle of another layout, or a
        channel the layout does not have.
    """
    config = config if config is not None else PlantConfig()
    layout = layout if layout is not None else SensorLayout()
    params = config.params
    if params.layout != trace.layout:
        raise DiagnosisError(f'the recording is of layout {trace.layout}, the nominal vehicle '
                             f'of layout {params.layout}: give the vehicle of the recording')
    names = output_channels(trace) if channels is None else tuple(channels)
    known = layout_channels(trace.layout)
    unknown = [c for c in names if c not in known]
    if unknown:
        raise DiagnosisError(f'layout {trace.layout} has no sensor channel '
                             f'{", ".join(map(repr, unknown))}')
    dt = trace.dt
    if not np.isfinite(dt) or dt <= 0.0:
        raise DiagnosisError(f'recording has no usable sample interval ({dt!r} s)')
    road, forces, speed = clean_inputs(trace)
    x0 = _initial_state(trace, params)
    return core_plant.simulate(config, dt, road, forces, speed, x0=x0, layout=layout,
                               channels=names, time=trace.time, return_states=return_states)


def predict(trace: Trace, config: PlantConfig | None = None,
            layout: SensorLayout | None = None) -> Trace:
    """Return the trace the model ``config`` predicts on the inputs of ``trace``."""
    names = output_channels(trace)
    out, states = simulate(trace, config, layout, return_states=True, channels=names)
    channels = {name: out[:, i] for i, name in enumerate(names)}
    if trace.layout != 'full':
        # The layout's own states: the full car's coordinates mean over each corner's members.
        sel = LAYOUTS[trace.layout].selection
        back = np.linalg.pinv(sel)
        states = np.hstack([states[:, :N_Q] @ back.T, states[:, N_Q:2 * N_Q] @ back.T])
    meta = dict(trace.meta)
    meta['predicted'] = True
    return Trace(time=trace.time, start_ns=trace.start_ns, channels=channels, road=trace.road,
                 speed=trace.speed, forces=trace.forces, states=states, meta=meta,
                 layout=trace.layout)


__all__ = ['BUMP_REF', 'CAM_POINTS', 'MAXWELL_MIN_STEPS', 'N_IN', 'PlantConfig',
           'actuator_forces', 'clean_inputs', 'delay', 'envelope_road', 'is_maxwell', 'lowpass',
           'output_channels', 'predict', 'simulate']
