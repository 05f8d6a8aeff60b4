"""What acts at the joints besides rigid-body dynamics, on the truth side: friction, the cable
harness and the drive electronics (the simulator's ``friction.*``, ``cable.*`` and ``drive.*``
parameters).

The controller never sees these: it keeps its own nominal Coulomb + viscous model (the URDF's),
which is wrong as soon as the world is not ``ideal``. Every element's ideal setting gives
exactly the joint torque the plant had before this module existed (``tests/test_joint_world.py``).

The joint torque entering the rigid-body dynamics ``D q_ddot + bias = tau_joint`` (eq. (5)) is

    tau_joint = tau_drive(t, q) - F(q, q_dot) - tau_cable(q)

evaluated at every integrator stage. Elements with memory (the current loop, LuGre bristles, the
cable hysteresis) keep their state in a small array that :func:`begin_substep` and
:func:`end_substep` update around each RK4 substep; inside a substep each is written in closed
form of the stage's time or displacement from the substep's start (an exponential integrator:
exact for a constant input, a constant rate or a monotone displacement, and never stiff, however
stiff the bristles).

Friction models (``friction.model``):

* ``nominal``: the URDF's ``F = F_c tanh(q_dot / v_s) + b q_dot`` (the controller's own form).
* ``stribeck``: ``F = g(q_dot) tanh(q_dot / v_s) + b q_dot``, the Stribeck curve
  ``g(v) = F_c + (F_s - F_c) exp(-(v / v_st)^2)``: breakaway torque ``F_s`` above the Coulomb
  level (Armstrong-Helouvry, Dupont, Canudas de Wit, Automatica 30(7), 1994).
* ``lugre``: the LuGre bristle model (Canudas de Wit, Olsson, Astrom, Lischinsky, IEEE TAC
  40(3), 1995): ``z_dot = v - sigma0 |v| z / g(v)``, ``F = sigma0 z + sigma1 z_dot + b v``. Its
  steady state at constant ``v`` is ``z = g(v) sgn(v) / sigma0``, ``F = g(v) sgn(v) + b v``: the
  Stribeck curve; below breakaway it sticks as a spring of stiffness ``sigma0``. Written in the
  displacement ``d = q - q_start`` of the substep with ``s = sgn(d)``:
  ``z(d) = s g / sigma0 + (z_0 - s g / sigma0) exp(-sigma0 |d| / g)`` (exact for monotone
  motion at constant ``g``).

Cable harness (azimuth): ``tau_cable = k (q_az - q_n) + h`` with a Dahl-type hysteresis torque
``dh/dq = (1 - s h / H) H / q_h``, i.e. ``h(d) = s H + (h_0 - s H) exp(-|d| / q_h)``: it rises to
``+-H`` within a few ``q_h`` of travel and keeps its value when the motion stops.

Drive (per joint): the command ``u`` (already clipped at the effort limit) is quantized by the
DAC over ``[-limit, limit]`` with ``2^bits`` levels, ``u_q = step round(u / step)``, reaches the
motor through the current loop, a first-order lag ``T i_dot + i = u_q`` (exact over the
zero-order-held substep: ``i(t) = u_q + (i_0 - u_q) exp(-(t - t_0) / T)``), is clipped at the
current limit, scaled by the torque-constant error ``(1 + e_Kt)`` and summed with the cogging and
torque ripple ``A sin(n q + phi)`` (``n`` periods per revolution of the direct-drive motor).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gimbal_model.checks import require_one_of, require_positive
from gimbal_model.integrators import rk4_step
from gimbal_model.jit import jitable
from gimbal_model.params import GimbalParams

#: ``friction.model`` choices.
FRICTION_MODELS = ('nominal', 'stribeck', 'lugre')
FRICTION_NOMINAL, FRICTION_STRIBECK, FRICTION_LUGRE = range(3)

# Layout of the settings array of :meth:`JointWorld.settings` (offsets; per-joint blocks are 2).
W_MODEL, W_FC, W_FS, W_VST, W_B, W_VS, W_SIGMA0, W_SIGMA1 = 0, 1, 3, 5, 7, 9, 10, 12
W_CABLE_K, W_CABLE_NEUTRAL, W_CABLE_H, W_CABLE_ANGLE = 14, 15, 16, 17
W_DRIVE_TAU, W_KT, W_RIPPLE_A, W_RIPPLE_N, W_RIPPLE_PHI, W_DAC_STEP, W_I_LIMIT = (
    18, 19, 21, 23, 25, 27, 29)
W_SIZE = 31
# Layout of the state array: substep start time, current (torque units), angles at the
# substep start, cable hysteresis torque, bristle deflection.
S_T0, S_CURRENT, S_Q0, S_H0, S_Z0 = 0, 1, 3, 5, 6
S_SIZE = 8


class JointWorldError(ValueError):
    """Invalid friction, cable or drive settings (the message names the setting)."""


def _pair(name: str, v, minimum: float = -math.inf) -> tuple:
    v = tuple(float(a) for a in (v if np.ndim(v) else (v, v)))
    if len(v) != 2 or not all(math.isfinite(a) and a >= minimum for a in v):
        raise JointWorldError(f'{name} needs 2 finite values [azimuth, elevation] >= {minimum}, '
                              f'got {list(v)}')
    return v


@dataclass(frozen=True)
class FrictionConfig:
    """Truth friction per joint ``[azimuth, elevation]`` (``friction.*``).

    ``model: nominal`` uses the URDF's Coulomb and viscous levels (today's world) and ignores
    the rest. Levels in N m, rates in rad/s, stiffness in N m/rad, damping in N m s/rad.
    """

    model: str = 'nominal'
    coulomb_nm: tuple = (0.04, 0.04)
    static_nm: tuple = (0.04, 0.04)
    stribeck_velocity_rad_s: tuple = (0.01, 0.01)
    viscous_nm_s_rad: tuple = (0.01, 0.01)
    bristle_stiffness_nm_rad: tuple = (2000.0, 2000.0)
    bristle_damping_nm_s_rad: tuple = (2.0, 2.0)

    def __post_init__(self):
        require_one_of('friction.model', self.model, FRICTION_MODELS, JointWorldError)
        fc = _pair('friction.coulomb_nm', self.coulomb_nm, 0.0)
        fs = _pair('friction.static_nm', self.static_nm, 0.0)
        if any(s < c for s, c in zip(fs, fc)):
            raise JointWorldError(f'friction.static_nm {list(fs)} must be >= friction.coulomb_nm '
                                  f'{list(fc)} (breakaway is above the sliding level)')
        _pair('friction.viscous_nm_s_rad', self.viscous_nm_s_rad, 0.0)
        _pair('friction.bristle_damping_nm_s_rad', self.bristle_damping_nm_s_rad, 0.0)
        for name in ('stribeck_velocity_rad_s', 'bristle_stiffness_nm_rad'):
            if min(_pair(f'friction.{name}', getattr(self, name), 0.0)) <= 0.0:
                raise JointWorldError(f'friction.{name} must be > 0')
        if self.model == 'lugre' and min(fc) <= 0.0:
            raise JointWorldError('friction.model lugre needs friction.coulomb_nm > 0')


@dataclass(frozen=True)
class CableConfig:
    """Cable harness across the azimuth joint (``cable.*``): spring and hysteresis."""

    stiffness_nm_rad: float = 0.0
    neutral_rad: float = 0.0
    hysteresis_nm: float = 0.0
    hysteresis_angle_rad: float = 0.02

    def __post_init__(self):
        require_positive(self, ('stiffness_nm_rad', 'hysteresis_nm'), JointWorldError,
                         allow_zero=True, prefix='cable.')
        require_positive(self, ('hysteresis_angle_rad',), JointWorldError, prefix='cable.')
        if not math.isfinite(self.neutral_rad):
            raise JointWorldError(f'cable.neutral_rad must be finite, got {self.neutral_rad}')


@dataclass(frozen=True)
class DriveConfig:
    """Drive electronics per joint (``drive.*``): current loop, torque constant, ripple, DAC,
    current limit. ``current_limit_nm`` 0 means none (only the effort limit)."""

    current_loop_time_constant_s: float = 0.0
    torque_constant_error: tuple = (0.0, 0.0)
    ripple_amplitude_nm: tuple = (0.0, 0.0)
    ripple_periods_per_rev: tuple = (0.0, 0.0)
    ripple_phase_rad: tuple = (0.0, 0.0)
    dac_bits: int = 0
    current_limit_nm: tuple = (0.0, 0.0)

    def __post_init__(self):
        t = self.current_loop_time_constant_s
        if not (math.isfinite(t) and 0.0 <= t <= 1.0):
            raise JointWorldError(f'drive.current_loop_time_constant_s must be in [0, 1] s, '
                                  f'got {t}')
        if min(_pair('drive.torque_constant_error', self.torque_constant_error)) <= -1.0:
            raise JointWorldError('drive.torque_constant_error must be > -1')
        _pair('drive.ripple_amplitude_nm', self.ripple_amplitude_nm, 0.0)
        _pair('drive.ripple_periods_per_rev', self.ripple_periods_per_rev, 0.0)
        _pair('drive.ripple_phase_rad', self.ripple_phase_rad)
        _pair('drive.current_limit_nm', self.current_limit_nm, 0.0)
        if not (0 <= int(self.dac_bits) <= 32):
            raise JointWorldError(f'drive.dac_bits must be in [0, 32], got {self.dac_bits}')


class JointWorld:
    """Settings and state arrays of the joint elements for one truth model.

    Parameters
    ----------
    params : GimbalParams
        The truth model (its friction for ``friction.model: nominal``, its effort limit for the
        DAC range).
    friction, cable, drive : configs
        The elements (defaults: today's ideal world).
    """

    def __init__(self, params: GimbalParams, friction: FrictionConfig | None = None,
                 cable: CableConfig | None = None, drive: DriveConfig | None = None):
        friction, cable = friction or FrictionConfig(), cable or CableConfig()
        drive = drive or DriveConfig()
        w = np.zeros(W_SIZE)
        code = FRICTION_MODELS.index(friction.model)
        w[W_MODEL] = code
        if code == FRICTION_NOMINAL:
            w[W_FC:W_FC + 2] = params.coulomb_friction_nm
            w[W_FS:W_FS + 2] = params.coulomb_friction_nm
            w[W_B:W_B + 2] = params.viscous_friction_nm_s_rad
        else:
            w[W_FC:W_FC + 2] = friction.coulomb_nm
            w[W_FS:W_FS + 2] = friction.static_nm
            w[W_B:W_B + 2] = friction.viscous_nm_s_rad
        w[W_VST:W_VST + 2] = friction.stribeck_velocity_rad_s
        w[W_VS] = params.friction_smoothing_rad_s
        w[W_SIGMA0:W_SIGMA0 + 2] = friction.bristle_stiffness_nm_rad
        w[W_SIGMA1:W_SIGMA1 + 2] = friction.bristle_damping_nm_s_rad
        w[W_CABLE_K], w[W_CABLE_NEUTRAL] = cable.stiffness_nm_rad, cable.neutral_rad
        w[W_CABLE_H], w[W_CABLE_ANGLE] = cable.hysteresis_nm, cable.hysteresis_angle_rad
        w[W_DRIVE_TAU] = drive.current_loop_time_constant_s
        w[W_KT:W_KT + 2] = 1.0 + np.asarray(drive.torque_constant_error, dtype=float)
        w[W_RIPPLE_A:W_RIPPLE_A + 2] = drive.ripple_amplitude_nm
        w[W_RIPPLE_N:W_RIPPLE_N + 2] = drive.ripple_periods_per_rev
        w[W_RIPPLE_PHI:W_RIPPLE_PHI + 2] = drive.ripple_phase_rad
        limit = np.asarray(params.effort_limit_nm, dtype=float)
        w[W_DAC_STEP:W_DAC_STEP + 2] = (2.0 * limit / 2.0 ** int(drive.dac_bits)
                                        if drive.dac_bits else 0.0)
        i_lim = np.asarray(drive.current_limit_nm, dtype=float)
        w[W_I_LIMIT:W_I_LIMIT + 2] = np.where(i_lim > 0.0, i_lim, np.inf)
        w.setflags(write=False)
        self.settings = w
        self.state = np.zeros(S_SIZE)
        self.friction, self.cable, self.drive = friction, cable, drive


# --------------------------------------------------------------------------------- kernels
@jitable
def stribeck_level(w, i: int, v: float) -> float:
    """``g(v) = F_c + (F_s - F_c) exp(-(v / v_st)^2)`` of joint ``i`` (N m)."""
    fc = w[W_FC + i]
    x = v / w[W_VST + i]
    return fc + (w[W_FS + i] - fc) * math.exp(-x * x)


@jitable
def bristle_deflection(w, i: int, z0: float, d: float, v: float) -> float:
    """LuGre bristle deflection ``z`` (rad) after a displacement ``d`` (rad) from ``z0`` at the
    rate ``v``: ``s g / sigma0 + (z0 - s g / sigma0) exp(-sigma0 |d| / g)``, ``s = sgn(d)``."""
    if d == 0.0:
        return z0
    return _bristle_deflection_at(w, i, z0, d, stribeck_level(w, i, v))


@jitable
def _bristle_deflection_at(w, i: int, z0: float, d: float, g: float) -> float:
    """:func:`bristle_deflection` for the Stribeck level ``g`` at the rate (``d != 0``)."""
    sigma0 = w[W_SIGMA0 + i]
    zs = math.copysign(g / sigma0, d)
    return zs + (z0 - zs) * math.exp(-sigma0 * abs(d) / g)


@jitable
def joint_friction(w, state, i: int, q_i: float, v: float) -> float:
    """Friction torque of joint ``i`` (N m) at angle ``q_i`` (rad) and rate ``v`` (rad/s)."""
    model = w[W_MODEL]
    if model == FRICTION_NOMINAL:
        return w[W_FC + i] * math.tanh(v / w[W_VS]) + w[W_B + i] * v
    g = stribeck_level(w, i, v)
    if model == FRICTION_STRIBECK:
        return g * math.tanh(v / w[W_VS]) + w[W_B + i] * v
    sigma0 = w[W_SIGMA0 + i]
    d = q_i - state[S_Q0 + i]
    z = state[S_Z0 + i] if d == 0.0 else _bristle_deflection_at(w, i, state[S_Z0 + i], d, g)
    z_dot = v - sigma0 * abs(v) * z / g
    return sigma0 * z + w[W_SIGMA1 + i] * z_dot + w[W_B + i] * v


@jitable
def friction_torque(w, state, q, qd) -> tuple:
    """Friction torque ``(F_az, F_el)`` (N m) at joint angles ``q`` and rates ``qd``."""
    return (joint_friction(w, state, 0, q[0], qd[0]), joint_friction(w, state, 1, q[1], qd[1]))


@jitable
def cable_hysteresis(w, h0: float, d: float) -> float:
    """Cable hysteresis torque (N m) after a displacement ``d`` (rad) from ``h0``."""
    if d == 0.0 or w[W_CABLE_H] == 0.0:
        return h0
    hs = math.copysign(w[W_CABLE_H], d)
    return hs + (h0 - hs) * math.exp(-abs(d) / w[W_CABLE_ANGLE])


@jitable
def cable_torque(w, state, q_az: float) -> float:
    """Cable torque opposing the azimuth joint (N m): spring about neutral plus hysteresis."""
    return (w[W_CABLE_K] * (q_az - w[W_CABLE_NEUTRAL])
            + cable_hysteresis(w, state[S_H0], q_az - state[S_Q0]))


@jitable
def drive_decay(w, state, t: float) -> float:
    """``exp(-(t - t0) / tau)`` of the current loop at ``t`` since the substep's start ``t0``
    (0 for an ideal drive, ``tau = 0``): one factor for both joints."""
    tau = w[W_DRIVE_TAU]
    return 0.0 if tau == 0.0 else math.exp(-(t - state[S_T0]) / tau)


@jitable
def drive_current(w, state, i: int, u: float, decay: float) -> float:
    """Current-loop output of joint ``i`` (torque units, N m) for the held command ``u`` (N m,
    clipped at the effort limit) through the DAC, ``decay`` (:func:`drive_decay`) after the
    substep's start: the first-order lag ``u_q + (i_0 - u_q) exp(-(t - t0) / tau)``."""
    uq = quantize_command(w, i, u)
    if decay == 0.0:
        return uq
    return uq + (state[S_CURRENT + i] - uq) * decay


@jitable
def joint_drive(w, state, i: int, decay: float, q_i: float, u_i: float) -> float:
    """Motor torque of joint ``i`` (N m) for the held command ``u_i``, ``decay``
    (:func:`drive_decay`) after the substep's start: the current loop, the current limit, the
    torque constant and the ripple at angle ``q_i``."""
    lim = w[W_I_LIMIT + i]
    cur = min(max(drive_current(w, state, i, u_i, decay), -lim), lim)
    amp = w[W_RIPPLE_A + i]
    if amp == 0.0:
        return cur * w[W_KT + i]
    return cur * w[W_KT + i] + amp * math.sin(w[W_RIPPLE_N + i] * q_i + w[W_RIPPLE_PHI + i])


@jitable
def joint_torque(w, state, t: float, q, qd, u) -> tuple:
    """Net joint torque ``tau_drive - F - tau_cable`` (N m) at one integrator stage, for the
    held command ``u`` (N m, clipped at the effort limit)."""
    decay = drive_decay(w, state, t)
    az = (joint_drive(w, state, 0, decay, q[0], u[0]) - joint_friction(w, state, 0, q[0], qd[0])
          - cable_torque(w, state, q[0]))
    el = joint_drive(w, state, 1, decay, q[1], u[1]) - joint_friction(w, state, 1, q[1], qd[1])
    return az, el


@jitable
def quantize_command(w, i: int, u: float) -> float:
    """The DAC's output for command ``u`` (N m) of joint ``i`` (``u`` itself if ideal)."""
    step = w[W_DAC_STEP + i]
    return u if step == 0.0 else step * math.floor(u / step + 0.5)


@jitable
def begin_substep(state, t: float, x) -> None:
    """Anchor the closed forms at the substep's start time ``t`` and angles ``x[:2]``."""
    state[S_T0] = t
    state[S_Q0] = x[0]
    state[S_Q0 + 1] = x[1]


@jitable
def end_substep(w, state, t: float, x, u) -> None:
    """Carry the elements' memory to the substep's end (time ``t``, state ``x``, command ``u``)."""
    decay = drive_decay(w, state, t)
    for i in range(2):
        state[S_CURRENT + i] = drive_current(w, state, i, u[i], decay)
        if w[W_MODEL] == FRICTION_LUGRE:
            state[S_Z0 + i] = bristle_deflection(w, i, state[S_Z0 + i], x[i] - state[S_Q0 + i],
                                                 x[2 + i])
    state[S_H0] = cable_hysteresis(w, state[S_H0], x[0] - state[S_Q0])


@jitable
def integrate_with_joint_world(f, t: float, x, u, dt: float, substeps: int, params, w, state):
    """``x(t + dt)``: ``substeps`` RK4 steps of ``f(t, x, u, params)`` (whose joint torque is
    :func:`joint_torque` on ``w``, ``state``), the elements' memory carried across each."""
    h = dt / substeps
    for i in range(substeps):
        ti = t + i * h
        begin_substep(state, ti, x)
        x = rk4_step(f, ti, x, u, h, params)
        end_substep(w, state, ti + h, x, u)
    return x
