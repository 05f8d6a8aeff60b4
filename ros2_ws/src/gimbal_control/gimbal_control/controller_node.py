"""ROS 2 adapter of the inner-loop laws: ``ros2 run gimbal_control gimbal_controller_node``.

Subscribes ``/gimbal/joint_states`` and ``/gimbal/joint_reference`` (and ``/gimbal/base_imu``
while ``gravity_compensation`` is not ``upright``); publishes ``/gimbal/torque_command`` as soon
as each joint state arrives, ``/gimbal/controller_state`` and ``/diagnostics`` (1 Hz). All
algorithms live in :mod:`gimbal_control.laws` and :mod:`gimbal_control.gravity`, and the step
the node takes per joint state in :class:`gimbal_control.core.ControllerCore` (no rclpy
there; the bag replay runs the same core). The gravity of a joint state's step comes from the IMU
sample of the same stamp, else the newest earlier one (counted: ``imu_behind``); with
``reference_sync`` the controller waits for that sample as it waits for the reference, so lockstep
runs are deterministic.
"""
from __future__ import annotations

import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray

from gimbal_ros.cdr import (Float64ArrayCodec, StreamDecoder, decode_float64_array,
                            encode_diagnostic_array)
from gimbal_ros.decimation import StampDecimator
from gimbal_ros.diagnostics import OK, STALE, WARN, RollingStats
from gimbal_ros.gc_pauses import process_gc_pauses
from gimbal_ros.messages import (MAX_ACCELERATION_RAD_S2, MAX_ANGLE_RAD, MAX_RATE_RAD_S,
                                 TORQUE_LAYOUT, MessageError, bounded, finite_array,
                                 float_array, labelled_array, parse_joint_state,
                                 quaternion_matrix, stamp_to_ns, stamp_to_s, vector3)
from gimbal_ros.loop_node import LoopNode
from gimbal_ros.parameters import declare_all, guarded
from gimbal_ros.runtime import steady_clock
from gimbal_ros.qos import LOOP_QOS, STREAM_QOS
from gimbal_ros.start_gate import StartGate

from .core import build_core, controller_model, imu_sample_for
from .gravity import GravityCompensation
from .laws import LAWS, ControllerConfigError
from .laws.settings import LAW_SCHEMA, settings_from_flat
from .parameters import NODE_SCHEMA, controller_schema
from .selector import LawSelector

#: /gimbal/controller_state's fields common to every law (its law's extra outputs follow):
#: ``stamp_s`` is the stamp of the joint state it answers (s; Float64MultiArray has no header),
#: so a bag times it exactly, whatever the monitoring rate.
STATE_FIELDS = ('law_index', 'e_az_rad', 'e_el_rad', 'e_dot_az_rad_s', 'e_dot_el_rad_s',
                'tau_az_nm', 'tau_el_nm', 'sat_az', 'sat_el', 'compute_time_s', 'stamp_s')


