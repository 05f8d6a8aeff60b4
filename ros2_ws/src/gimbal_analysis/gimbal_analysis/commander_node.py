"""Scenario commander: ``ros2 run gimbal_analysis scenario_commander``.

Publishes the timed commands of a scenario on sim (or wall) time. Parameter ``commands`` is a
string array, one command per entry: ``"<t_s> <topic> <v1> <v2> ..."``, e.g.
``"0.5 /los/target 0.3 1.2"``; topics are ``/gimbal/joint_target`` and ``/los/target``
(``[az, el]``) and ``/gimbal/roi`` (``[x, y, z]`` in ``world``, m; a
``geometry_msgs/PointStamped``).

With ``lead_s`` > 0 each command goes out ``lead_s`` ahead of its time, carrying that time (the
ROI's ``header.stamp``; a target as ``[az, el, stamp_s]`` under the layout label
``field:azimuth,elevation,stamp_s``), for a stabilizer with ``command_timing`` ``at_stamp``: the
command then acts on the step of its time, not on the step it happened to be delivered on, and a
lockstep run is step-exact. With ``lead_s`` 0 (default) a command goes out at its time, stamped
with the clock's time, and acts on arrival. Times are read on the node's clock: with
``use_sim_time`` (lockstep) the simulator's; without, the system clock, on which every command is
due at once (said at start): there only stamped commands (``lead_s`` > 0) act at their time.

``start_gate`` (default true): the commander subscribes to ``/gimbal/joint_states`` only once
the commands due at start (time up to ``lead_s``) are out, and drops that subscription at the
first joint state; a lockstep ``gimbal_sim`` whose ``min_subscribers`` counts it
(``run_stack.sh``) sends state 0 only after them, so they reach the stabilizer before the step
of their stamp however slowly discovery matched the commander (seen without: two stacks at a
time, the first command of a run 66-258 ms late).

``exit_when_done`` (default false; ``run_stack.sh`` sets it): the node exits with code 0 once
every command is out and acknowledged and the start gate is done. Left running with
``use_sim_time``, it would take every ``/clock`` message (1 kHz in lockstep) to the end of the
run: about 0.1 core for nothing.
"""
from __future__ import annotations

import rclpy
from geometry_msgs.msg import PointStamped
from rclpy.duration import Duration
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from gimbal_ros.messages import TARGET_LAYOUT, TIMED_TARGET_LAYOUT, float_array, s_to_stamp
from gimbal_ros.parameters import declare_all
from gimbal_ros.schema import Schema
from gimbal_ros.qos import CONTROL_QOS, STREAM_QOS
from gimbal_ros.runtime import steady_clock

#: Command topic -> (message type, number of values).
COMMANDS = {'/gimbal/joint_target': (Float64MultiArray, 2),
            '/los/target': (Float64MultiArray, 2),
            '/gimbal/roi': (PointStamped, 3)}
TOPICS = tuple(COMMANDS)
PARAMETERS = Schema('scenario_commander', {
    'commands': ('Timed commands "<t_s> <topic> <values>": /gimbal/joint_target and /los/target '
                 '<az> <el> (rad), /gimbal/roi <x> <y> <z> (m, world)', [''],
                 {'read_only': True}),
    'min_command_subscribers': ('Matched subscriptions a command topic must have before a '
                                'command goes out (the stabilizer, plus e.g. a bag recorder): '
                                'a command published before its readers are matched never '
                                'reaches them, so it waits, and says so', 1,
                                {'read_only': True, 'minimum': 0, 'maximum': 64}),
    'lead_s': ('Publish each command this long (s) before its time, stamped with its time, '
               'for a stabilizer with command_timing at_stamp (step-exact runs); 0: publish at '
               'its time, to act on arrival', 0.0,
               {'read_only': True, 'minimum': 0.0, 'maximum': 60.0}),
    'start_gate': ('Subscribe to /gimbal/joint_states once the commands due at start (time up to '
                   'lead_s) are out, until the first joint state: a lockstep gimbal_sim whose '
                   'min_subscribers counts this node sends state 0 only after them', True,
                   {'read_only': True}),
    'exit_when_done': ('Exit (code 0) once every command is out and acknowledged by its readers '
                       'and the start gate is done (scripts): nothing is left to do, and with '
                       'use_sim_time the node would go on taking /clock at the simulator\'s rate',
                       False, {'read_only': True}),
})

#: How long an exiting commander waits for its readers to acknowledge its commands (s).
ACK_TIMEOUT_S = 5.0


def parse_commands(entries) -> list[tuple[float, str, list[float]]]:
    """Parse and sort the command strings; raises ValueError naming the bad entry."""
    out = []
    for entry in entries:
        if not entry.strip():
            continue
        parts = entry.split()
        try:
            t, topic, values = float(parts[0]), parts[1], [float(v) for v in parts[2:]]
        except (IndexError, ValueError):
            raise ValueError(f'bad command {entry!r}: want "<t_s> <topic> <values>"') from None
        if topic not in COMMANDS or len(values) != COMMANDS[topic][1]:
            raise ValueError(f'bad command {entry!r}: topic one of {TOPICS} with '
                             f'{[n for _, n in COMMANDS.values()]} values')
        out.append((t, topic, values))
    return sorted(out)


