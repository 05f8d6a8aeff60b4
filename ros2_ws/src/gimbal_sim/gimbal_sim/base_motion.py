"""Prescribed base (aircraft) attitude motion with consistent attitude, rate and acceleration.

Every profile produces ZYX Euler angles ``e = [roll, pitch, yaw]`` with their first and second
time derivatives analytically, so that ``R_WB = Rz(yaw) Ry(pitch) Rx(roll)``, the body rate
``omega_B = E(e) e_dot`` and ``omega_dot_B = E_dot e_dot + E e_ddot`` are mutually consistent
(the acceleration is the exact derivative of the rate).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from gimbal_model.base_state import BaseState
from gimbal_model.checks import require_finite_values, require_one_of, require_positive
from gimbal_model.jit import fixed_type_kernel, jitable
from gimbal_model.rotations import euler_zyx_matrix, zyx_from_trig_into

from .flight_path import FlightPathConfig, flight_path_kernel, path_attitude_kernel

PROFILES = ('none', 'sinusoid', 'shake', 'random_swing', 'aircraft', 'recorded')
#: Integer code of each profile in the kernels (index in :data:`PROFILES`).
PROFILE_CODES = {name: i for i, name in enumerate(PROFILES)}
#: The kernels' profile codes by name (numba compiles the comparisons to constants).
PROFILE_NONE, PROFILE_SINUSOID, PROFILE_SHAKE, PROFILE_RANDOM_SWING, PROFILE_AIRCRAFT, \
    PROFILE_RECORDED = (PROFILE_CODES[p] for p in PROFILES)


class BaseMotionError(ValueError):
    """Invalid base-motion settings."""


@jitable
def body_rate_from_trig(cr: float, sr: float, cp: float, sp: float, e_dot, e_ddot) -> tuple:
    """``omega_B = E(e) e_dot`` and its exact time derivative ``E_dot e_dot + E e_ddot``, as
    two 3-tuples, from the cosines and sines of roll and pitch.

    ZYX Euler angles: ``E = [[1, 0, -sp], [0, cr, sr cp], [0, -sr, cr cp]]`` (rows give
    ``p, q, r`` of the body rate); written out in scalars (called at every integrator stage).
    """
    rd, pd, yd = float(e_dot[0]), float(e_dot[1]), float(e_dot[2])
    rdd, pdd, ydd = float(e_ddot[0]), float(e_ddot[1]), float(e_ddot[2])
    omega = (rd - sp * yd, cr * pd + sr * cp * yd, -sr * pd + cr * cp * yd)
    omega_dot = (
        rdd - sp * ydd - cp * pd * yd,
        cr * pdd + sr * cp * ydd - sr * rd * pd + (cr * rd * cp - sr * sp * pd) * yd,
        -sr * pdd + cr * cp * ydd - cr * rd * pd + (-sr * rd * cp - cr * sp * pd) * yd)
    return omega, omega_dot


@dataclass(frozen=True)
class SumOfSines:
    """Per-axis sum of sinusoids ``sum_k A_k sin(2 pi f_k t + phi_k)`` (3 axes), exact derivatives.

    Attributes ``amplitude_rad``, ``frequency_hz``, ``phase_rad``: arrays (3, K).
    """

    amplitude_rad: np.ndarray
    frequency_hz: np.ndarray
    phase_rad: np.ndarray
    _w: np.ndarray = field(init=False, repr=False, compare=False)
    _aw: np.ndarray = field(init=False, repr=False, compare=False)
    _aww: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        w = 2.0 * math.pi * np.asarray(self.frequency_hz, dtype=float)
        a = np.asarray(self.amplitude_rad, dtype=float)
        object.__setattr__(self, 'amplitude_rad', a)
        object.__setattr__(self, 'phase_rad', np.asarray(self.phase_rad, dtype=float))
        object.__setattr__(self, '_w', w)
        object.__setattr__(self, '_aw', a * w)
        object.__setattr__(self, '_aww', a * w * w)

    def kernel_arrays(self) -> tuple:
        """The arguments after ``t`` of :func:`sum_of_sines`: ``A`` (rad), ``w`` (rad/s),
        ``A w``, ``A w^2`` and the phase (rad), each (3, K), the products formed once."""
        return self.amplitude_rad, self._w, self._aw, self._aww, self.phase_rad


@jitable
def smoothstep5(x: float) -> tuple:
    """Quintic smoothstep ``10 x^3 - 15 x^4 + 6 x^5`` on [0, 1] (C2), with its two derivatives."""
    if x <= 0.0:
        return 0.0, 0.0, 0.0
    if x >= 1.0:
        return 1.0, 0.0, 0.0
    return (10 * x ** 3 - 15 * x ** 4 + 6 * x ** 5, 30 * x ** 2 - 60 * x ** 3 + 30 * x ** 4,
            60 * x - 180 * x ** 2 + 120 * x ** 3)


@jitable
def smooth_window(t: float, start: float, stop: float, ramp: float):
    """Quintic smoothstep window (1 between ramps), with first and second derivatives."""
    up, upd, updd = smoothstep5((t - start) / ramp)
    dn, dnd, dndd = smoothstep5((stop - t) / ramp)
    # w = up * dn; d/dt of dn's argument is -1/ramp.
    w = up * dn
    wd = (upd * dn - up * dnd) / ramp
    wdd = (updd * dn - 2 * upd * dnd + up * dndd) / ramp ** 2
    return w, wd, wdd


@jitable
def sum_of_sines(t: float, amplitude, omega, amp_omega, amp_omega2, phase) -> tuple:
    """``e_i = sum_k A_ik sin(w_ik t + phi_ik)`` and its two derivatives, each (3,).

    All arguments (3, K): amplitude (rad), angular frequency (rad/s), ``A w``, ``A w^2``, phase.
    """
    arg = omega * t + phase
    s, c = np.sin(arg), np.cos(arg)
    if amplitude.shape[1] == 1:
        return amplitude[:, 0] * s[:, 0], amp_omega[:, 0] * c[:, 0], -amp_omega2[:, 0] * s[:, 0]
    return (np.sum(amplitude * s, axis=1), np.sum(amp_omega * c, axis=1),
            -np.sum(amp_omega2 * s, axis=1))


#: Offsets in the ``window`` array of :func:`shaped_euler`.
_W_START, _W_STOP, _W_RAMP, _W_BANK, _W_HEADING, _W_M_START, _W_M_DURATION, _W_GRAVITY = \
    range(8)

#: Rows of the ``sums`` array of :func:`motion_sums` and :func:`base_state_from_sums`.
SUM_E, SUM_E_DOT, SUM_E_DDOT, SUM_VIBRATION = range(4)


@jitable
def shaped_euler(t: float, profile_code: int, sums, window) -> tuple:
    """``(e, e_dot, e_ddot)`` of a profile (:data:`PROFILE_CODES`), ZYX Euler angles (rad), each
    a 3-tuple, from the raw sums of its attitude sines at ``t`` (rows :data:`SUM_E`,
    :data:`SUM_E_DOT`, :data:`SUM_E_DDOT` of ``sums``).

    ``shake``: the sines under a quintic window; ``aircraft``: the sines plus a bank pulse and a
    heading change (smooth windows); ``window`` holds start, stop, ramp, bank, heading change,
    manoeuvre start and duration (s, rad).
    """
    e = (sums[SUM_E, 0], sums[SUM_E, 1], sums[SUM_E, 2])
    ed = (sums[SUM_E_DOT, 0], sums[SUM_E_DOT, 1], sums[SUM_E_DOT, 2])
    edd = (sums[SUM_E_DDOT, 0], sums[SUM_E_DDOT, 1], sums[SUM_E_DDOT, 2])
    if profile_code == PROFILE_NONE:
        z = (0.0, 0.0, 0.0)
        return z, z, z
    if profile_code == PROFILE_SHAKE:
        w, wd, wdd = smooth_window(t, window[_W_START], window[_W_STOP], window[_W_RAMP])
        return ((w * e[0], w * e[1], w * e[2]),
                (wd * e[0] + w * ed[0], wd * e[1] + w * ed[1], wd * e[2] + w * ed[2]),
                (wdd * e[0] + 2 * wd * ed[0] + w * edd[0], wdd * e[1] + 2 * wd * ed[1]
                 + w * edd[1], wdd * e[2] + 2 * wd * ed[2] + w * edd[2]))
    if profile_code == PROFILE_AIRCRAFT:
        m_start, m_dur = window[_W_M_START], window[_W_M_DURATION]
        m, md, mdd = smooth_window(t, m_start, m_start + m_dur, 0.25 * m_dur)
        h, hd, hdd = smooth_window(t, m_start, 1e12, m_dur)
        bank, heading = window[_W_BANK], window[_W_HEADING]
        return ((e[0] + bank * m, e[1], e[2] + heading * h),
                (ed[0] + bank * md, ed[1], ed[2] + heading * hd),
                (edd[0] + bank * mdd, edd[1], edd[2] + heading * hdd))
    return e, ed, edd


class BaseMotionArgs(NamedTuple):
    """The arguments after ``t`` of :func:`base_state_kernel` (numba takes named tuples).

    ``amplitude .. phase``: the attitude sines of :func:`sum_of_sines`, each (3, K); ``window``:
    see :func:`shaped_euler`; ``vib_*``: the translational vibration sines (3, K_v) of
    :func:`motion_sums` (m/s^2, rad/s, rad; base frame); ``rec_*``: the table of a
    ``recorded`` profile (:mod:`gimbal_sim.recorded_motion`): its step (s, (1,)), ``R_WB``
    (M, 3, 3), ``omega_B``, ``omega_dot_B`` and ``a_W`` (M, 3); empty for the other profiles;
    ``path``: the flight path (:meth:`gimbal_sim.flight_path.FlightPathConfig.as_array`), whose
    acceleration adds to the base's.
    """

    code: int
    amplitude: np.ndarray
    omega: np.ndarray
    amp_omega: np.ndarray
    amp_omega2: np.ndarray
    phase: np.ndarray
    window: np.ndarray
    vib_amplitude: np.ndarray
    vib_omega: np.ndarray
    vib_phase: np.ndarray
    rec_step: np.ndarray
    rec_rot: np.ndarray
    rec_omega: np.ndarray
    rec_omega_dot: np.ndarray
    rec_accel: np.ndarray
    path: np.ndarray


@jitable
def recorded_state_kernel(t: float, args) -> tuple:
    """``(R_WB, omega_B, omega_dot_B, a_W)`` of the ``recorded`` table at ``t`` (s): the table
    row at a grid instant, linear between rows, the last attitude at rest after the end."""
    n = args.rec_rot.shape[0]
    x = t / args.rec_step[0]
    i = int(math.floor(x + 1e-6))
    if i >= n - 1:
        j = n - 1
        if x - j < 1e-6:
            return (args.rec_rot[j].copy(), args.rec_omega[j].copy(),
                    args.rec_omega_dot[j].copy(), args.rec_accel[j].copy())
        return args.rec_rot[j].copy(), np.zeros(3), np.zeros(3), np.zeros(3)
    if i < 0:
        i = 0
    frac = x - i
    if frac < 1e-6:
        return (args.rec_rot[i].copy(), args.rec_omega[i].copy(), args.rec_omega_dot[i].copy(),
                args.rec_accel[i].copy())
    a, b = 1.0 - frac, frac
    return (a * args.rec_rot[i] + b * args.rec_rot[i + 1],
            a * args.rec_omega[i] + b * args.rec_omega[i + 1],
            a * args.rec_omega_dot[i] + b * args.rec_omega_dot[i + 1],
            a * args.rec_accel[i] + b * args.rec_accel[i + 1])


@jitable
def motion_sums(t: float, args, sums) -> None:
    """The sums of sines of :class:`BaseMotionArgs` at ``t`` (s), written into ``sums`` (4, 3).

    Rows (:data:`SUM_E` ...): the attitude sines ``e_i = sum_k A_ik sin(w_ik t + phi_ik)``
    (rad), their first and second derivatives, and the translational vibration
    ``a_i = sum_k V_ik sin(v_ik t + psi_ik)`` (m/s^2, base frame). Loops, no temporaries (called
    at every integrator stage that :mod:`gimbal_sim.base_stages` does not serve).
    """
    for i in range(3):
        e = ed = edd = 0.0
        for k in range(args.amplitude.shape[1]):
            th = args.omega[i, k] * t + args.phase[i, k]
            s, c = math.sin(th), math.cos(th)
            e += args.amplitude[i, k] * s
            ed += args.amp_omega[i, k] * c
            edd -= args.amp_omega2[i, k] * s
        acc = 0.0
        for k in range(args.vib_amplitude.shape[1]):
            acc += args.vib_amplitude[i, k] * math.sin(args.vib_omega[i, k] * t
                                                       + args.vib_phase[i, k])
        sums[SUM_E, i], sums[SUM_E_DOT, i], sums[SUM_E_DDOT, i] = e, ed, edd
        sums[SUM_VIBRATION, i] = acc


@jitable
def base_state_from_sums(t: float, args, sums, rot, omega, omega_dot) -> tuple:
    """:func:`base_state_kernel` at ``t`` (s) from the sums of sines at ``t``
    (:func:`motion_sums`, or the stage table's rotated sums): ``R_WB``, ``omega_B`` and
    ``omega_dot_B`` are written into ``rot`` (3, 3), ``omega`` and ``omega_dot`` (3,), ``a_W`` is
    returned as a 3-tuple (no allocation but on a coordinated flight path)."""
    if args.code == PROFILE_RECORDED:
        r, w, wd, rec_a = recorded_state_kernel(t, args)
        rot[:, :] = r
        omega[:] = w
        omega_dot[:] = wd
        return translation_from_sums(t, args.code, args.window, args.path,
                                     args.vib_amplitude.shape[1] > 0, sums, rot, 0.0,
                                     rec_a[0], rec_a[1], rec_a[2])
    return state_from_sums(t, args.code, args.window, args.path, args.vib_amplitude.shape[1] > 0,
                           sums, rot, omega, omega_dot)


@jitable
def state_from_sums(t: float, code: int, window, path, vibrates: bool, sums, rot, omega,
                    omega_dot) -> tuple:
    """:func:`base_state_from_sums` of a profile other than ``recorded``, on the few arrays it
    reads (the per-stage form: numba reference-counts each array of a tuple it passes on)."""
    e, ed, edd = shaped_euler(t, code, sums, window)
    cr, sr, cp, sp = math.cos(e[0]), math.sin(e[0]), math.cos(e[1]), math.sin(e[1])
    w, wd = body_rate_from_trig(cr, sr, cp, sp, ed, edd)
    zyx_from_trig_into(rot, cr, sr, cp, sp, math.cos(e[2]), math.sin(e[2]))
    omega[0], omega[1], omega[2] = w
    omega_dot[0], omega_dot[1], omega_dot[2] = wd
    if path[7] != 0.0:  # a coordinated path: the profile rides on its attitude
        psi, phi, turn = path_attitude_kernel(t, path, window[_W_GRAVITY])
        c = np.array([0.0, math.sin(phi) * turn, math.cos(phi) * turn])  # Rx(phi)^T W e3
        c_b = rot.T @ c
        w_p = omega.copy()
        omega += c_b
        omega_dot -= np.cross(w_p, c_b)
        rot[:, :] = euler_zyx_matrix(phi, 0.0, psi) @ rot
    return translation_from_sums(t, code, window, path, vibrates, sums, rot, e[2], 0.0, 0.0, 0.0)


@jitable
def translation_from_sums(t: float, code: int, window, path, vibrates: bool, sums, rot,
                          yaw: float, a0: float, a1: float, a2: float) -> tuple:
    """``a_W`` (m/s^2, world, gravity excluded): ``(a0, a1, a2)`` (a ``recorded`` table's own,
    else zero) plus the vibration (row :data:`SUM_VIBRATION` of ``sums``, base frame, rotated by
    ``rot`` = ``R_WB``), the ``aircraft`` bank pulse's coordinated turn at the profile's ``yaw``
    (rad) and the flight path's acceleration."""
    if vibrates:
        ab0, ab1, ab2 = sums[SUM_VIBRATION, 0], sums[SUM_VIBRATION, 1], sums[SUM_VIBRATION, 2]
        a0 += rot[0, 0] * ab0 + rot[0, 1] * ab1 + rot[0, 2] * ab2
        a1 += rot[1, 0] * ab0 + rot[1, 1] * ab1 + rot[1, 2] * ab2
        a2 += rot[2, 0] * ab0 + rot[2, 1] * ab1 + rot[2, 2] * ab2
    if code == PROFILE_AIRCRAFT:
        m_start, m_dur = window[_W_M_START], window[_W_M_DURATION]
        m, _, _ = smooth_window(t, m_start, m_start + m_dur, 0.25 * m_dur)
        lateral = window[_W_GRAVITY] * math.tan(window[_W_BANK] * m)
        a0 += lateral * math.sin(yaw)
        a1 -= lateral * math.cos(yaw)
    if path[0] != 0.0:
        _, _, pa = flight_path_kernel(t, path)
        a0, a1, a2 = a0 + pa[0], a1 + pa[1], a2 + pa[2]
    return a0, a1, a2


@jitable
def base_state_kernel(t: float, args) -> tuple:
    """``(R_WB, omega_B, omega_dot_B, a_world)`` at ``t`` (s) of :class:`BaseMotionArgs`
    (``a_world`` a tuple); a ``recorded`` profile reads its table
    (:func:`recorded_state_kernel`), the vibration adds to its acceleration.

    ``a_world`` is the gimbal centre's acceleration, gravity excluded (m/s^2, world frame): the
    vibration (base frame, rotated into the world) plus, for ``aircraft``, the coordinated turn
    of the bank pulse, ``g tan(phi_m) R_z(psi) [0, -1, 0]`` (the lateral acceleration that
    keeps the specific force in the body x-z plane; world z up, positive roll turns right),
    plus the flight path's acceleration (:func:`gimbal_sim.flight_path.flight_path_kernel`).
    The sines are evaluated at ``t`` (:func:`motion_sums`); the plant's integrator stages read
    the same states from :mod:`gimbal_sim.base_stages`, which evaluates a whole control step's
    stages at once.
    """
    sums = np.empty((4, 3))
    motion_sums(t, args, sums)
    rot, omega, omega_dot = np.empty((3, 3)), np.empty(3), np.empty(3)
    accel = base_state_from_sums(t, args, sums, rot, omega, omega_dot)
    return rot, omega, omega_dot, accel


@dataclass(frozen=True)
class BaseMotionConfig:
    """Settings of :func:`make_base_motion` (the node's ``base_motion.*`` parameters).

    Angles in rad, frequencies in Hz, times in s; arrays are ``[roll, pitch, yaw]``.
    """

    profile: str = 'none'
    amplitude_rad: tuple = (0.0, 0.0, 0.0)
    frequency_hz: tuple = (1.0, 1.0, 1.0)
    phase_rad: tuple = (0.0, 0.0, 0.0)
    start_s: float = 1.0
    stop_s: float = 13.0
    ramp_s: float = 0.5
    rms_rad: float = 0.02
    bandwidth_hz: float = 2.0
    bank_rad: float = 0.15
    heading_change_rad: float = 0.3
    maneuver_start_s: float = 2.0
    maneuver_duration_s: float = 8.0
    seed: int = 1
    n_components: int = field(default=24)
    vibration_rms_m_s2: tuple = (0.0, 0.0, 0.0)
    vibration_band_hz: tuple = (10.0, 200.0)
    vibration_seed: int = 11
    vibration_components: int = 16
    bag: str = ''
    topic: str = '/sim/base_truth'

    def __post_init__(self):
        require_one_of('base_motion.profile', self.profile, PROFILES, BaseMotionError)
        require_finite_values(self, ('amplitude_rad', 'frequency_hz', 'phase_rad'), 3,
                              BaseMotionError, labels='[roll, pitch, yaw]', prefix='base_motion.')
        if any(f < 0 for f in self.frequency_hz) or any(a < 0 for a in self.amplitude_rad):
            raise BaseMotionError('base_motion amplitudes and frequencies must be >= 0')
        require_positive(self, ('ramp_s', 'bandwidth_hz', 'maneuver_duration_s'), BaseMotionError,
                         prefix='base_motion.')
        require_positive(self, ('rms_rad',), BaseMotionError, allow_zero=True,
                         prefix='base_motion.')
        if not self.stop_s - self.start_s >= 2 * self.ramp_s:
            raise BaseMotionError('base_motion: need stop_s - start_s >= 2 ramp_s')
        if self.profile == 'recorded' and not self.bag:
            raise BaseMotionError('base_motion.profile recorded needs base_motion.bag (a '
                                  'rosbag2 folder)')
        v = self.vibration_rms_m_s2
        if len(v) != 3 or not all(math.isfinite(x) and x >= 0 for x in v):
            raise BaseMotionError(f'base_motion.vibration_rms_m_s2 needs 3 finite values >= 0 '
                                  f'[x, y, z] (base frame), got {list(v)}')
        lo, hi = (tuple(self.vibration_band_hz) + (0.0, 0.0))[:2]
        if len(self.vibration_band_hz) != 2 or not 0 < lo < hi or self.vibration_components < 1:
            raise BaseMotionError(f'base_motion.vibration_band_hz needs [low, high] with 0 < low '
                                  f'< high (Hz), got {list(self.vibration_band_hz)}')

    @property
    def vibrates(self) -> bool:
        """The base translates (a vibration RMS is set)."""
        return any(v > 0 for v in self.vibration_rms_m_s2)


class BaseMotion:
    """Callable ``t -> BaseState`` for one :class:`BaseMotionConfig`."""

    def __init__(self, cfg: BaseMotionConfig, gravity_m_s2: float = 9.80665,
                 path: FlightPathConfig = FlightPathConfig()):
        self.cfg, self.path = cfg, path
        self._memo: dict[int, BaseState] = {}
        self.sines = None
        if cfg.profile in ('sinusoid', 'shake'):
            self.sines = SumOfSines(np.array(cfg.amplitude_rad, dtype=float)[:, None],
                                    np.array(cfg.frequency_hz, dtype=float)[:, None],
                                    np.array(cfg.phase_rad, dtype=float)[:, None])
        elif cfg.profile in ('random_swing', 'aircraft'):
            self.sines = self._random_sines(cfg)
        sines = self.sines or SumOfSines(np.zeros((3, 1)), np.zeros((3, 1)), np.zeros((3, 1)))
        window = np.array([cfg.start_s, cfg.stop_s, cfg.ramp_s, cfg.bank_rad,
                           cfg.heading_change_rad, cfg.maneuver_start_s, cfg.maneuver_duration_s,
                           gravity_m_s2], dtype=float)
        vib = self._vibration_sines(cfg) if cfg.vibrates else np.zeros((3, 3, 0))
        record = (np.ones(1), np.zeros((0, 3, 3)), np.zeros((0, 3)), np.zeros((0, 3)),
                  np.zeros((0, 3)))
        if cfg.profile == 'recorded':
            from .recorded_motion import GRID_S, RecordedMotionError, read_record, tabulate
            try:
                record = (np.array([GRID_S]),
                          *tabulate(*read_record(cfg.bag, cfg.topic), gravity_m_s2, GRID_S))
            except RecordedMotionError as exc:
                raise BaseMotionError(str(exc)) from None
        self._kernel_args = BaseMotionArgs(PROFILE_CODES[cfg.profile], *sines.kernel_arrays(),
                                           window, *vib, *record, path.as_array())
        self._state_kernel = fixed_type_kernel(base_state_kernel, 0.0, self._kernel_args)

    @staticmethod
    def _vibration_sines(cfg) -> np.ndarray:
        """Band-limited random vibration: ``vibration_components`` sines per axis, frequencies
        log-uniform over ``vibration_band_hz`` (a flat spectrum in acceleration per octave is
        closer to airframe vibration than flat per Hz), random phases, scaled to
        ``vibration_rms_m_s2`` per axis; returns ``(amplitude, omega, phase)``, each (3, K)."""
        rng = np.random.default_rng(cfg.vibration_seed)
        k = cfg.vibration_components
        lo, hi = cfg.vibration_band_hz
        freq = np.exp(rng.uniform(math.log(lo), math.log(hi), size=(3, k)))
        amp = np.ones((3, k)) * np.asarray(cfg.vibration_rms_m_s2, dtype=float)[:, None] / \
            math.sqrt(0.5 * k)
        return np.stack((amp, 2 * math.pi * freq, rng.uniform(0, 2 * math.pi, size=(3, k))))

    @staticmethod
    def _random_sines(cfg) -> SumOfSines:
        """Band-limited random attitude: K sines per axis with seeded frequencies and phases.

        ``random_swing``: flat spectrum up to ``bandwidth_hz``; ``aircraft``: a first-order
        (Dryden-like) roll-off above ``bandwidth_hz`` up to 5x that. Scaled to ``rms_rad``
        per axis.
        """
        rng = np.random.default_rng(cfg.seed)
        k = cfg.n_components
        if cfg.profile == 'random_swing':
            freq = rng.uniform(0.05 * cfg.bandwidth_hz, cfg.bandwidth_hz, size=(3, k))
            amp = np.ones((3, k))
        else:
            freq = rng.uniform(0.02, 5.0 * cfg.bandwidth_hz, size=(3, k))
            amp = 1.0 / np.sqrt(1.0 + (freq / cfg.bandwidth_hz) ** 2)
        amp *= cfg.rms_rad / np.sqrt(0.5 * np.sum(amp ** 2, axis=1, keepdims=True))
        return SumOfSines(amp, freq, rng.uniform(0, 2 * math.pi, size=(3, k)))

    @property
    def kernel_args(self) -> BaseMotionArgs:
        """The arguments after ``t`` of :func:`base_state_kernel`."""
        return self._kernel_args

    def __call__(self, t: float) -> BaseState:
        """Base state at ``t`` (s): attitude, body rate and angular acceleration in base frame.

        Memoized over the last few instants, keyed by ``t`` rounded to 1 ns: one control step
        asks for the same instants several times (RK4 mid-stages, the IMU, the outputs), and a
        step's end ``t + 2 (dt/2)`` differs from the next start ``(k + 1) dt`` in the last bit.
        """
        key = round(t * 1e9)
        base = self._memo.get(key)
        if base is None:
            if len(self._memo) >= 8:
                del self._memo[next(iter(self._memo))]
            rotation, omega, omega_dot, accel = self._state_kernel(float(t), self._kernel_args)
            base = self._memo[key] = BaseState(rotation, omega, omega_dot, np.array(accel))
        return base


def make_base_motion(cfg: BaseMotionConfig, gravity_m_s2: float = 9.80665,
                     path: FlightPathConfig = FlightPathConfig()):
    """``None`` for a static base (no profile, no vibration, no accelerating flight path),
    else a :class:`BaseMotion`."""
    if cfg.profile == 'none' and not cfg.vibrates and not path.accelerates:
        return None
    return BaseMotion(cfg, gravity_m_s2, path)
