# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Small rclpy pieces of the node: the polled callback group, input decoding, TF publishers.

:class:`PolledGroup` keeps the input subscriptions out of the executor (the loop takes their
messages itself), :func:`offer` validates one input message's bytes into its channel,
:func:`tf_publishers` creates ``/tf`` and ``/tf_static`` where ``tf2_msgs`` is installed and
:func:`status` builds one ``diagnostic_msgs/msg/DiagnosticStatus``.
"""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.callback_groups import CallbackGroup
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray

from ride7dof_ros.io.cdr import cdr_problem, plain_array
from ride7dof_ros.ros import frames
from ride7dof_ros.ros.inputs import InputChannel

NODE_NAME = 'ride7dof_sim'


class PolledGroup(CallbackGroup):
    """
    Callback group the executor never runs: the loop takes its subscriptions' messages itself.

    The executor leaves entities whose group cannot execute out of its wait set, so it neither
    wakes up for them nor competes with the loop for them. Taking directly costs ~1 us when
    nothing is queued and drains every queued message, where a pass of the executor costs
    ~150 us per message.
    """

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


def never_called(msg) -> None:  # pragma: no cover - the executor never runs polled entities
    pass


def tf_publishers(node: Node, qos: QoSProfile) -> tuple:
    """Return the ``/tf`` and ``/tf_static`` publishers where tf2_msgs is installed, or ()."""
    try:
        from tf2_msgs.msg import TFMessage
    except ImportError:  # no wheel of it here: the recorder writes /tf and /tf_static anyway
        return ()
    static = QoSProfile(depth=frames.TF_STATIC_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_LAST,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
    return (node.create_publisher(TFMessage, frames.TF, qos),
            node.create_publisher(TFMessage, frames.TF_STATIC, static))


def offer(channel: InputChannel, raw: bytes, now: int) -> str | None:
    """Validate one input message's bytes into ``channel``; return its warning, if any."""
    data = plain_array(raw)  # the usual command, without the type support
    if data is not None:
        return channel.offer(data, now)
    problem = cdr_problem(raw)  # before the type support, which would print on stderr
    if problem is None:
        try:
            data = deserialize_message(raw, Float64MultiArray).data
        except Exception as err:  # a foreign type on the topic: count it, go on
            problem = f'{type(err).__name__}: {err}'
        else:
            return channel.offer(data, now)
    return channel.reject('undecodable', now, f'{len(raw)} bytes that are not a '
                                              f'Float64MultiArray ({problem})')


def status(name: str, level: int, message: str, values: dict) -> DiagnosticStatus:
    """Return the status ``name`` of the node at ``level`` with its key-value pairs."""
    status = DiagnosticStatus(level=bytes([level]), name=f'{NODE_NAME}: {name}', message=message,
                              hardware_id=NODE_NAME)
    status.values = [KeyValue(key=key, value=f'{value:.6g}' if isinstance(value, float)
                              else str(value)) for key, value in values.items()]
    return status
