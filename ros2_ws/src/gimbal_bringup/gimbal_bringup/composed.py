"""The loop's three nodes in one process and one executor:
``ros2 run gimbal_bringup gimbal_stack``.

``gimbal_sim``, ``gimbal_controller`` and ``los_stabilizer`` stay separate rclpy nodes, with their
own names, parameters (``ros2 param`` reaches each), topics and diagnostics; only the process
and the executor are shared. Messages between them still go through DDS, but inside one
participant (Fast DDS delivers intra-process, with no transport and no other process to
wake), and one executor thread serves every callback. Measured beside the separate processes
with ``scripts/bench_realtime.sh --composed`` (README, "Real time").

Parameters: ``--params-file`` entries apply by node name (the scenario and gain files are
written that way); a ``-p name:=value`` applies to every node that declares ``name``.
"""
from __future__ import annotations

from gimbal_control.controller_node import GimbalControllerNode
from gimbal_ros.runtime import spin_nodes
from gimbal_sim.sim_node import GimbalSimNode
from los_stabilizer.stabilizer_node import LosStabilizerNode


class ComposedSimNode(GimbalSimNode):
    """The simulator with ``realtime_stepping`` defaulting to ``executor`` (a ``-p`` still
    chooses): a stepping thread of its own would contend for the GIL with the executor thread
    that serves the controller and the stabilizer."""

    DEFAULT_REALTIME_STEPPING = 'executor'


def main(args=None) -> None:
    """Entry point of ``ros2 run gimbal_bringup gimbal_stack``: the three loop nodes in one
    process and one executor."""
    # The consumers first, so that the simulator's start gate finds them at once.
    spin_nodes((GimbalControllerNode, LosStabilizerNode, ComposedSimNode), args)


if __name__ == '__main__':
    main()
