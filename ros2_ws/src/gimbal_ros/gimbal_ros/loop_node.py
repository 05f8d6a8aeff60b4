"""Base of the 1 kHz loop nodes (``gimbal_controller``, ``los_stabilizer``).

Both nodes take ``/gimbal/joint_states`` and ``/gimbal/base_imu`` at the loop rate, declare
their parameters from a schema and raise their scheduling priority when they run on the wall
clock. :class:`LoopNode` does those first steps once, for both.
"""
from __future__ import annotations

from rclpy.node import Node

from gimbal_ros.cdr import StreamDecoder, decode_imu, decode_joint_state
from gimbal_ros.messages import Throttle
from gimbal_ros.parameters import declare_all
from gimbal_ros.runtime import apply_realtime_priority
from gimbal_ros.schema import Schema


class LoopNode(Node):
    """A node of the closed loop: its logger throttle, stream decoders and parameters.

    Parameters
    ----------
    node_name : str
        The node's name.
    schema : Schema
        The node's parameters; it must hold ``realtime_priority``.
    **kwargs
        Passed to :class:`rclpy.node.Node`.

    Attributes
    ----------
    throttle : Throttle
        Logs a repeated warning at most once a second (wall time).
    decode_state, decode_imu : StreamDecoder
        One decoder per 1 kHz stream (its messages are alike, see
        :class:`gimbal_ros.cdr.StreamDecoder`): ``sensor_msgs/JointState`` and
        ``sensor_msgs/Imu``.
    values : dict
        The parameters of ``schema`` as declared (overrides applied).

    Notes
    -----
    ``realtime_priority`` is applied on the wall clock only
    (:func:`gimbal_ros.runtime.apply_realtime_priority`): on sim time the node logs that it
    ignores it.
    """

    def __init__(self, node_name: str, schema: Schema, **kwargs):
        super().__init__(node_name, **kwargs)
        self.throttle = Throttle(self.get_logger())
        self.decode_state = StreamDecoder(decode_joint_state)
        self.decode_imu = StreamDecoder(decode_imu)
        self.values = declare_all(self, schema)
        apply_realtime_priority(self, self.values['realtime_priority'],
                                realtime=not self.get_parameter('use_sim_time').value)