class ScenarioCommander(Node):
    """Publishes a scenario's timed commands (``commands``) to the stabilizer at their times.

    Each command goes out once enough readers are matched (``min_command_subscribers``),
    ``lead_s`` before its time and stamped with it; the node exits when done if
    ``exit_when_done``.
    """
    def __init__(self, **kwargs):
        super().__init__('scenario_commander', **kwargs)
        v = declare_all(self, PARAMETERS)
        try:
            self.pending = parse_commands(v['commands'])
        except ValueError as exc:
            raise SystemExit(f'scenario_commander: {exc}') from exc
        self.min_readers = v['min_command_subscribers']
        self.lead_s = v['lead_s']
        self.exit_when_done = v['exit_when_done']
        self.sim_time = self.get_parameter('use_sim_time').value
        if not self.sim_time and self.pending:
            # Command times are read on the node's clock: the system clock's epoch time is far
            # past every scenario time, so each command is due at once. Stamped with its own
            # time (lead_s), it still acts on time at a stabilizer with command_timing
            # at_stamp; without, it acts now.
            self.get_logger().warning(
                'use_sim_time is false: every command is due now on the system clock'
                + (f'; stamped with its time (lead_s {self.lead_s}), it acts at that time of '
                   'the loop at a stabilizer with command_timing at_stamp' if self.lead_s > 0
                   else '; set lead_s > 0 and the stabilizer\'s command_timing at_stamp to '
                   'have each act at its time'))
        self.held_since = None
        self.pubs = {t: self.create_publisher(cls, t, STREAM_QOS)
                     for t, (cls, _) in COMMANDS.items()}
        self.published = {t: 0 for t in TOPICS}
        # start_gate: None (not yet subscribed), a subscription (until the first state), or
        # 'done'.
        self.gate = None if v['start_gate'] else 'done'
        self.first_state = False
        # A steady 1 ms timer that reads the node's clock (sim time with use_sim_time): a timer
        # on sim time stalls whenever /clock does. It is cancelled once every command is out and
        # the start gate is done: idle at 1 kHz it took 8 % of a core for nothing.
        self.timer = self.create_timer(0.001, self._tick, clock=steady_clock())

    def _message(self, topic: str, values, t_s: float):
        """The command of time ``t_s`` (s): stamped ``t_s`` with a lead, else now."""
        if COMMANDS[topic][0] is PointStamped:
            msg = PointStamped()
            msg.header.frame_id = 'world'
            if self.lead_s > 0:
                s_to_stamp(t_s, msg.header.stamp)
            else:
                msg.header.stamp = self.get_clock().now().to_msg()
            msg.point.x, msg.point.y, msg.point.z = values
            return msg
        if self.lead_s > 0:
            return float_array([*values, t_s], TIMED_TARGET_LAYOUT)
        return float_array(values, TARGET_LAYOUT)

    def _tick(self) -> None:
        now = self.get_clock().now().nanoseconds * 1e-9
        try:
            self._publish_due(now)
        finally:
            self._start_gate(now)
        if not self.pending and self.gate == 'done':
            self.timer.cancel()
            self.get_logger().info('every command is out')
            if self.exit_when_done:
                self._exit()

    def _exit(self) -> None:
        """Shut down once every reader has acknowledged every command (reliable QoS: a
        command still in flight would be lost with the process)."""
        for topic, pub in self.pubs.items():
            if self.published[topic] and not pub.wait_for_all_acked(
                    Duration(seconds=ACK_TIMEOUT_S)):
                self.get_logger().warning(f'{topic}: not every reader acknowledged the commands '
                                          f'within {ACK_TIMEOUT_S:g} s')
        self.get_logger().info('exit_when_done: exiting')
        rclpy.try_shutdown()

    def _start_gate(self, now: float) -> None:
        """Subscribe once nothing is due any more at start; drop it after the first state."""
        if self.gate is None:
            if not self.pending or self.pending[0][0] - self.lead_s > max(now, 0.0):
                self.gate = self.create_subscription(JointState, '/gimbal/joint_states',
                                                     self._on_state, CONTROL_QOS, raw=True)
        elif self.gate != 'done' and self.first_state:
            self.destroy_subscription(self.gate)
            self.gate = 'done'

    def _on_state(self, raw: bytes) -> None:
        self.first_state = True

    def _publish_due(self, now: float) -> None:
        while self.pending and self.pending[0][0] - self.lead_s <= now:
            t, topic, values = self.pending[0]
            readers = self.pubs[topic].get_subscription_count()
            if readers < self.min_readers:
                if self.held_since is None:
                    self.held_since = now
                    self.get_logger().warning(
                        f'command of t={t:.3f} s held: {topic} has {readers} of '
                        f'{self.min_readers} readers matched')
                return
            self.pending.pop(0)
            self.pubs[topic].publish(self._message(topic, values, t))
            self.published[topic] += 1
            due = t - self.lead_s
            # (On the system clock every scenario time is long past: no lateness to tell.)
            late = '' if self.held_since is None or not self.sim_time else \
                f' ({now - due:.3f} s late: held)'
            self.held_since = None
            ahead = f', to act at t={t:.3f} s' if self.lead_s > 0 else ''
            self.get_logger().info(f't={now:.3f} s: {topic} {values}{ahead}{late}')


def main(args=None) -> None:
    """Entry point of ``ros2 run gimbal_analysis scenario_commander``."""
    from gimbal_ros.runtime import spin_node
    spin_node(ScenarioCommander, args)


if __name__ == '__main__':
    main()
