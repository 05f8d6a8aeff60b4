"""ROS 2 adapter of the plant simulator: ``ros2 run gimbal_sim gimbal_sim_node``.

Integrates the truth model (closed-form Newton-Euler kernels, or Pinocchio: ``plant_backend``)
at ``rate_hz`` with ``substeps`` RK4 steps, applies the latest ``/gimbal/torque_command``, and
publishes ``/gimbal/joint_states``, ``/gimbal/base_imu``, ``/sim/base_truth``, ``/diagnostics``
(and ``/clock`` in lockstep).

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

Lossless recording in lockstep: when a bag recorder is present (a publisher on
``/bag_recorder/progress``, the stamp of the newest joint state it has taken), the simulator
never publishes a joint state more than ``lockstep_window_steps`` ahead of it. Every stream of
the loop is produced at the step rate in answer to the joint states, so no queue on the way
(writer history 1000, recorder reader 5000) can hold more than about the window: nothing is
overwritten, however slow the recorder. The window costs nothing while the recorder keeps up.
At the end, the simulator exits only once the recorder has taken the last state.

Honest real time: a step that ends after its deadline (late) or is integrated with no torque
received since the last joint state (stale) is counted; when late + stale exceed
``realtime_max_invalid_fraction`` of the steps (a step that is both counts once), the run is
flagged (diagnostics at ERROR with
``valid_realtime: false``, a log line, and the final diagnostics in the bag, which
``analyze_bag`` prints and ``--strict`` fails on).
"""
from __future__ import annotations

import threading
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from builtin_interfaces.msg import Time
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray

