"""ROS 2 adapter of the plant simulator: ``ros2 run gimbal_sim gimbal_sim_node``.

Integrates the Pinocchio truth model (:mod:`gimbal_model.truth`) at ``rate_hz`` with ``substeps``
RK4 steps, applies the latest ``/gimbal/torque_command``, and publishes ``/gimbal/joint_states``,
``/gimbal/base_imu``, ``/sim/base_truth``, ``/diagnostics`` (and ``/clock`` in lockstep).

Modes: ``realtime`` steps on the wall clock from a dedicated thread; ``lockstep`` publishes
``/clock`` and advances one step only when the torque answering the last published state has
arrived (or after ``lockstep_timeout_s``), so a run does not depend on machine load.

Publication order within a step: the IMU sample (and the base truth) first, then the joint
state, then ``/clock``. The IMU starts the stabilizer, the longest path back to the next torque.
In lockstep the IMU and truth of step ``k + 1`` go out *before* step ``k`` is integrated: they
depend only on the prescribed base motion, never on the torque, so the stabilizer computes the
next reference while the simulator integrates (measured: lockstep throughput of the whole stack
+25 %). Every message carries its sim-time stamp, so nothing downstream sees a difference
except the wall-clock order.
"""
from __future__ import annotations

import threading
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray

from gimbal_model.integrators import integrate_zoh
from gimbal_model.params import load_params
from gimbal_model.plant import GimbalPlant, PlantParams
from gimbal_model.rotations import quaternion_xyzw
from gimbal_model.truth import TruthModel
from gimbal_ros.diagnostics import OK, WARN, RollingStats, diagnostic_array
from gimbal_ros.messages import JOINT_NAMES, MessageError, Throttle, finite_array, s_to_stamp
from gimbal_ros.parameters import declare_all, guarded
from gimbal_ros.qos import CONTROL_QOS, STREAM_QOS
from gimbal_ros.runtime import REALTIME_PRIORITY_PARAMETER, apply_realtime_priority

from .base_motion import PROFILES, BaseMotionConfig, make_base_motion
from .compiled_plant import CompiledPlant
from .encoder import Encoder, EncoderConfig
from .imu import ImuConfig, ImuModel

