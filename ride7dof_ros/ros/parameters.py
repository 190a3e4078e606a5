# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The node's ROS parameters: declared once, typed, read-only, with their ranges.

:func:`declare_parameters` declares every :data:`~ride7dof_ros.ros.config.PARAMETERS` entry on
a node and returns the values, which :func:`~ride7dof_ros.ros.config.config_from_parameters`
turns into a :class:`~ride7dof_ros.ros.config.SimConfig`; :func:`refuse_changes` is the
callback that keeps them from changing while the node runs.
"""

from __future__ import annotations

import array

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from ride7dof_ros.errors import ParameterError, Ride7dofError
from ride7dof_ros.ros.config import PARAMETER_NAMES, PARAMETERS, defaults, layout_defaults

#: ROS parameter types of :attr:`~ride7dof_ros.ros.config.ParamSpec.kind`.
KINDS = {'bool': Parameter.Type.BOOL, 'integer': Parameter.Type.INTEGER,
         'double': Parameter.Type.DOUBLE, 'string': Parameter.Type.STRING,
         'double_array': Parameter.Type.DOUBLE_ARRAY}


def _value(value):
    return tuple(value) if isinstance(value, (list, tuple, array.array)) else value


def _as_declared(given: Parameter | None, kind: Parameter.Type) -> Parameter | None:
    """Return an override with integers turned into the doubles ``kind`` takes."""
    if given is None:
        return None
    if kind == Parameter.Type.DOUBLE and given.type_ == Parameter.Type.INTEGER:
        return Parameter(given.name, value=float(given.value))
    if kind == Parameter.Type.DOUBLE_ARRAY and given.type_ == Parameter.Type.INTEGER_ARRAY:
        return Parameter(given.name, value=[float(v) for v in given.value])
    return given


def descriptor(spec, kind: Parameter.Type) -> ParameterDescriptor:
    """Return the read-only descriptor of ``spec``, with its range."""
    out = ParameterDescriptor(description=spec.description, read_only=True, type=kind.value)
    if spec.range is not None:
        low, high = spec.range
        if spec.kind == 'integer':
            out.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
        else:
            out.floating_point_range = [FloatingPointRange(
                from_value=float(low), to_value=float(high), step=0.0)]
    return out


def declare_parameters(node: Node) -> dict:
    """
    Declare every parameter on ``node`` (read-only, typed, with its range); return the values.

    Each parameter has the type of its default (:attr:`ParamSpec.kind`) and, for a number with
    a :attr:`ParamSpec.range`, that range in its descriptor, so ``ros2 param describe`` shows
    what the node accepts; a value of another type or out of range is refused with a
    :class:`~ride7dof_ros.errors.ParameterError` naming it (an integer for a double is taken as
    the double).

    ``vehicle.layout`` comes first: the other parameters are declared with that layout's
    defaults (:func:`~ride7dof_ros.ros.config.layout_defaults`), so ``ros2 param get`` shows the
    values the node uses; a ``vehicle.*`` parameter the layout does not take is declared unset
    (None), and :func:`~ride7dof_ros.ros.config.config_from_parameters` refuses it when it was
    given.
    """
    # An integer given for a double (``-p rate_hz:=500``) is taken as that double: rclpy keeps
    # the overrides of a node in this attribute until they are declared.
    overrides = getattr(node, '_parameter_overrides', {})
    specs = {spec.name: spec for spec in PARAMETERS}

    def declare(name: str, default) -> object:
        spec = specs[name]
        kind = KINDS[spec.kind]
        given = _as_declared(overrides.get(name), kind)
        if given is not None:
            overrides[name] = given
        try:
            param = node.declare_parameter(name, kind if default is None else default,
                                           descriptor(spec, kind))
        except InvalidParameterTypeException as err:
            raise ParameterError(f'parameter {name!r} must be of type {spec.kind}, got '
                                 f'{_value(given.value)!r}') from err
        except InvalidParameterValueException as err:
            low, high = spec.range if spec.range is not None else (None, None)
            raise ParameterError(f'parameter {name!r} must be from {low:g} to {high:g}, got '
                                 f'{_value(given.value)!r}') from err
        return _value(param.value)

    layout = declare('vehicle.layout', specs['vehicle.layout'].default)
    try:
        declared = layout_defaults(layout)
    except Ride7dofError:  # config_from_parameters names the bad layout
        declared = defaults()
    return {name: layout if name == 'vehicle.layout' else declare(name, declared[name])
            for name in PARAMETER_NAMES}


def refuse_changes(node_name: str):
    """Return the set-parameters callback that refuses a change of any node parameter."""
    def on_set_parameters(params) -> SetParametersResult:
        for param in params:
            if param.name in PARAMETER_NAMES:
                return SetParametersResult(
                    successful=False,
                    reason=f'parameter {param.name!r} is read once at start-up and cannot '
                           f'change while {node_name} runs; restart it with '
                           f'-p {param.name}:=VALUE')
        return SetParametersResult(successful=True)
    return on_set_parameters
