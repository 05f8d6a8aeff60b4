"""ROS 2 adapter of the plant simulator: ``ros2 run gimbal_sim gimbal_sim_node``.

Steps :class:`gimbal_sim.simulator.Simulator` (the plant of ``plant_backend`` on its base, the
IMU and encoder models, the torque hold) at ``rate_hz`` with the latest
``/gimbal/torque_command``, and publishes ``/gimbal/joint_states``, ``/gimbal/base_imu``,
``/sim/base_truth`` (at most ``monitor_rate_hz``), ``/diagnostics`` (``/clock`` in lockstep,
``/gimbal/payload_imu`` with ``payload_imu.enabled``). The node holds transport
only: parameters (:mod:`gimbal_sim.parameters`), messages, the stepping of ``mode``
(:mod:`gimbal_sim.stepping`) and diagnostics.

Publication order within a step: the IMU sample (and the base truth), the joint state, then
``/clock``; in lockstep the IMU and truth of step ``k + 1`` go out *before* step ``k`` is
integrated (they depend on the base motion only, so the stabilizer works while the plant
integrates: lockstep throughput +25 %). Every message carries its sim-time stamp. A real-time
run whose late + stale steps exceed ``realtime_max_invalid_fraction`` is flagged
(``valid_realtime: false``; diagnostics WARN while the rest of the run could still bring it
within the limit, ERROR once it cannot; in the bag for ``analyze_bag --strict``).
"""
from __future__ import annotations

import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from gimbal_model.params import load_params
from gimbal_ros.cdr import StreamDecoder, decode_float64_array, encode_diagnostic_array
from gimbal_ros.diagnostics import ERROR, RollingStats
from gimbal_ros.messages import MessageError, Throttle, finite_array, s_to_ns
from gimbal_ros.parameters import declare_all, guarded
from gimbal_ros.qos import LOOP_QOS
from gimbal_ros.runtime import apply_realtime_priority, steady_clock

from .parameters import LIVE_PARAMETERS, SIM_SCHEMA, simulator_config
from .recorder_window import RecorderWindow
from .sim_diagnostics import plant_status, summary
from .sim_outputs import SimOutputs
from .simulator import Simulator
from .step_accounting import StepAccounting
from .stepping import LockstepStepping, RealtimeStepping