READ_ONLY = {'read_only': True}
PLANT_BACKENDS = ('closed_form', 'pinocchio')
SIM_PARAMETERS = {
    'mode': ('Timing: realtime (wall-clock steps) or lockstep (/clock, waits for each torque)',
             'realtime', {'read_only': True, 'choices': ('realtime', 'lockstep')}),
    'rate_hz': ('Integration and joint-state rate (Hz)', 1000.0,
                {'read_only': True, 'minimum': 10.0, 'maximum': 10000.0}),
    'substeps': ('RK4 substeps per step', 2, {'read_only': True, 'minimum': 1, 'maximum': 100}),
    'plant_backend': ('Truth dynamics: closed_form (Newton-Euler kernels, numba-compiled; equal '
                      'to Pinocchio to 1e-10) or pinocchio (rigid-body library, about 10x the '
                      'CPU per step)', 'closed_form',
                      {'read_only': True, 'choices': PLANT_BACKENDS}),
    'command_timeout_s': ('No torque command for this long (s, sim time) -> zero torque', 0.1,
                          {'minimum': 1e-3, 'maximum': 10.0}),
    'lockstep_timeout_s': ('Lockstep: step anyway if no torque answers within this (s, wall)',
                           1.0, {'minimum': 1e-3, 'maximum': 60.0}),
    'start_delay_s': ('Wall time to wait, once /gimbal/joint_states has min_subscribers, before '
                      'the first step (s): lets every peer (recorder, stabilizer) be discovered',
                      0.5, {'minimum': 0.0, 'maximum': 60.0}),
    **REALTIME_PRIORITY_PARAMETER,
    'min_subscribers': ('Subscribers /gimbal/joint_states must have before the first step (the '
                        'controller, plus e.g. a recorder or a test probe that needs state 0)',
                        1, {'read_only': True, 'minimum': 1, 'maximum': 64}),
    'duration_s': ('Stop stepping after this much sim time (s); 0 = run forever', 0.0,
                   {'read_only': True, 'minimum': 0.0}),
    'exit_when_done': ('Shut the node down once duration_s of sim time is done (scripts)', False,
                       {'read_only': True}),
    'initial_position_rad': ('Initial joint angles [azimuth, elevation] (rad)', [0.0, 1.2],
                             READ_ONLY),
    'initial_velocity_rad_s': ('Initial joint rates [azimuth, elevation] (rad/s)', [0.0, 0.0],
                               READ_ONLY),
    'model.params_file': ('YAML overrides of the truth model on the URDF (empty: URDF as is)', '',
                          READ_ONLY),
    'base_motion.profile': ('Base motion: ' + ' | '.join(PROFILES), 'none',
                            {'read_only': True, 'choices': PROFILES}),
    'base_motion.amplitude_rad': ('sinusoid/shake amplitude [roll, pitch, yaw] (rad)',
                                  [0.0, 0.0, 0.0], READ_ONLY),
    'base_motion.frequency_hz': ('sinusoid/shake frequency [roll, pitch, yaw] (Hz)',
                                 [1.0, 1.0, 1.0], READ_ONLY),
    'base_motion.phase_rad': ('sinusoid/shake phase [roll, pitch, yaw] (rad)', [0.0, 0.0, 0.0],
                              READ_ONLY),
    'base_motion.start_s': ('shake: start (s)', 1.0, READ_ONLY),
    'base_motion.stop_s': ('shake: stop (s)', 13.0, READ_ONLY),
    'base_motion.ramp_s': ('shake: on/off ramp (s)', 0.5, READ_ONLY),
    'base_motion.rms_rad': ('random_swing/aircraft: RMS attitude per axis (rad)', 0.02,
                            READ_ONLY),
    'base_motion.bandwidth_hz': ('random_swing/aircraft: bandwidth (Hz)', 2.0, READ_ONLY),
    'base_motion.bank_rad': ('aircraft: bank angle of the manoeuvre (rad)', 0.15, READ_ONLY),
    'base_motion.heading_change_rad': ('aircraft: heading change (rad)', 0.3, READ_ONLY),
    'base_motion.seed': ('random_swing/aircraft: seed', 1, READ_ONLY),
    'imu.rate_hz': ('IMU sample rate (Hz); must divide rate_hz', 1000.0, READ_ONLY),
    'imu.gyro_noise_density': ('Gyro white-noise density (rad/s/sqrt(Hz))', 1e-4, READ_ONLY),
    'imu.gyro_bias_rad_s': ('Constant gyro bias [x, y, z] in the base frame (rad/s)',
                            [0.0, 0.0, 0.0], READ_ONLY),
    'imu.gyro_bias_random_walk': ('Gyro bias random-walk density (rad/s^2/sqrt(Hz))', 0.0,
                                  READ_ONLY),
    'imu.accel_noise_density': ('Accelerometer noise density (m/s^2/sqrt(Hz))', 1e-3, READ_ONLY),
    'imu.orientation_noise_rad': ('Attitude output error std per axis (rad)', 1e-5, READ_ONLY),
    'imu.latency_s': ('IMU sample latency (s)', 0.0, READ_ONLY),
    'imu.seed': ('IMU noise seed', 7, READ_ONLY),
    'encoder.resolution_bits': ('Joint encoder counts per revolution 2^bits; 0 = ideal (true '
                                'angles and rates in the joint states)', 0,
                                {'read_only': True, 'minimum': 0, 'maximum': 32}),
    'encoder.velocity_filter_tau_s': ('Low-pass time constant of the rate differenced from the '
                                      'quantized angle (s); 0 = raw difference', 0.002,
                                      {'read_only': True, 'minimum': 0.0, 'maximum': 1.0}),
}