from gimbal_model.integrators import integrate_zoh
from gimbal_model.params import load_params
from gimbal_model.plant import GimbalPlant, PlantParams
from gimbal_model.rotations import quaternion_xyzw
from gimbal_model.truth import TruthModel
from gimbal_ros.accounting import PROGRESS_TOPIC
from gimbal_ros.cdr import ClockCodec, ImuCodec, JointStateCodec, decode_float64_array
from gimbal_ros.diagnostics import ERROR, OK, WARN, RollingStats, diagnostic_array
from gimbal_ros.messages import JOINT_NAMES, MessageError, Throttle, finite_array, s_to_ns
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
    'lockstep_window_steps': ('Lockstep: the most steps the simulator may run ahead of a bag '
                              'recorder (its /bag_recorder/progress); bounds every queue on the '
                              'way, so the bag loses nothing', 100,
                              {'read_only': True, 'minimum': 1, 'maximum': 900}),
    'recorder_timeout_s': ('Lockstep: stop waiting for a bag recorder that has taken no joint '
                           'state for this long (s, wall; an error, counted, and the run\'s '
                           'stream counts show the loss) instead of waiting for ever', 10.0,
                           {'minimum': 0.1, 'maximum': 600.0}),
    'realtime_max_invalid_fraction': ('Real time: a run whose late + stale steps exceed this '
                                      'fraction of its steps is flagged invalid '
                                      '(valid_realtime: false, diagnostics ERROR)', 0.001,
                                      {'minimum': 0.0, 'maximum': 1.0}),
    'realtime_stepping': ('Real time: step from a thread of its own (thread: sleeps to each '
                          'deadline) or from a 1 ms steady timer in the node\'s executor '
                          '(executor: no second Python thread; what the composed gimbal_stack '
                          'uses)', 'thread',
                          {'read_only': True, 'choices': ('thread', 'executor')}),
    'min_imu_subscribers': ('Subscribers /gimbal/base_imu must have before the first step (the '
                            'stabilizer, a recorder): an IMU sample 0 that the stabilizer never '
                            'got left the first reference, and so the first lockstep torque, '
                            'missing on a loaded machine', 0,
                            {'read_only': True, 'minimum': 0, 'maximum': 64}),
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

    #: Default of ``realtime_stepping`` (the composed stack's subclass steps from the executor).
    DEFAULT_REALTIME_STEPPING = 'thread'

    def __init__(self, **kwargs):
        super().__init__('gimbal_sim', **kwargs)
        self.throttle = Throttle(self.get_logger())
        v = declare_all(self, SIM_PARAMETERS,
                        overrides={'realtime_stepping': self.DEFAULT_REALTIME_STEPPING})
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
        self.published = {t: 0 for t in ('/gimbal/joint_states', '/gimbal/base_imu',
                                         '/sim/base_truth')}
        self.invalid_logged = False
        self.last_step_stale = False
        self.invalid_steps = 0           # real time: steps that were late, stale or both
        # Lockstep window against the bag recorder's progress (see the module docstring).
        self.recorder_present = False
        self.recorded_k = -1             # newest step whose joint state the recorder has taken
        self.blocked_on_recorder = False
        self.blocked_since = 0.0
        self.recorder_waits = 0          # times the window made the simulator wait
        self.recorder_timeouts = 0       # times it stopped waiting (recorder_timeout_s)
        self.recorder_given_up = False

        qos = STREAM_QOS
        self.pub_js = self.create_publisher(JointState, '/gimbal/joint_states', qos)
        self.pub_imu = self.create_publisher(Imu, '/gimbal/base_imu', qos)
        self.pub_truth = self.create_publisher(Imu, '/sim/base_truth', qos)
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.pub_clock = self.create_publisher(Clock, '/clock', qos) if self.lockstep else None
        if self.lockstep:
            self.published['/clock'] = 0
            self.create_subscription(Clock, PROGRESS_TOPIC, self._on_recorder_progress,
                                     CONTROL_QOS)
        self.create_subscription(Float64MultiArray, '/gimbal/torque_command', self._on_torque,
                                 CONTROL_QOS, raw=True)
        # Every 1 kHz message goes out serialized from a template (gimbal_ros.cdr).
        self.js_codec = JointStateCodec(JOINT_NAMES)
        self.imu_codec, self.truth_codec = self._imu_codec(), self._imu_codec(truth=True)
        self.clock_codec = ClockCodec()
        self.stamp_ns = 0  # of the newest joint state
        self.create_timer(1.0, self._publish_diagnostics, clock=self._wall_clock())
        self.started_wall = time.monotonic()
        if self.lockstep:
            self.start_ready_since = None
            self.lockstep_started = False
            self.create_timer(0.01, self._lockstep_tick, clock=self._wall_clock())
        else:
            self.running = True
            if v['realtime_stepping'] == 'thread':
                self.thread = threading.Thread(target=self._realtime_loop, daemon=True)
                self.thread.start()
            else:  # 'executor': a 1 ms steady timer in the node's executor (composed mode)
                self.rt_timer = None
                self.rt_ready_since = None
                self.create_timer(0.01, self._realtime_start_tick, clock=self._wall_clock())
        self.get_logger().info(f"gimbal_sim ready: mode={v['mode']}, rate={v['rate_hz']} Hz, "
                               f"base_motion={self.base_cfg.profile}, plant={v['plant_backend']}")

    @staticmethod
    def _wall_clock():
        from rclpy.clock import Clock as RclClock, ClockType
        return RclClock(clock_type=ClockType.STEADY_TIME)

    def _validate(self, changes: dict) -> None:
        for k in ('command_timeout_s', 'lockstep_timeout_s', 'start_delay_s',
                  'realtime_max_invalid_fraction', 'recorder_timeout_s'):
            if k in changes:
                self.values[k] = float(changes[k])

    def _imu_codec(self, truth=False) -> ImuCodec:
        cfg = self.imu_cfg
        g2 = 0.0 if truth else cfg.gyro_sigma_rad_s ** 2
        a2 = 0.0 if truth else cfg.accel_sigma_m_s2 ** 2
        o2 = 0.0 if truth else cfg.orientation_noise_rad ** 2
        diagonal = lambda v: [v, 0.0, 0.0, 0.0, v, 0.0, 0.0, 0.0, v]  # noqa: E731
        return ImuCodec('base_link', diagonal(o2), diagonal(g2), diagonal(a2))

    # ------------------------------------------------------------------ torque input
    def _on_torque(self, raw: bytes) -> None:
        try:
            tau = finite_array(decode_float64_array(raw), 2, 'torque_command')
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
            self.last_step_stale = not self.torque_fresh and self.k > 0
            if self.last_step_stale:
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
                                   f'{self.overruns} overruns, {self.stale_steps} stale '
                                   f'steps, {self.invalid_steps} late or stale, '
                                   f'{self.recorder_waits} waits for the recorder, '
                                   f'valid_realtime {self.realtime_validity()[0]}')
            self._publish_diagnostics()  # the run's final figures (valid_realtime) into the bag
            if self.values['exit_when_done']:
                self.done_wall = time.monotonic()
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
            self.pub_imu.publish(self._encode_imu(self.imu_codec, sample))
            self.published['/gimbal/base_imu'] += 1
        # The truth is for analysis: not built (about 30 us a step) while nobody subscribes.
        if base is not None and self.pub_truth.get_subscription_count() > 0:
            self.pub_truth.publish(self._encode_imu(self.truth_codec, self.imu.truth(t, base)))
            self.published['/sim/base_truth'] += 1

    def _publish_state(self) -> None:
        """Joint state of the current step (effort = the torque applied over the last step),
        then ``/clock``."""
        self.stamp_ns = s_to_ns(self.k * self.dt)
        q, qd = self.encoder.measure(self.x[:2], self.x[2:], self.dt)
        raw = self.js_codec.encode(self.stamp_ns, (float(q[0]), float(q[1])),
                                   (float(qd[0]), float(qd[1])),
                                   (float(self.applied[0]), float(self.applied[1])))
        with self.lock:
            self.torque_fresh = False
        if self.lockstep:
            self.awaiting = True
            self.await_since = time.monotonic()
        self.pub_js.publish(raw)
        self.published['/gimbal/joint_states'] += 1
        if self.pub_clock is not None:
            self.pub_clock.publish(self.clock_codec.encode(self.stamp_ns))
            self.published['/clock'] += 1

    @staticmethod
    def _encode_imu(codec: ImuCodec, sample) -> bytes:
        av, sf = sample.angular_velocity_rad_s, sample.specific_force_m_s2
        return codec.encode(s_to_ns(sample.t_s), quaternion_xyzw(sample.rotation_world_from_base),
                            (float(av[0]), float(av[1]), float(av[2])),
                            (float(sf[0]), float(sf[1]), float(sf[2])))

    def _lockstep_step(self) -> None:
        self.awaiting = False
        if self.finished:
            return
        if self.recorder_present and self.k + 1 - self.recorded_k > \
                self.values['lockstep_window_steps']:
            if not self.blocked_on_recorder:
                self.blocked_on_recorder = True
                self.blocked_since = time.monotonic()
                self.recorder_waits += 1
            return  # _on_recorder_progress (or the tick, if the recorder is gone) resumes
        self.blocked_on_recorder = False
        self._step()

    def _on_recorder_progress(self, msg: Clock) -> None:
        k = int(round((msg.clock.sec + 1e-9 * msg.clock.nanosec) / self.dt))
        self.recorded_k = max(self.recorded_k, k)
        self.recorder_present = not self.recorder_given_up
        if self.blocked_on_recorder:
            self._lockstep_step()

    def _check_recorder(self) -> None:
        """Lockstep: whether a recorder is there to wait for; a vanished one is not waited for."""
        present = self.count_publishers(PROGRESS_TOPIC) > 0 and not self.recorder_given_up
        if present and not self.recorder_present:
            self.get_logger().info('bag recorder present: lockstep keeps within '
                                   f"{self.values['lockstep_window_steps']} steps of it")
        self.recorder_present = present
        if self.blocked_on_recorder:
            waited = time.monotonic() - self.blocked_since
            if not present:
                self.get_logger().warning('the bag recorder is gone: stepping on without it')
                self._lockstep_step()
            elif waited > self.values['recorder_timeout_s']:
                # Never a deadlock: a recorder that takes nothing for this long (it does not
                # receive the joint states) is stepped past, counted, and the run's stream
                # counts then show what it lost.
                self.recorder_timeouts += 1
                self.get_logger().error(
                    f"the bag recorder took no joint state for {self.values['recorder_timeout_s']}"
                    f' s (it has taken up to step {self.recorded_k}, the simulator is at '
                    f'{self.k}): stepping on without waiting for it')
                self.recorder_present = False
                self.recorder_given_up = True
                self.blocked_on_recorder = False
                self._lockstep_step()
            elif waited > 1.0:
                self.throttle.warn('recorder', f'waiting for the bag recorder at step {self.k} '
                                               f'(it has taken up to step {self.recorded_k})')

    def _lockstep_tick(self) -> None:
        """Wall-clock supervision of lockstep: the start-up handshake, the torque timeout and
        the recorder's presence."""
        self._check_recorder()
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
        return (self.pub_js.get_subscription_count() >= self.values['min_subscribers'] and
                self.pub_imu.get_subscription_count() >= self.values['min_imu_subscribers'])

    def _wait_for_peers(self) -> None:
        """Block the stepping thread until ``min_subscribers`` are there, plus ``start_delay_s``."""
        while self.running and not self._peers_ready():
            time.sleep(0.01)
        time.sleep(self.values['start_delay_s'])

    def _realtime_start_tick(self) -> None:
        """``realtime_stepping: executor``: start the step timer once the peers are there."""
        if self.rt_timer is not None or not self._peers_ready():
            return
        if self.rt_ready_since is None:
            self.rt_ready_since = time.monotonic()
        if time.monotonic() - self.rt_ready_since < self.values['start_delay_s']:
            return
        self._publish_initial()  # state 0
        self.rt_t0 = time.perf_counter()
        self.rt_timer = self.create_timer(self.dt, self._realtime_timer_step,
                                          clock=self._wall_clock())

    def _realtime_timer_step(self) -> None:
        """One step per tick. An rcl timer skips the ticks a busy executor missed: each missed
        tick is a step the plant did not take in its slot, counted late (and the schedule
        re-anchored); a step that ends after the next slot is late too."""
        if self.finished:
            return
        self._step()
        lag = time.perf_counter() - (self.rt_t0 + (self.k + 1) * self.dt)
        missed = int(lag / self.dt) if lag > 0 else 0
        self._count_lateness(lag, missed)
        if missed:
            self.rt_t0 += missed * self.dt

    def _count_lateness(self, lag: float, missed: int = 0) -> None:
        """Account the step just taken: late when it ended ``lag`` > 0 s after the next slot
        (``missed`` further slots skipped count as late steps too), invalid when late or
        stale; both stepping paths (thread, executor) count through here."""
        if lag > 0 or self.last_step_stale:
            self.invalid_steps += 1 + missed
        if lag > 0:
            self.overruns += 1 + missed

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
            self._count_lateness(lag)
            if lag > 10 * period:  # a long stall: re-anchor the schedule
                next_deadline = time.perf_counter() + period

    # ------------------------------------------------------------------ diagnostics
    def realtime_validity(self) -> tuple[bool | None, float]:
        """(valid, invalid fraction): steps late or stale (or both) over all steps; valid is
        None in lockstep."""
        fraction = self.invalid_steps / max(self.k, 1)
        if self.lockstep:
            return None, fraction
        return fraction <= self.values['realtime_max_invalid_fraction'], fraction

    def _publish_diagnostics(self) -> None:
        p50, p99 = self.step_period.percentiles(50, 99)
        elapsed = time.monotonic() - self.started_wall
        valid, fraction = self.realtime_validity()
        level = OK if self.lockstep_timeouts == 0 and not self.command_timed_out else WARN
        message = 'command timed out' if self.command_timed_out else 'running'
        if valid is False:
            level = ERROR
            message = (f'real time not held: {100 * fraction:.3f} % of steps late or stale '
                       f"(limit {100 * self.values['realtime_max_invalid_fraction']:.3f} %)")
            if not self.invalid_logged:
                self.invalid_logged = True
                self.get_logger().error(f'{message}: {self.invalid_steps} of {self.k} steps '
                                        f'({self.overruns} late, {self.stale_steps} stale); '
                                        "this run's closed-loop figures are not real-time "
                                        'figures')
        if self.finished:
            message = 'done; ' + message
        stamp = Time(sec=self.stamp_ns // 1_000_000_000, nanosec=self.stamp_ns % 1_000_000_000)
        self.pub_diag.publish(diagnostic_array(
            stamp, 'gimbal_sim: plant', 'gimbal', level, message,
            {'mode': self.values['mode'], 'sim_time_s': f'{self.k * self.dt:.3f}',
             'steps': self.k, 'sim_per_wall': f'{self.k * self.dt / max(elapsed, 1e-9):.3f}',
             'step_period_p50_s': f'{p50:.6f}', 'step_period_p99_s': f'{p99:.6f}',
             'overruns': self.overruns, 'lockstep_timeouts': self.lockstep_timeouts,
             'stale_steps': self.stale_steps, 'invalid_steps': self.invalid_steps,
             'recorder_waits': self.recorder_waits,
             'recorder_timeouts': self.recorder_timeouts,
             'invalid_fraction': f'{fraction:.6f}',
             'valid_realtime': 'n/a' if valid is None else str(valid).lower(),
             'finished': str(self.finished).lower()}))

    def _exit(self) -> None:
        """Shut down once done, after the bag recorder (if any) has taken the last state."""
        if self.lockstep and self.recorder_present and self.recorded_k < self.k and \
                time.monotonic() - self.done_wall < 10.0:
            return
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
