"""The base state at every integrator stage of one control step, evaluated together.

A control step of ``dt`` held torque is ``substeps`` RK4 steps of ``h = dt / substeps``
(:func:`gimbal_sim.joint_world.integrate_with_joint_world`), whose stages ask the base motion at
``t + j h / 2``, ``j = 0 .. 2 substeps``: ``2 substeps + 1`` instants per step, each a sum of
sines over every attitude and vibration component (16 per axis for the realistic world's
vibration). :func:`fill_base_stages` holds every component's sine and cosine at the step's start
``t`` (the anchor) and reaches the other instants by the angle-addition theorem,

    sin(theta + w delta_j) = sin(theta) cos(w delta_j) + cos(theta) sin(w delta_j),
    cos(theta + w delta_j) = cos(theta) cos(w delta_j) - sin(theta) sin(w delta_j),

with ``cos(w delta_j)``, ``sin(w delta_j)`` computed once per ``(dt, substeps)``. When steps
follow each other the anchor is the previous one rotated by ``dt`` the same way, evaluated
exactly again every :data:`ANCHOR_EVERY_STEPS` steps: a few multiplications per component and
instant instead of a sine. The rest of the base state (windows, body rate, rotation, flight
path) comes from the shared :func:`gimbal_sim.base_motion.state_from_sums`. The result differs
from evaluating each instant directly (:func:`gimbal_sim.base_motion.base_state_kernel`) by
about 1e-13 rad of phase, below the direct evaluation's own rounding of ``w t`` at tens of
seconds (``tests/test_base_stages.py``).

:func:`base_stage_row` serves an instant from the table by its exact float time (the stage
times are formed by the integrator's own expressions), and any other instant directly, in a
spare row. Ignoring the table is always correct, only slower.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from gimbal_model.jit import jitable

from .base_motion import (PROFILE_RECORDED, SUM_E, SUM_E_DDOT, SUM_E_DOT, SUM_VIBRATION,
                          BaseMotionArgs, base_state_from_sums, motion_sums, state_from_sums)


class BaseStages(NamedTuple):
    """The stage table of :func:`fill_base_stages` (numba takes named tuples; all arrays are
    updated in place).

    ``key``: ``(t, dt, substeps)`` of the step held (NaN: none); ``count``: rows filled;
    ``times`` (S,), ``rot`` (S, 3, 3), ``omega``, ``alpha``, ``accel`` (S, 3): ``R_WB``,
    ``omega_B``, ``omega_dot_B`` (base frame) and ``a_W`` (world, gravity excluded) per row, the
    last row the spare of :func:`base_stage_row`; ``coef_key``: ``(dt, substeps)`` of the
    rotation coefficients ``att_cos``, ``att_sin`` (J, 3, K) and ``vib_cos``, ``vib_sin``
    (J, 3, K_v) for the offsets ``delta_j = j h / 2``; ``anchor_*``: the sines and cosines at the
    step's start; ``sums``: scratch (4, 3) of :func:`gimbal_sim.base_motion.motion_sums`.
    """

    key: np.ndarray
    count: np.ndarray
    times: np.ndarray
    rot: np.ndarray
    omega: np.ndarray
    alpha: np.ndarray
    accel: np.ndarray
    coef_key: np.ndarray
    att_cos: np.ndarray
    att_sin: np.ndarray
    vib_cos: np.ndarray
    vib_sin: np.ndarray
    anchor_att_sin: np.ndarray
    anchor_att_cos: np.ndarray
    anchor_vib_sin: np.ndarray
    anchor_vib_cos: np.ndarray
    sums: np.ndarray
    carried: np.ndarray


def make_base_stages(args: BaseMotionArgs, substeps: int) -> BaseStages:
    """An empty stage table for steps of ``substeps`` RK4 steps (``>= 1``) of the motion
    ``args``; a step with another ``substeps`` is served directly."""
    if substeps < 1:
        raise ValueError(f'substeps must be >= 1, got {substeps}')
    rows = 3 * substeps + 1
    offsets = 2 * substeps + 1
    k, kv = args.amplitude.shape[1], args.vib_amplitude.shape[1]
    return BaseStages(np.full(3, np.nan), np.zeros(1), np.full(rows, np.nan),
                      np.zeros((rows, 3, 3)), np.zeros((rows, 3)), np.zeros((rows, 3)),
                      np.zeros((rows, 3)), np.full(2, np.nan),
                      np.zeros((offsets, 3, k)), np.zeros((offsets, 3, k)),
                      np.zeros((offsets, 3, kv)), np.zeros((offsets, 3, kv)),
                      np.zeros((3, k)), np.zeros((3, k)), np.zeros((3, kv)), np.zeros((3, kv)),
                      np.zeros((4, 3)), np.zeros(1))


@jitable
def _rotation_coefficients(dt: float, substeps: int, stages, args) -> None:
    """``cos(w delta_j)``, ``sin(w delta_j)``, ``delta_j = j (dt / substeps) / 2``."""
    half = 0.5 * (dt / substeps)
    for j in range(stages.att_cos.shape[0]):
        delta = j * half
        for i in range(3):
            for k in range(stages.att_cos.shape[2]):
                stages.att_cos[j, i, k] = math.cos(args.omega[i, k] * delta)
                stages.att_sin[j, i, k] = math.sin(args.omega[i, k] * delta)
            for k in range(stages.vib_cos.shape[2]):
                stages.vib_cos[j, i, k] = math.cos(args.vib_omega[i, k] * delta)
                stages.vib_sin[j, i, k] = math.sin(args.vib_omega[i, k] * delta)
    stages.coef_key[0], stages.coef_key[1] = dt, substeps


@jitable
def _stage_sums(j: int, sums, att_cos, att_sin, vib_cos, vib_sin, s_att, c_att, s_vib, c_vib,
                amplitude, amp_omega, amp_omega2, vib_amplitude) -> None:
    """The sums of sines at the offset ``delta_j`` from the anchor (sines ``s_*``, cosines
    ``c_*``), into ``sums`` (the rows of :func:`gimbal_sim.base_motion.motion_sums`)."""
    for i in range(3):
        e = ed = edd = 0.0
        for k in range(att_cos.shape[2]):
            s0, c0 = s_att[i, k], c_att[i, k]
            cj, sj = att_cos[j, i, k], att_sin[j, i, k]
            s = s0 * cj + c0 * sj
            c = c0 * cj - s0 * sj
            e += amplitude[i, k] * s
            ed += amp_omega[i, k] * c
            edd -= amp_omega2[i, k] * s
        acc = 0.0
        for k in range(vib_cos.shape[2]):
            acc += vib_amplitude[i, k] * (s_vib[i, k] * vib_cos[j, i, k]
                                          + c_vib[i, k] * vib_sin[j, i, k])
        sums[SUM_E, i], sums[SUM_E_DOT, i], sums[SUM_E_DDOT, i] = e, ed, edd
        sums[SUM_VIBRATION, i] = acc


#: Consecutive steps whose anchor is the previous one rotated by ``dt`` (the sines and cosines
#: then cost nothing per step) before it is evaluated exactly again: 1000 rotations move the
#: phase by about 1e-13 rad (``tests/test_base_stages.py``).
ANCHOR_EVERY_STEPS = 1000


@jitable
def _exact_anchor(t: float, stages, args) -> None:
    """The sines and cosines of every component's phase at ``t``."""
    for i in range(3):
        for k in range(stages.att_cos.shape[2]):
            th = args.omega[i, k] * t + args.phase[i, k]
            stages.anchor_att_sin[i, k], stages.anchor_att_cos[i, k] = math.sin(th), math.cos(th)
        for k in range(stages.vib_cos.shape[2]):
            th = args.vib_omega[i, k] * t + args.vib_phase[i, k]
            stages.anchor_vib_sin[i, k], stages.anchor_vib_cos[i, k] = math.sin(th), math.cos(th)