def _base_motion_config(v) -> BaseMotionConfig:
    return BaseMotionConfig(
        profile=v['base_motion.profile'], amplitude_rad=tuple(v['base_motion.amplitude_rad']),
        frequency_hz=tuple(v['base_motion.frequency_hz']),
        phase_rad=tuple(v['base_motion.phase_rad']), start_s=v['base_motion.start_s'],
        stop_s=v['base_motion.stop_s'], ramp_s=v['base_motion.ramp_s'],
        rms_rad=v['base_motion.rms_rad'], bandwidth_hz=v['base_motion.bandwidth_hz'],
        bank_rad=v['base_motion.bank_rad'], heading_change_rad=v['base_motion.heading_change_rad'],
        seed=int(v['base_motion.seed']))


def _imu_config(v) -> ImuConfig:
    return ImuConfig(rate_hz=v['imu.rate_hz'],
                     gyro_noise_density_rad_s_sqrt_hz=v['imu.gyro_noise_density'],
                     gyro_bias_rad_s=tuple(v['imu.gyro_bias_rad_s']),
                     gyro_bias_random_walk_rad_s2_sqrt_hz=v['imu.gyro_bias_random_walk'],
                     accel_noise_density_m_s2_sqrt_hz=v['imu.accel_noise_density'],
                     orientation_noise_rad=v['imu.orientation_noise_rad'],
                     latency_s=v['imu.latency_s'], seed=int(v['imu.seed']))