class GimbalControllerNode(LoopNode):
    """Thin adapter: messages, clocks and parameters around :class:`LawSelector`."""

    def __init__(self, **kwargs):
        super().__init__('gimbal_controller', NODE_SCHEMA, **kwargs)
        self.decode_reference = StreamDecoder(decode_float64_array)
        nominal = controller_model(self.values)
        self.schema = controller_schema(nominal)
        self.law_values = declare_all(self, self.schema.subset(LAW_SCHEMA))
        try:
            settings = settings_from_flat(self.law_values)
            self.core = build_core(nominal, settings, self.values)
        except ControllerConfigError as exc:
            raise SystemExit(f'gimbal_controller: invalid start-up parameters: {exc}') from exc
        self.selector = self.core.selector
        self._warm_up(nominal, settings)
        self.imu_samples = {}   # stamp (ns) -> (R_hat, specific force), the newest few
        self.imu_sub = None
        self.imu_behind = 0
        self.add_on_set_parameters_callback(guarded(self.schema, self._apply_parameters))
        # controller_state layouts, built once per law (not in the 1 kHz path).
        self.state_layouts = {
            name: labelled_array(STATE_FIELDS + tuple(law.extra_names), []).layout
            for name, law in self.selector.laws.items()}
        # The 1 kHz messages go out serialized from templates (gimbal_ros.cdr).
        self.state_codecs = {
            name: Float64ArrayCodec(self.state_layouts[name],
                                    len(STATE_FIELDS) + len(law.extra_names))
            for name, law in self.selector.laws.items()}
        self.torque_codec = Float64ArrayCodec(TORQUE_LAYOUT, 2)

        qos = STREAM_QOS
        self.pub_torque = self.create_publisher(Float64MultiArray, '/gimbal/torque_command', qos)
        self.pub_state = self.create_publisher(Float64MultiArray, '/gimbal/controller_state', qos)
        self.state_decimator = StampDecimator(self.values['monitor_rate_hz'])
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.published = {'/gimbal/torque_command': 0, '/gimbal/controller_state': 0}
        # Raw (serialized) subscriptions, read by gimbal_ros.cdr: no rclpy message objects.
        self.create_subscription(Float64MultiArray, '/gimbal/joint_reference', self._on_reference,
                                 LOOP_QOS, raw=True)
        self._gravity_source()
        self.reference = None           # (q_d, qd_d, qdd_d)
        self.reference_time = None      # node clock (s) at arrival
        self.reference_fresh = False
        self.pending_state = None
        self.last_state_clock = None
        self.compute_stats, self.latency_stats = RollingStats(), RollingStats()
        self.n_states = 0
        self._diag_wall, self._diag_states = None, 0
        # Steady-clock timers that read the node's clock (sim time with use_sim_time): timers on
        # sim time stall when /clock stops and were seen to block shutdown on SIGTERM.
        steady = steady_clock()
        self.create_timer(0.01, self._watchdog, clock=steady)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        # Joint states are taken once the torque reaches its readers (the simulator, a
        # recorder): the simulator's state 0 waits for this subscription (min_subscribers).
        self.gate = StartGate(self, [(self.pub_torque, self.values['min_torque_subscribers'])],
                              self._subscribe_states)
        self.get_logger().info(f'controller {self.selector.active_name!r} ready')

    def _subscribe_states(self) -> None:
        self.create_subscription(JointState, '/gimbal/joint_states', self._on_state, LOOP_QOS,
                                 raw=True)

    @staticmethod
    def _warm_up(nominal, settings) -> None:
        """One step of every law on a scratch selector: the kernels are loaded (numba cache or
        compile) at start, not at the first joint state."""
        scratch = LawSelector(nominal, settings, 'robust')
        q, z = np.array([0.0, 1.0]), np.zeros(2)
        for law in scratch.laws.values():
            law.compute((q, z), (q, z, z), 1e-3)

    # ------------------------------------------------------------------ parameters
    def _apply_parameters(self, changes: dict) -> None:
        law_changes = {k: v for k, v in changes.items() if k in LAW_SCHEMA}
        if law_changes:
            merged = dict(self.law_values, **{k: list(v) if isinstance(v, (list, tuple)) or
                                              hasattr(v, 'tolist') else v
                                              for k, v in law_changes.items()})
            settings = settings_from_flat(merged)  # raises ControllerConfigError with reason
            self.selector.update_settings(settings)
            self.law_values = merged
        if 'bumpless_time_constant_s' in changes:
            self.selector.set_bumpless_time_constant(changes['bumpless_time_constant_s'])
        if 'controller' in changes and changes['controller'] != self.selector.active_name:
            self.selector.select(changes['controller'])
            self.get_logger().info(f"switched to {changes['controller']!r} (bumpless)")
        for k in ('state_timeout_s', 'reference_timeout_s', 'reference_sync', 'monitor_rate_hz'):
            if k in changes:
                self.values[k] = changes[k]
        if 'monitor_rate_hz' in changes:
            self.state_decimator.set_rate(changes['monitor_rate_hz'])
        if 'gravity_compensation' in changes:
            self.core.set_gravity(GravityCompensation(changes['gravity_compensation'],
                                                      self.core.gravity.gravity))
            self._gravity_source()

    def _gravity_source(self) -> None:
        """Subscribe to the IMU while the gravity comes from it (not before: 1 kHz of messages)."""
        if self.core.gravity.active and self.imu_sub is None:
            self.imu_sub = self.create_subscription(Imu, '/gimbal/base_imu', self._on_imu,
                                                    LOOP_QOS, raw=True)

    def _on_imu(self, raw: bytes) -> None:
        try:
            msg = self.decode_imu(raw)
            rot = quaternion_matrix(msg.orientation)
            force = vector3(msg.linear_acceleration, 'base_imu linear acceleration', 1e3)
        except MessageError as exc:
            self.throttle.warn('imu', f'rejected IMU sample for the gravity term: {exc}')
            return
        self.imu_samples[stamp_to_ns(msg.header.stamp)] = (rot, force)
        while len(self.imu_samples) > 50:
            del self.imu_samples[next(iter(self.imu_samples))]
        self._release_pending()

    def _imu_sample(self, stamp_ns: int):
        """The IMU sample for the gravity term of the state ``stamp_ns`` (None: upright)."""
        if not self.core.gravity.active:
            return None
        sample, behind = imu_sample_for(self.imu_samples, stamp_ns)
        self.imu_behind += behind
        return sample

    # ------------------------------------------------------------------ callbacks
    def _on_reference(self, raw: bytes) -> None:
        try:
            data = finite_array(self.decode_reference(raw), 6, 'joint_reference')
            bounded(data[0:2], MAX_ANGLE_RAD, 'joint_reference position')
            bounded(data[2:4], MAX_RATE_RAD_S, 'joint_reference rate')
            bounded(data[4:6], MAX_ACCELERATION_RAD_S2, 'joint_reference acceleration')
        except MessageError as exc:
            self.throttle.warn('ref', f'rejected reference, keeping the last one: {exc}')
            return
        self.reference = (data[0:2].copy(), data[2:4].copy(), data[4:6].copy())
        self.reference_time = self._now_s()
        self.reference_fresh = True
        self._release_pending(self.reference_time)

    def _inputs_ready(self, stamp: float) -> bool:
        """reference_sync: the reference of the step is in, and so is its IMU sample while the
        gravity comes from the IMU."""
        return self.reference_fresh and (not self.core.gravity.active or
                                         round(stamp * 1e9) in self.imu_samples)

    def _release_pending(self, now_s: float | None = None) -> None:
        """Control the state held for its inputs (reference_sync) once they are in; ``now_s``
        the node clock's time, if the caller has read it."""
        if self.pending_state is not None and self._inputs_ready(self.pending_state[1]):
            state, stamp, t_rx = self.pending_state
            self.pending_state = None
            self._control(state, stamp, t_rx, self._now_s() if now_s is None else now_s)

    def _on_state(self, raw: bytes) -> None:
        t_rx = time.perf_counter()
        try:
            msg = self.decode_state(raw)
            state = parse_joint_state(msg)
        except MessageError as exc:
            self.throttle.warn('state', f'rejected joint state: {exc}')
            return
        stamp = stamp_to_s(msg.header.stamp)
        last = self.core.last_stamp_s
        if last is not None and stamp <= last and not self.core.stopped:
            self.throttle.warn('order', f'rejected out-of-order joint state (stamp {stamp:.6f} '
                                        f'<= {last:.6f})')
            return
        if self.last_state_clock is None:
            timeout_s = self.values['state_timeout_s']
            self.get_logger().info(f'first joint state (stamp {stamp:.6f} s): the state '
                                   f'watchdog ({timeout_s:g} s) is armed')
        now = self.last_state_clock = self._now_s()
        if self.values['reference_sync'] and not self._inputs_ready(stamp):
            if self.pending_state is not None:  # reference never came: use the last one
                self._control(*self.pending_state, now)
            self.pending_state = (state, stamp, t_rx)
            return
        self._control(state, stamp, t_rx, now)

    def _control(self, state, stamp: float, t_rx: float, now_s: float) -> None:
        """The law's torque for ``state`` (stamped ``stamp``, taken at ``t_rx``, perf counter),
        published; ``now_s`` the node clock's time of the callback (one reading per callback:
        ``Clock.now`` costs 5-15 us, 4 % of the composed stack in real time with three)."""
        t0 = time.perf_counter()
        stamp_ns = round(stamp * 1e9)
        reference = self._current_reference(state, now_s)
        step = self.core.step(stamp, state, reference, self._imu_sample(stamp_ns))
        out, tau = step.output, step.torque_nm
        if step.non_finite:  # never publish a NaN
            self.throttle.warn('nan', 'law produced a non-finite torque; publishing zero')
        self.pub_torque.publish(self.torque_codec.encode(tau))
        self.published['/gimbal/torque_command'] += 1
        t1 = time.perf_counter()
        self.reference_fresh = False
        self.compute_stats.add(t1 - t0)
        self.latency_stats.add(t1 - t_rx)
        self.n_states += 1
        if self.pub_state.get_subscription_count() == 0 or not self.state_decimator.due(stamp_ns):
            return  # controller_state is for monitoring: not built while nobody subscribes
        values = [float(LAWS[self.selector.active_name].code), *out.error_rad,
                  *out.error_rate_rad_s, *tau, *out.saturated.astype(float), t1 - t0, stamp]
        self.pub_state.publish(self.state_codecs[self.selector.active_name].encode(
            values + [float(v) for v in out.extra]))
        self.published['/gimbal/controller_state'] += 1

    def _current_reference(self, state, now_s: float):
        if self.reference is None:  # no reference yet: hold the current position
            self.reference = (state[0].copy(), np.zeros(2), np.zeros(2))
            self.reference_time = now_s
            self.get_logger().info('no reference yet: holding the current position')
        elif now_s - self.reference_time > self.values['reference_timeout_s'] and \
                np.any(self.reference[1:]):
            self.throttle.warn('ref_timeout', 'reference timed out: holding its last position')
            self.reference = (self.reference[0], np.zeros(2), np.zeros(2))
        return self.reference

    def _watchdog(self) -> None:
        if self.core.stopped or self.last_state_clock is None:
            return
        if self._now_s() - self.last_state_clock > self.values['state_timeout_s']:
            self.core.stop()
            self.pub_torque.publish(float_array(np.zeros(2), TORQUE_LAYOUT))
            self.published['/gimbal/torque_command'] += 1
            self.get_logger().warning(
                f"no joint state for {self.values['state_timeout_s']} s: zero torque, "
                'stopped until states return')

    def _publish_diagnostics(self) -> None:
        c50, c99 = self.compute_stats.percentiles(50, 99)
        l50, l99 = self.latency_stats.percentiles(50, 99)
        now = time.monotonic()
        window = now - self._diag_wall if self._diag_wall is not None else float('nan')
        rate_hz = (self.n_states - self._diag_states) / window if window > 0 else float('nan')
        self._diag_wall, self._diag_states = now, self.n_states
        level, message = (STALE, 'no joint states') if self.core.stopped else (OK, 'running')
        if not self.core.stopped and c99 > 5e-4:
            level, message = WARN, 'compute time p99 above 0.5 ms'
        self.pub_diag.publish(encode_diagnostic_array(
            self.get_clock().now().nanoseconds, level, 'gimbal_controller: inner loop', message,
            'gimbal', {'controller': self.selector.active_name, 'states_total': self.n_states,
                       'gravity_compensation': self.core.gravity.mode,
                       'imu_behind': self.imu_behind,
                       'state_rate_hz_wall': f'{rate_hz:.1f}',
                       'compute_time_p50_s': f'{c50:.3g}', 'compute_time_p99_s': f'{c99:.3g}',
                       'state_to_torque_latency_p50_s': f'{l50:.3g}',
                       'state_to_torque_latency_p99_s': f'{l99:.3g}',
                       **process_gc_pauses().values()}))

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9


def main(args=None) -> None:
    """Entry point of ``ros2 run gimbal_control gimbal_controller_node``."""
    from gimbal_ros.runtime import spin_node
    spin_node(GimbalControllerNode, args)


if __name__ == '__main__':
    main()