@jitable
def _advance_anchor(j: int, att_cos, att_sin, vib_cos, vib_sin, s_att, c_att, s_vib,
                    c_vib) -> None:
    """The anchor (sines ``s_*``, cosines ``c_*``) moved by the offset ``delta_j`` (angle
    addition, as for the stages)."""
    for i in range(3):
        for k in range(att_cos.shape[2]):
            s0, c0, cj, sj = s_att[i, k], c_att[i, k], att_cos[j, i, k], att_sin[j, i, k]
            s_att[i, k], c_att[i, k] = s0 * cj + c0 * sj, c0 * cj - s0 * sj
        for k in range(vib_cos.shape[2]):
            s0, c0, cj, sj = s_vib[i, k], c_vib[i, k], vib_cos[j, i, k], vib_sin[j, i, k]
            s_vib[i, k], c_vib[i, k] = s0 * cj + c0 * sj, c0 * cj - s0 * sj


@jitable
def fill_base_stages(t: float, dt: float, substeps: int, stages, args) -> bool:
    """Evaluate the base state at every stage instant of the control step ``[t, t + dt]``
    (``substeps`` RK4 steps), unless the table holds that step already.

    The instants are formed as the integrator forms them (``t_i = t + i h``, ``t_i + 0.5 h``,
    ``t_i + h``, ``h = dt / substeps``), so that :func:`base_stage_row` finds them by exact
    comparison; the states come from the anchor at ``t`` and the rotation coefficients (module
    docstring). Returns whether the table holds the step: one sized for another ``substeps``
    is left empty (every instant then to be evaluated directly).
    """
    key = stages.key
    if key[0] == t and key[1] == dt and key[2] == substeps:
        return True
    if 3 * substeps + 1 != stages.times.shape[0]:
        stages.count[0] = 0.0
        key[0] = np.nan
        return False
    if stages.coef_key[0] != dt or stages.coef_key[1] != substeps:
        _rotation_coefficients(dt, substeps, stages, args)
    recorded, vibrates = args.code == PROFILE_RECORDED, args.vib_amplitude.shape[1] > 0
    if (stages.carried[0] < ANCHOR_EVERY_STEPS and key[1] == dt and key[2] == substeps
            and abs(t - (key[0] + dt)) <= 1e-9 * dt):
        # The step after the one held: its anchor is the last one rotated by dt.
        _advance_anchor(2 * substeps, stages.att_cos, stages.att_sin, stages.vib_cos,
                        stages.vib_sin, stages.anchor_att_sin, stages.anchor_att_cos,
                        stages.anchor_vib_sin, stages.anchor_vib_cos)
        stages.carried[0] += 1.0
    else:
        _exact_anchor(t, stages, args)
        stages.carried[0] = 0.0
    h = dt / substeps
    n = 0
    for i in range(substeps):
        ti = t + i * h
        for stage in range(3):
            tj = ti if stage == 0 else (ti + 0.5 * h if stage == 1 else ti + h)
            if stage == 0 and n > 0 and stages.times[n - 1] == ti:
                continue  # the previous substep's end
            _stage_sums(2 * i + stage, stages.sums, stages.att_cos, stages.att_sin,
                        stages.vib_cos, stages.vib_sin, stages.anchor_att_sin,
                        stages.anchor_att_cos, stages.anchor_vib_sin, stages.anchor_vib_cos,
                        args.amplitude, args.amp_omega, args.amp_omega2, args.vib_amplitude)
            if recorded:
                a = base_state_from_sums(tj, args, stages.sums, stages.rot[n],
                                         stages.omega[n], stages.alpha[n])
            else:
                a = state_from_sums(tj, args.code, args.window, args.path, vibrates,
                                    stages.sums, stages.rot[n], stages.omega[n],
                                    stages.alpha[n])
            stages.times[n] = tj
            stages.accel[n, 0], stages.accel[n, 1], stages.accel[n, 2] = a
            n += 1
    stages.count[0] = n
    key[0], key[1], key[2] = t, dt, substeps
    return True


