"""The simulator core, ROS-free: the plant on its moving base, the sensors, and one step.

``Simulator.step()`` advances one control period ``dt = 1 / rate_hz`` with the held torque
command (zero-order hold, ``substeps`` RK4 steps of the plant ``x_dot = f(t, x, u)``, paper eq.
(5); the command reaches the joints through the truth's drive, friction and cable of
:mod:`gimbal_sim.joint_world`, and the base may translate), and the outputs of the step are read
from it: the joint state through the encoder model, the base IMU samples through the IMU error
model, and the base truth (for analysis only). What the simulator node adds is transport: messages,
the clock, the lockstep handshake and diagnostics (:mod:`gimbal_sim.sim_node`).

Timing (the same in every path: the node, :mod:`gimbal_loop.closed_loop`, the compiled loop):
at step ``k`` the state is ``x(t_k)``, ``t_k = k dt``; a torque command received before the
step is held over ``[t_k, t_k+1)``; a command older than ``command_timeout_s`` of sim time
(or none yet) gives zero torque; a command beyond the effort limit is clipped to it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from gimbal_model.base_state import BaseState
from gimbal_model.checks import all_finite, require_one_of, require_positive
from gimbal_model.frames import GimbalFrames
from gimbal_model.jit import kernel
from gimbal_model.params import GimbalParams

from .base_motion import BaseMotion, BaseMotionConfig, make_base_motion
from .flight_path import FlightPathConfig, flight_path_kernel
from .encoder import Encoder, EncoderConfig
from .imu import ImuModel, ImuSample
from .imu_config import ImuConfig
from .payload_imu import PayloadImu, PayloadImuConfig
from .joint_world import (CableConfig, DriveConfig, FrictionConfig, JointWorld,
                          integrate_with_joint_world, joint_torque)

#: ``plant_backend`` choices: closed-form Newton-Euler kernels, or Pinocchio.
PLANT_BACKENDS = ('closed_form', 'pinocchio')


class SimulatorConfigError(ValueError):
    """Settings the simulator cannot run (the message names the setting)."""


def _divides(sub_hz: float, rate_hz: float) -> bool:
    """Whether ``rate_hz / sub_hz`` is a whole number >= 1 (``sub_hz`` finite and > 0)."""
    if not (math.isfinite(sub_hz) and sub_hz > 0):
        return False
    ratio = rate_hz / sub_hz
    return abs(ratio - round(ratio)) <= 1e-9 and ratio >= 1


@dataclass(frozen=True)
class SimulatorConfig:
    """Settings of :class:`Simulator` (the node's parameters of the same names).

    Attributes
    ----------
    rate_hz : float
        Control (step) rate (Hz); the joint state rate.
    substeps : int
        RK4 steps per control period.
    plant_backend : str
        One of :data:`PLANT_BACKENDS`.
    command_timeout_s : float
        Sim time without a torque command after which zero torque is applied (s).
    initial_position_rad, initial_velocity_rad_s : tuple (2,)
        Initial joint state ``[azimuth, elevation]`` (rad, rad/s).
    base_motion, imu, encoder
        The base motion and the sensor models.
    flight_path
        Where the vehicle flies (:mod:`gimbal_sim.flight_path`; default: at the origin).
    friction, cable, drive
        The truth's joint elements (:mod:`gimbal_sim.joint_world`; defaults ideal: the URDF's
        friction, no cable, an ideal drive).
    payload_imu
        The IMU on the camera (:mod:`gimbal_sim.payload_imu`; default off).
    monitor_rate_hz : float
        Rate of the truth output for analysis (Hz, stamps on its period: a divisor of
        ``rate_hz``; :class:`gimbal_ros.decimation.StampDecimator`); 0: every step.
    """

    rate_hz: float = 1000.0
    substeps: int = 2
    plant_backend: str = 'closed_form'
    command_timeout_s: float = 0.1
    initial_position_rad: tuple = (0.0, 1.2)
    initial_velocity_rad_s: tuple = (0.0, 0.0)
    base_motion: BaseMotionConfig = field(default_factory=BaseMotionConfig)
    flight_path: FlightPathConfig = field(default_factory=FlightPathConfig)
    imu: ImuConfig = field(default_factory=ImuConfig)
    encoder: EncoderConfig = field(default_factory=EncoderConfig)
    friction: FrictionConfig = field(default_factory=FrictionConfig)
    cable: CableConfig = field(default_factory=CableConfig)
    drive: DriveConfig = field(default_factory=DriveConfig)
    payload_imu: PayloadImuConfig = field(default_factory=PayloadImuConfig)
    monitor_rate_hz: float = 0.0

    def __post_init__(self):
        require_one_of('plant_backend', self.plant_backend, PLANT_BACKENDS, SimulatorConfigError)
        require_positive(self, ('rate_hz',), SimulatorConfigError)
        if self.substeps < 1:
            raise SimulatorConfigError(f'substeps must be >= 1, got {self.substeps}')
        if len(self.initial_position_rad) != 2 or len(self.initial_velocity_rad_s) != 2:
            raise SimulatorConfigError('initial_position_rad and initial_velocity_rad_s need 2 '
                                       'values')
        if not _divides(self.imu.rate_hz, self.rate_hz):
            raise SimulatorConfigError(f'imu.rate_hz ({self.imu.rate_hz}) must divide rate_hz '
                                       f'({self.rate_hz})')
        if self.payload_imu.enabled and not _divides(self.payload_imu.rate_hz, self.rate_hz):
            raise SimulatorConfigError(f'payload_imu.rate_hz ({self.payload_imu.rate_hz}) must '
                                       f'divide rate_hz ({self.rate_hz})')
        if self.monitor_rate_hz != 0 and not _divides(self.monitor_rate_hz, self.rate_hz):
            raise SimulatorConfigError(f'monitor_rate_hz ({self.monitor_rate_hz}) must divide '
                                       f'rate_hz ({self.rate_hz}), or be 0 (every step)')

    @property
    def dt_s(self) -> float:
        """Step (s): ``1 / rate_hz``."""
        return 1.0 / self.rate_hz

    @property
    def imu_decimation(self) -> int:
        """Control steps per IMU sample."""
        return int(round(self.rate_hz / self.imu.rate_hz))


class PinocchioPlant:
    """The plant step on Pinocchio's rigid-body dynamics (:class:`gimbal_model.plant.GimbalPlant`,
    the oracle the closed form is tested against; about 10x the CPU per step)."""

    def __init__(self, params: GimbalParams, motion: BaseMotion | None,
                 world: JointWorld | None = None):
        from gimbal_model.plant import GimbalPlant, PlantParams
        from gimbal_model.truth import TruthModel
        self.world = world = world or JointWorld(params)
        w, state = world.settings, world.state
        self._f = GimbalPlant(PlantParams(
            TruthModel(params), motion, params.effort_limit_nm,
            lambda t, q, qd, tau: joint_torque(w, state, t, q, qd, tau)))
        self._limit = params.effort_limit_nm

    def step(self, t: float, x, u, dt: float, substeps: int) -> np.ndarray:
        """State after one control period ``dt`` (s) from ``x`` at ``t`` with torque ``u``."""
        if substeps < 1:
            raise SimulatorConfigError(f'substeps must be >= 1, got {substeps}')
        u = np.clip(np.asarray(u, dtype=float), -self._limit, self._limit)
        return integrate_with_joint_world(self._f, t, np.asarray(x, dtype=float), u, dt,
                                          substeps, None, self.world.settings, self.world.state)


def make_plant(backend: str, params: GimbalParams, motion: BaseMotion | None,
               world: JointWorld | None = None, substeps: int = 2):
    """The plant step of ``backend`` (one of :data:`PLANT_BACKENDS`): an object with
    ``step(t, x, u, dt, substeps) -> x_next``, on the joint elements ``world`` (default ideal),
    made for ``substeps`` RK4 steps per step. Only the plant asked for is built."""
    if backend == 'closed_form':
        from .compiled_plant import CompiledPlant
        return CompiledPlant(params, motion, world, substeps)
    if backend == 'pinocchio':
        return PinocchioPlant(params, motion, world)
    raise SimulatorConfigError(f'plant_backend must be one of {PLANT_BACKENDS}, got {backend!r}')


@dataclass(frozen=True)
class StepEvents:
    """What happened in one :meth:`Simulator.step` (for the adapter to log)."""

    t_s: float
    torque_nm: np.ndarray
    command_timed_out: bool   #: the command timed out in this step (first zero-torque step)
    diverged: bool            #: the integration went non-finite; the state was held


class Simulator:
    """The gimbal plant on its base, its sensors and the command hold, stepped at ``rate_hz``.

    Parameters
    ----------
    cfg : SimulatorConfig
        Settings.
    params : GimbalParams
        The truth model (what the controller's model is compared against; never shared with
        the controller).
    """

    def __init__(self, cfg: SimulatorConfig, params: GimbalParams):
        self.cfg, self.params = cfg, params
        self.dt = cfg.dt_s
        self.motion = make_base_motion(cfg.base_motion, params.gravity_m_s2, cfg.flight_path)
        self._path = cfg.flight_path.as_array()
        self._pose_every = (0 if cfg.flight_path.profile == 'none' else
                            max(1, int(round(cfg.rate_hz / cfg.flight_path.pose_rate_hz))))
        self._path_kernel = kernel(flight_path_kernel)
        self.joint_world = JointWorld(params, cfg.friction, cfg.cable, cfg.drive)
        self.plant = make_plant(cfg.plant_backend, params, self.motion, self.joint_world,
                                cfg.substeps)
        self.imu = ImuModel(cfg.imu, params.gravity_m_s2, self.motion)
        self.payload_imu = None
        if cfg.payload_imu.enabled:
            camera_rotation = GimbalFrames.from_urdf().camera.rotation
            self.payload_imu = PayloadImu(cfg.payload_imu, camera_rotation, params.gravity_m_s2)
            self._payload_every = int(round(cfg.rate_hz / cfg.payload_imu.rate_hz))
        self.encoder = Encoder(cfg.encoder)
        self._static = BaseState.static()
        self.limit_nm = np.asarray(params.effort_limit_nm, dtype=float)
        self.x = np.array([*cfg.initial_position_rad, *cfg.initial_velocity_rad_s], float)
        self.k = 0
        self.command_nm = np.zeros(2)
        self.command_time_s = None   # sim time of the last valid command
        self.command_timed_out = False
        self.applied_nm = np.zeros(2)   # the torque held over the last step
        self.command_timeout_s = cfg.command_timeout_s

    def warm_up(self) -> None:
        """Run one step of a scratch copy of this simulator, so that every kernel it calls is
        loaded (numba cache or compile) before the first real step: on a busy machine the
        loading took over a second at step 0. This simulator's state is untouched."""
        scratch = Simulator(self.cfg, self.params)
        scratch.imu_due(0)
        scratch.imu_ready(0)
        scratch.joint_measurement()
        scratch.command(np.zeros(2))
        scratch.step()
        scratch.joint_measurement()

    @property
    def t_s(self) -> float:
        """Sim time of the current state (s)."""
        return self.k * self.dt

    def command(self, torque_nm) -> bool:
        """Take a (validated, finite) torque command now; returns True if commands are back
        after a timeout."""
        self.command_nm = np.asarray(torque_nm, dtype=float)
        self.command_time_s = self.t_s
        back, self.command_timed_out = self.command_timed_out, False
        return back

    def held_torque(self, t_s: float) -> tuple[np.ndarray, bool]:
        """``(torque, timed out now)``: the command held at ``t_s``, clipped to the effort
        limit, or zero with no command for more than ``command_timeout_s``."""
        if self.command_time_s is None or t_s - self.command_time_s > self.command_timeout_s:
            started = self.command_time_s is not None and not self.command_timed_out
            self.command_timed_out = self.command_timed_out or started
            return np.zeros(2), started
        return np.clip(self.command_nm, -self.limit_nm, self.limit_nm), False

    def step(self) -> StepEvents:
        """Advance one control period with the held torque (:meth:`held_torque`)."""
        return self.advance(*self.held_torque(self.t_s))

    def advance(self, torque_nm, command_timed_out: bool = False) -> StepEvents:
        """Advance one control period with ``torque_nm`` held (already clipped: what
        :meth:`held_torque` returned). A diverged integration holds the angles at rest rather
        than publish NaN."""
        t = self.t_s
        x_new = self.plant.step(t, self.x, torque_nm, self.dt, self.cfg.substeps)
        diverged = not all_finite(x_new)
        if diverged:
            x_new = np.concatenate((self.x[:2], np.zeros(2)))
        self.x = x_new
        self.applied_nm = torque_nm
        self.k += 1
        return StepEvents(t, torque_nm, command_timed_out, diverged)

    # ------------------------------------------------------------------ outputs
    def base_position(self, t_s: float) -> tuple:
        """``(p, v)`` of the vehicle at ``t_s`` (m, m/s; world), on the flight path."""
        p, v, _ = self._path_kernel(float(t_s), self._path)
        return p, v

    def pose_due(self, k: int) -> bool:
        """Whether step ``k`` is a ``/sim/base_pose`` instant (a flight path is set)."""
        return self._pose_every > 0 and k % self._pose_every == 0

    def base_state(self, t_s: float) -> BaseState:
        """Base attitude, rate and angular acceleration at ``t_s`` (static and upright for
        ``base_motion.profile: none``)."""
        return self._static if self.motion is None else self.motion(t_s)

    def imu_due(self, k: int) -> BaseState | None:
        """Sample the IMU if step ``k`` is an IMU instant; returns the base truth sampled
        (``None`` between samples). Read the outputs with :meth:`imu_ready`."""
        if k % self.cfg.imu_decimation:
            return None
        base = self.base_state(k * self.dt)
        self.imu.measure(k * self.dt, base)
        return base

    def imu_ready(self, k: int) -> list[ImuSample]:
        """IMU samples whose output time (validity plus latency) has come at step ``k``."""
        return self.imu.pop_ready(k * self.dt)

    def payload_imu_ready(self, k: int) -> list[ImuSample]:
        """Payload IMU samples at step ``k`` (call with the state of step ``k``): sampled if
        ``k`` is one of its instants, and those whose output time has come (none when
        ``payload_imu.enabled`` is false)."""
        if self.payload_imu is None:
            return []
        t = k * self.dt
        if k % self._payload_every == 0:
            self.payload_imu.measure(t, self.x[:2], self.x[2:], self.base_state(t))
        return self.payload_imu.pop_ready(t)

    def base_truth(self, k: int, base: BaseState) -> ImuSample:
        """The true base motion as an ideal IMU sample (analysis only)."""
        return self.imu.truth(k * self.dt, base)

    def joint_measurement(self) -> tuple[np.ndarray, np.ndarray]:
        """Encoder output ``(q, q_dot)`` of the current state (call once per step)."""
        return self.encoder.measure(self.x[:2], self.x[2:], self.dt)
