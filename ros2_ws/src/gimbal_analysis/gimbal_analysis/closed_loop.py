"""Offline closed loop without DDS: truth plant + inner-loop law (+ outer loop) in one process.

The timing matches the lockstep stack exactly: at step ``k`` the law sees the state at
``t_k = k dt``, its torque is held over ``[t_k, t_k+1)`` while the plant is integrated with
``substeps`` RK4 steps. Used by the closed-loop tests, the Monte Carlo benchmark and tuning.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from gimbal_model.integrators import integrate_zoh
from gimbal_model.kinematics import los_vector
from gimbal_model.plant import GimbalPlant, PlantParams
from gimbal_model.truth import TruthModel
from gimbal_model.vec3 import angle_between

from .metrics import rms, total_variation  # noqa: F401  (re-exported for callers)

Reference = tuple  # (q_d, qd_d, qdd_d)


@dataclass
class ClosedLoopRun:
    """Sampled signals of one run (rows = control steps)."""

    t_s: np.ndarray
    q_rad: np.ndarray
    qd_rad_s: np.ndarray
    q_ref_rad: np.ndarray
    qd_ref_rad_s: np.ndarray
    torque_nm: np.ndarray
    saturated: np.ndarray
    extra: np.ndarray
    los_error_rad: np.ndarray | None = None

    @property
    def error_rad(self) -> np.ndarray:
        return self.q_ref_rad - self.q_rad


def simulate(truth_params, law, reference: Callable[[float, np.ndarray], Reference],
             duration_s: float, *, dt_s: float = 1e-3, substeps: int = 2, x0=None,
             base_motion=None, los_target_world: Callable[[float], np.ndarray] | None = None,
             step_hook: Callable | None = None, encoder=None) -> ClosedLoopRun:
    """Run ``law`` on the truth model for ``duration_s``.

    Parameters
    ----------
    truth_params : GimbalParams
        The plant (the law carries its own, possibly wrong, nominal model).
    law : ControlLaw
        Any law of :mod:`gimbal_control.laws`.
    reference : callable
        ``reference(t, x) -> (q_d, qd_d, qdd_d)`` evaluated once per control step.
    duration_s, dt_s, substeps
        Run length, control period and RK4 substeps per period.
    x0 : array (4,), optional
        Initial ``[q, q_dot]``; default the reference at ``t = 0`` at rest.
    base_motion : callable, optional
        ``base_motion(t) -> BaseState``.
    los_target_world : callable, optional
        ``t -> u_w`` desired LOS in the world frame; when given, the true LOS error angle is
        recorded.
    step_hook : callable, optional
        ``step_hook(k, t, x, output)`` after each control step (for Lyapunov checks etc.).
    encoder : gimbal_sim.encoder.Encoder, optional
        Measurement model between the plant and the law (``measure(q, qd, dt)``); default the
        true state. The recorded ``q_rad`` stays the true angle.
    """
    truth = TruthModel(truth_params)
    plant = GimbalPlant(PlantParams(truth, base_motion, truth_params.effort_limit_nm))
    n = int(round(duration_s / dt_s))
    if x0 is None:
        r0 = reference(0.0, np.zeros(4))
        x0 = np.concatenate((np.asarray(r0[0], dtype=float), np.zeros(2)))
    x = np.array(x0, dtype=float)
    rec = {k: np.zeros((n, 2)) for k in ('q', 'qd', 'qr', 'qdr', 'tau')}
    sat = np.zeros((n, 2), dtype=bool)
    extra = np.zeros((n, len(law.extra_names)))
    los_err = np.zeros(n) if los_target_world is not None else None
    t_axis = np.arange(n) * dt_s
    law.reset()
    for k in range(n):
        t = t_axis[k]
        ref = reference(t, x)
        measured = (x[:2], x[2:]) if encoder is None else encoder.measure(x[:2], x[2:], dt_s)
        out = law.compute(measured, ref, dt_s if k > 0 else 0.0)
        rec['q'][k], rec['qd'][k] = x[:2], x[2:]
        rec['qr'][k], rec['qdr'][k] = ref[0], ref[1]
        rec['tau'][k], sat[k], extra[k] = out.torque_nm, out.saturated, out.extra
        if los_err is not None:
            u_true = plant.base_state(t).rotation_world_from_base @ los_vector(x[:2])
            u_goal = los_target_world(t)
            los_err[k] = angle_between(u_true, u_goal)
        if step_hook is not None:
            step_hook(k, t, x, out)
        x = integrate_zoh(plant, t, x, out.torque_nm, dt_s, substeps)
        if not np.all(np.isfinite(x)):
            raise FloatingPointError(f'plant state became non-finite at t = {t:.4f} s')
    return ClosedLoopRun(t_axis, rec['q'], rec['qd'], rec['qr'], rec['qdr'], rec['tau'], sat,
                         extra, los_err)