class GimbalSimNode(Node):
    """Thin adapter around :class:`GimbalPlant`, :class:`BaseMotion` and :class:`ImuModel`."""

    def __init__(self, **kwargs):
        super().__init__('gimbal_sim', **kwargs)
        self.throttle = Throttle(self.get_logger())
        v = declare_all(self, SIM_PARAMETERS)
        self.values = v
        try:
            for name, entry in SIM_PARAMETERS.items():
                choices = entry[2].get('choices') if len(entry) > 2 else None
                if choices and v[name] not in choices:
                    raise ValueError(f'{name} must be one of {choices}, got {v[name]!r}')
            self.params = load_params(v['model.params_file'] or None)
            self.base_cfg = _base_motion_config(v)
            self.imu_cfg = _imu_config(v)
            self.encoder = Encoder(EncoderConfig(
                int(v['encoder.resolution_bits']), v['encoder.velocity_filter_tau_s']))
            ratio = v['rate_hz'] / self.imu_cfg.rate_hz
            if abs(ratio - round(ratio)) > 1e-9 or ratio < 1:
                raise ValueError(f"imu.rate_hz ({self.imu_cfg.rate_hz}) must divide rate_hz "
                                 f"({v['rate_hz']})")
            if len(v['initial_position_rad']) != 2 or len(v['initial_velocity_rad_s']) != 2:
                raise ValueError('initial_position_rad and initial_velocity_rad_s need 2 values')
        except ValueError as exc:
            raise SystemExit(f'gimbal_sim: invalid parameters: {exc}') from exc
        self.imu_decimation = int(round(ratio))
        # Before the stepping thread starts, so that it inherits the policy.
        apply_realtime_priority(self, v['realtime_priority'], realtime=v['mode'] == 'realtime')
        self.add_on_set_parameters_callback(guarded(self._validate))
        self.dt = 1.0 / v['rate_hz']
        motion = make_base_motion(self.base_cfg)
        self.plant = GimbalPlant(PlantParams(TruthModel(self.params), motion,
                                             self.params.effort_limit_nm))
        # The step: closed-form kernels (default) or Pinocchio via self.plant; outputs (the base
        # state for the IMU and the truth) always come from self.plant's base motion.
        self.compiled_plant = (CompiledPlant(self.params, motion)
                               if v['plant_backend'] == 'closed_form' else None)
        self.imu = ImuModel(self.imu_cfg, self.params.gravity_m_s2)
        self.x = np.array([*v['initial_position_rad'], *v['initial_velocity_rad_s']], float)
        self.k = 0
        self.torque = np.zeros(2)
        self.torque_time = None      # sim time of the last valid command
        self.torque_fresh = False    # a valid command arrived since the last joint state
        self.stale_steps = 0         # steps integrated with no command since the last state
        self.applied = np.zeros(2)
        self.lock = threading.Lock()
        self.command_timed_out = False
        self.lockstep = v['mode'] == 'lockstep'
        self.awaiting = False
        self.await_since = 0.0
        self.lockstep_timeouts = 0
        self.overruns = 0
        self.finished = False
        self.step_period = RollingStats(5000)
        self.last_step_wall = None

        qos = STREAM_QOS
        self.pub_js = self.create_publisher(JointState, '/gimbal/joint_states', qos)
        self.pub_imu = self.create_publisher(Imu, '/gimbal/base_imu', qos)
        self.pub_truth = self.create_publisher(Imu, '/sim/base_truth', qos)
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.pub_clock = self.create_publisher(Clock, '/clock', qos) if self.lockstep else None
        self.create_subscription(Float64MultiArray, '/gimbal/torque_command', self._on_torque,
                                 CONTROL_QOS)
        self.js_msg = JointState()
        self.js_msg.name = list(JOINT_NAMES)
        self.imu_msg, self.truth_msg = self._imu_template(), self._imu_template(truth=True)
        self.create_timer(1.0, self._publish_diagnostics, clock=self._wall_clock())
        self.started_wall = time.monotonic()
        if self.lockstep:
            self.start_ready_since = None
            self.lockstep_started = False
            self.create_timer(0.01, self._lockstep_tick, clock=self._wall_clock())
            self.clock_msg = Clock()  # reused every step; first at 0 so sim-time nodes start there
            self.pub_clock.publish(self.clock_msg)
        else:
            self.running = True
            self.thread = threading.Thread(target=self._realtime_loop, daemon=True)
            self.thread.start()
        self.get_logger().info(f"gimbal_sim ready: mode={v['mode']}, rate={v['rate_hz']} Hz, "
                               f"base_motion={self.base_cfg.profile}, plant={v['plant_backend']}")

    @staticmethod
    def _wall_clock():
        from rclpy.clock import Clock as RclClock, ClockType
        return RclClock(clock_type=ClockType.STEADY_TIME)

    def _validate(self, changes: dict) -> None:
        for k in ('command_timeout_s', 'lockstep_timeout_s', 'start_delay_s'):
            if k in changes:
                self.values[k] = float(changes[k])

    def _imu_template(self, truth=False) -> Imu:
        msg = Imu()
        msg.header.frame_id = 'base_link'
        cfg = self.imu_cfg
        g2 = 0.0 if truth else cfg.gyro_sigma_rad_s ** 2
        a2 = 0.0 if truth else cfg.accel_sigma_m_s2 ** 2
        o2 = 0.0 if truth else cfg.orientation_noise_rad ** 2
        msg.angular_velocity_covariance = [g2, 0.0, 0.0, 0.0, g2, 0.0, 0.0, 0.0, g2]
        msg.linear_acceleration_covariance = [a2, 0.0, 0.0, 0.0, a2, 0.0, 0.0, 0.0, a2]
        msg.orientation_covariance = [o2, 0.0, 0.0, 0.0, o2, 0.0, 0.0, 0.0, o2]
        return msg

    # ------------------------------------------------------------------ torque input
    def _on_torque(self, msg: Float64MultiArray) -> None:
        try:
            tau = finite_array(msg, 2, 'torque_command')
        except MessageError as exc:
            self.throttle.warn('tau', f'rejected torque command, keeping the last one: {exc}')
            tau = None
        with self.lock:
            if tau is not None:
                self.torque = tau
                self.torque_time = self.k * self.dt
                self.torque_fresh = True
                if self.command_timed_out:
                    self.get_logger().info('torque commands are back')
                    self.command_timed_out = False
            step_now = self.lockstep and self.awaiting and tau is not None
        if step_now:
            self._lockstep_step()

    def _current_torque(self, t: float) -> np.ndarray:
        if self.torque_time is None or t - self.torque_time > self.values['command_timeout_s']:
            if self.torque_time is not None and not self.command_timed_out:
                self.get_logger().warning(
                    f"no torque command for {self.values['command_timeout_s']} s: applying zero "
                    'torque')
                self.command_timed_out = True
            return np.zeros(2)
        return np.clip(self.torque, -self.params.effort_limit_nm, self.params.effort_limit_nm)

    # ------------------------------------------------------------------ stepping
    def _step(self) -> None:
        """Advance one period with the torque held, then publish the new outputs."""
        t = self.k * self.dt
        with self.lock:
            tau = self._current_torque(t)
            if not self.torque_fresh and self.k > 0:
                self.stale_steps += 1
        if self.lockstep:  # exogenous outputs of k + 1 first: see the module docstring
            self._publish_exogenous(self.k + 1)
        if self.compiled_plant is not None:
            x_new = self.compiled_plant.step(t, self.x, tau, self.dt, self.values['substeps'])
        else:
            x_new = integrate_zoh(self.plant, t, self.x, tau, self.dt, self.values['substeps'])
        if not np.all(np.isfinite(x_new)):
            self.throttle.warn('nan', f'integration diverged at t={t:.4f} s; holding the state')
            x_new = np.concatenate((self.x[:2], np.zeros(2)))
        self.x = x_new
        self.applied = tau
        self.k += 1
        now = time.monotonic()
        if self.last_step_wall is not None:
            self.step_period.add(now - self.last_step_wall)
        self.last_step_wall = now
        if not self.lockstep:
            self._publish_exogenous(self.k)
        self._publish_state()
        duration = self.values['duration_s']
        if duration > 0 and self.k * self.dt >= duration - 1e-12 and not self.finished:
            self.finished = True
            self.get_logger().info(f'done: {self.k} steps, {self.k * self.dt:.3f} s of sim time, '
                                   f'{self.lockstep_timeouts} lockstep timeouts, '
                                   f'{self.overruns} overruns')
            if self.values['exit_when_done']:
                self.create_timer(0.2, self._exit, clock=self._wall_clock())

    def _publish_initial(self) -> None:
        """Outputs of step 0."""
        self._publish_exogenous(0)
        self._publish_state()

    def _publish_exogenous(self, k: int) -> None:
        """IMU sample(s) due at step ``k`` and the base truth: functions of the base motion only."""
        t = k * self.dt
        base = None
        if k % self.imu_decimation == 0:
            base = self.plant.base_state(t)
            self.imu.measure(t, base)
        for sample in self.imu.pop_ready(t):
            self._fill_imu(self.imu_msg, sample)
            self.pub_imu.publish(self.imu_msg)
        # The truth is for analysis: not built (about 30 us a step) while nobody subscribes.
        if base is not None and self.pub_truth.get_subscription_count() > 0:
            self._fill_imu(self.truth_msg, self.imu.truth(t, base))
            self.pub_truth.publish(self.truth_msg)

    def _publish_state(self) -> None:
        """Joint state of the current step (effort = the torque applied over the last step),
        then ``/clock``."""
        t = self.k * self.dt
        msg = self.js_msg
        s_to_stamp(t, msg.header.stamp)
        q, qd = self.encoder.measure(self.x[:2], self.x[2:], self.dt)
        msg.position = [float(q[0]), float(q[1])]
        msg.velocity = [float(qd[0]), float(qd[1])]
        msg.effort = [float(self.applied[0]), float(self.applied[1])]
        with self.lock:
            self.torque_fresh = False
        if self.lockstep:
            self.awaiting = True
            self.await_since = time.monotonic()
        self.pub_js.publish(msg)
        if self.pub_clock is not None:
            s_to_stamp(t, self.clock_msg.clock)
            self.pub_clock.publish(self.clock_msg)

    @staticmethod
    def _fill_imu(msg: Imu, sample) -> None:
        s_to_stamp(sample.t_s, msg.header.stamp)
        x, y, z, w = quaternion_xyzw(sample.rotation_world_from_base)
        msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = x, y, z, w
        av, sf = sample.angular_velocity_rad_s, sample.specific_force_m_s2
        msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = map(float, av)
        msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = \
            map(float, sf)

    def _lockstep_step(self) -> None:
        self.awaiting = False
        if self.finished:
            return
        self._step()

    def _lockstep_tick(self) -> None:
        """Wall-clock supervision of lockstep: the start-up handshake and the torque timeout."""
        if not self.lockstep_started:
            # State 0 goes out once a controller has subscribed (plus a settling delay for the
            # other peers' discovery), so that the first step is not lost.
            if self._peers_ready():
                if self.start_ready_since is None:
                    self.start_ready_since = time.monotonic()
                if time.monotonic() - self.start_ready_since >= \
                        self.values['start_delay_s']:
                    self.lockstep_started = True
                    self._publish_initial()
            return
        if self.awaiting and not self.finished and \
                time.monotonic() - self.await_since > self.values['lockstep_timeout_s']:
            self.lockstep_timeouts += 1
            self.throttle.warn('lockstep', f'lockstep: no torque within '
                                           f"{self.values['lockstep_timeout_s']} s at step "
                                           f'{self.k}; stepping with the last torque '
                                           f'({self.lockstep_timeouts} timeouts)')
            self._lockstep_step()

    def _peers_ready(self) -> bool:
        return self.pub_js.get_subscription_count() >= self.values['min_subscribers']

    def _wait_for_peers(self) -> None:
        """Block the stepping thread until ``min_subscribers`` are there, plus ``start_delay_s``."""
        while self.running and not self._peers_ready():
            time.sleep(0.01)
        time.sleep(self.values['start_delay_s'])

    def _realtime_loop(self) -> None:
        self._wait_for_peers()
        self._publish_initial()  # state 0
        period = self.dt
        next_deadline = time.perf_counter() + period
        while self.running and not self.finished:
            now = time.perf_counter()
            remaining = next_deadline - now
            # A plain sleep to the deadline (hrtimer, ~50 us late at SCHED_OTHER, ~10 us at
            # SCHED_FIFO). Tried and dropped: finishing the wait in a sleep(0) spin, which held
            # the GIL against the executor thread that takes the torques (more stale steps,
            # more CPU; scripts/bench_realtime.sh).
            if remaining > 0:
                time.sleep(remaining)
            self._step()
            next_deadline += period
            lag = time.perf_counter() - next_deadline
            if lag > 0:  # missed a deadline: count, and re-anchor after a long stall
                self.overruns += 1
                if lag > 10 * period:
                    next_deadline = time.perf_counter() + period

    # ------------------------------------------------------------------ diagnostics
    def _publish_diagnostics(self) -> None:
        p50, p99 = self.step_period.percentiles(50, 99)
        elapsed = time.monotonic() - self.started_wall
        level = OK if self.lockstep_timeouts == 0 and not self.command_timed_out else WARN
        stamp = self.js_msg.header.stamp
        self.pub_diag.publish(diagnostic_array(
            stamp, 'gimbal_sim: plant', 'gimbal', level,
            'command timed out' if self.command_timed_out else 'running',
            {'mode': self.values['mode'], 'sim_time_s': f'{self.k * self.dt:.3f}',
             'steps': self.k, 'sim_per_wall': f'{self.k * self.dt / max(elapsed, 1e-9):.3f}',
             'step_period_p50_s': f'{p50:.6f}', 'step_period_p99_s': f'{p99:.6f}',
             'overruns': self.overruns, 'lockstep_timeouts': self.lockstep_timeouts,
             'stale_steps': self.stale_steps}))

    def _exit(self) -> None:
        import rclpy
        rclpy.try_shutdown()

    def close(self) -> None:
        self.running = False
        if getattr(self, 'thread', None) is not None:
            self.thread.join(timeout=1.0)


def main(args=None) -> None:
    from gimbal_ros.runtime import spin_node
    spin_node(GimbalSimNode, args)


if __name__ == '__main__':
    main()