class GimbalSimNode(LockstepStepping, RealtimeStepping, Node):
    """Thin adapter around :class:`Simulator`."""

    #: Default of ``realtime_stepping`` (the composed stack's subclass steps from the executor).
    DEFAULT_REALTIME_STEPPING = 'thread'

    def __init__(self, **kwargs):
        super().__init__('gimbal_sim', **kwargs)
        self.throttle = Throttle(self.get_logger())
        # The torque stream's messages are alike (gimbal_ros.cdr.StreamDecoder).
        self.decode_torque = StreamDecoder(decode_float64_array)
        v = self.values = declare_all(
            self, SIM_SCHEMA, overrides={'realtime_stepping': self.DEFAULT_REALTIME_STEPPING})
        try:
            self.sim = Simulator(simulator_config(v), load_params(v['model.params_file'] or None))
        except ValueError as exc:
            raise SystemExit(f'gimbal_sim: invalid parameters: {exc}') from exc
        self.sim.warm_up()  # the kernels loaded now, not at step 0
        self.lockstep = v['mode'] == 'lockstep'
        self.accounting = StepAccounting(v['realtime_max_invalid_fraction'], self.lockstep)
        self.window = RecorderWindow(v['lockstep_window_steps'], v['recorder_timeout_s'])
        # Before the stepping thread starts, so that it inherits the policy.
        apply_realtime_priority(self, v['realtime_priority'], realtime=not self.lockstep)
        self.add_on_set_parameters_callback(guarded(SIM_SCHEMA, self._apply_parameters))
        self.lock = threading.Lock()
        self.torque_fresh = False  # a valid command arrived since the last joint state
        self.finished = False
        self.step_period, self.last_step_wall = RollingStats(5000), None
        self.invalid_logged = False
        self.out = SimOutputs(self, self.sim.imu, self.lockstep, self.sim.cfg.monitor_rate_hz,
                              with_pose=self.sim.cfg.flight_path.profile != 'none',
                              payload_imu=self.sim.payload_imu)
        self.published = self.out.published
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_subscription(Float64MultiArray, '/gimbal/torque_command', self._on_torque,
                                 LOOP_QOS, raw=True)
        self.stamp_ns = 0  # of the newest joint state
        self.create_timer(1.0, self._publish_diagnostics, clock=steady_clock())
        self.started_wall = time.monotonic()
        if self.lockstep:
            self._start_lockstep()
        else:
            self._start_realtime(v['realtime_stepping'])
        self.get_logger().info(f"gimbal_sim ready: mode={v['mode']}, rate={v['rate_hz']} Hz, "
                               f"base_motion={v['base_motion.profile']}, "
                               f"plant={v['plant_backend']}")

    def _apply_parameters(self, changes: dict) -> None:
        for name in set(changes) & set(LIVE_PARAMETERS):
            self.values[name] = changes[name]
        self.sim.command_timeout_s = self.values['command_timeout_s']
        self.accounting.max_invalid_fraction = self.values['realtime_max_invalid_fraction']
        self.window.timeout_s = self.values['recorder_timeout_s']

    def _on_torque(self, raw: bytes) -> None:
        try:
            tau = finite_array(self.decode_torque(raw), 2, 'torque_command')
        except MessageError as exc:
            self.throttle.warn('tau', f'rejected torque command, keeping the last one: {exc}')
            return
        with self.lock:
            if self.sim.command(tau):
                self.get_logger().info('torque commands are back')
            self.torque_fresh = True
            step_now = self.lockstep and self.awaiting
        if step_now:
            self._lockstep_step()

    def _step(self) -> None:
        """Advance one period with the torque held, then publish the new outputs."""
        k = self.sim.k
        with self.lock:  # the command is written by the executor thread in real time
            self.accounting.count_step(not self.torque_fresh and k > 0)
            held = self.sim.held_torque(self.sim.t_s)
        if self.lockstep:  # exogenous outputs of k + 1 first: see the module docstring
            self._publish_exogenous(k + 1)
        events = self.sim.advance(*held)
        if events.command_timed_out:
            self.get_logger().warning(f'no torque command for {self.sim.command_timeout_s} s: '
                                      'applying zero torque')
        if events.diverged:
            self.throttle.warn('nan', f'integration diverged at t={events.t_s:.4f} s; holding '
                                      'the state')
        now = time.monotonic()
        if self.last_step_wall is not None:
            self.step_period.add(now - self.last_step_wall)
        self.last_step_wall = now
        if not self.lockstep:
            self._publish_exogenous(self.sim.k)
        self._publish_state()
        duration = self.values['duration_s']
        if duration > 0 and self.sim.t_s >= duration - 1e-12 and not self.finished:
            self.finished = True
            self.get_logger().info(summary(self))
            self._publish_diagnostics()  # the run's final figures (valid_realtime) into the bag
            if self.values['exit_when_done']:
                self.done_wall = time.monotonic()
                self.create_timer(0.2, self._exit, clock=steady_clock())

    def _publish_initial(self) -> None:
        """Outputs of step 0."""
        self._publish_exogenous(0)
        self._publish_state()

    def _publish_exogenous(self, k: int) -> None:
        self.out.exogenous(self.sim, k)

    def _publish_state(self) -> None:
        """Joint state of the current step through the encoder model, then ``/clock``."""
        self.stamp_ns = s_to_ns(self.sim.t_s)
        q, qd = self.sim.joint_measurement()
        with self.lock:
            self.torque_fresh = False
        if self.lockstep:
            self.awaiting, self.await_since = True, time.monotonic()
        self.out.joint_state(self.stamp_ns, q, qd, self.sim.applied_nm)
        self.out.payload_imu(self.sim, self.sim.k)  # a function of this state: after it

    def _peers_ready(self) -> bool:
        return (self.out.js.get_subscription_count() >= self.values['min_subscribers'] and
                self.out.imu.get_subscription_count() >= self.values['min_imu_subscribers'])

    def _publish_diagnostics(self) -> None:
        level, message, values = plant_status(self, time.monotonic() - self.started_wall)
        if level == ERROR and not self.invalid_logged:
            self.invalid_logged = True
            a = self.accounting
            self.get_logger().error(f'{message}: {a.invalid_steps} of {self.sim.k} steps '
                                    f'({a.overruns} late, {a.stale_steps} stale); this run\'s '
                                    'closed-loop figures are not real-time figures')
        self.pub_diag.publish(encode_diagnostic_array(self.stamp_ns, level, 'gimbal_sim: plant',
                                                      message, 'gimbal', values))

    def _exit(self) -> None:
        """Shut down once done, after the bag recorder (if any) has taken the last state."""
        if self.lockstep and self.window.present and self.window.recorded_k < self.sim.k and \
                time.monotonic() - self.done_wall < 10.0:
            return
        import rclpy
        rclpy.try_shutdown()


def main(args=None) -> None:
    """Entry point of ``ros2 run gimbal_sim gimbal_sim_node``."""
    from gimbal_ros.runtime import spin_node
    spin_node(GimbalSimNode, args)


if __name__ == '__main__':
    main()