@jitable
def _fill_spare(t: float, stages, args) -> None:
    """The spare (last) row: the state at ``t`` evaluated directly."""
    s = stages.times.shape[0] - 1
    motion_sums(t, args, stages.sums)
    a = base_state_from_sums(t, args, stages.sums, stages.rot[s], stages.omega[s],
                             stages.alpha[s])
    stages.times[s] = t
    stages.accel[s, 0], stages.accel[s, 1], stages.accel[s, 2] = a


@jitable
def stage_row(t: float, times, count) -> int:
    """The row of the stage table (``times``, ``count`` of :class:`BaseStages`) that holds the
    exact instant ``t``, or -1.

    Takes the two arrays rather than the tables: numba reference-counts every array of a tuple
    it passes to a function, and for the ~30 arrays of the stage table and the base-motion
    arguments that cost more than the rest of a plant evaluation.
    """
    for j in range(int(count[0])):
        if times[j] == t:
            return j
    return -1


@jitable
def base_stage_row(t: float, stages, args) -> int:
    """The row of ``stages`` that holds the base state at ``t`` (s): the table's row of that
    exact instant (:func:`stage_row`), else the spare row, evaluated directly
    (:func:`gimbal_sim.base_motion.base_state_kernel`'s sums) unless it holds ``t`` already.
    Read ``stages.rot[row]``, ``omega[row]``, ``alpha[row]``, ``accel[row]`` before the next
    :func:`fill_base_stages` or spare evaluation."""
    j = stage_row(t, stages.times, stages.count)
    if j >= 0:
        return j
    s = stages.times.shape[0] - 1
    if stages.times[s] != t:
        _fill_spare(t, stages, args)
    return s
