"""One inner-loop step as the controller node takes it, without ROS (the node and the bag replay
``gimbal_analysis.replay_controller`` both run it).

For the joint state of stamp ``t_k`` with its reference and, while the gravity term comes from
the IMU, the IMU sample of that stamp (else the newest earlier one):

1. ``dt_k = t_k - t_k-1`` from the stamps (0 at the first state and after a stop, which also
   resets the laws' integrators and the bumpless offset);
2. the model's gravity from the IMU sample (:class:`gimbal_control.gravity.GravityCompensation`);
3. ``tau_k = law.compute((q_k, q_dot_k), (q_d, qd_d, qdd_d), dt_k)`` of the active law
   (:class:`gimbal_control.selector.LawSelector`);
4. a non-finite torque becomes zero and resets the laws (the node never publishes a NaN).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from gimbal_model.checks import all_finite
from gimbal_model.params import GimbalParams, load_params
from gimbal_ros.schema import ParameterValueError

from .gravity import GravityCompensation
from .laws import ControlOutput, ControllerConfigError
from .laws.settings import LAW_SCHEMA, settings_from_flat
from .parameters import controller_schema
from .selector import LawSelector


class CoreStep(NamedTuple):
    """What one :meth:`ControllerCore.step` did."""

    torque_nm: np.ndarray       #: the torque to command (zero if the law's was non-finite)
    output: ControlOutput       #: the law's output
    dt_s: float                 #: the step the law integrated over
    non_finite: bool            #: the law's torque was not finite (zeroed, laws reset)


def imu_sample_for(samples: dict, stamp_ns: int):
    """The IMU sample ``(R_hat, specific force)`` of ``stamp_ns`` in ``samples`` ``{stamp_ns:
    sample}``, else the newest earlier one; returns ``(sample or None, behind)``, ``behind``
    true when the sample is an earlier one."""
    sample = samples.get(stamp_ns)
    if sample is not None:
        return sample, False
    earlier = [k for k in samples if k <= stamp_ns]
    if not earlier:
        return None, False
    return samples[max(earlier)], True


class ControllerCore:
    """The step sequence of the module docstring over a :class:`LawSelector`.

    Parameters
    ----------
    selector : LawSelector
        The laws (one active), their settings and the bumpless transfer.
    gravity : GravityCompensation
        Where the model's gravity comes from (``upright``: the samples are not used).
    """

    def __init__(self, selector: LawSelector, gravity: GravityCompensation):
        self.selector, self.gravity = selector, gravity
        self.last_stamp_s = None
        self.stopped = True

    def stop(self) -> None:
        """States stopped coming: the next step restarts (``dt = 0``, laws reset)."""
        self.stopped = True

    def set_gravity(self, gravity: GravityCompensation) -> None:
        """Take ``gravity`` as the source of the model's gravity; the laws compensate
        ``gravity.gravity_base`` (the upright base's) until its first IMU sample.
        """
        self.gravity = gravity
        self.selector.set_gravity_base(gravity.gravity_base)  # upright until a sample

    def step(self, stamp_s: float, state, reference, imu_sample=None) -> CoreStep:
        """Torque for the joint state ``state = (q, q_dot)`` (rad, rad/s) of stamp ``stamp_s``
        (s) and ``reference = (q_d, qd_d, qdd_d)``; ``imu_sample`` ``(R_hat, f)`` for the
        gravity term (ignored while ``upright``)."""
        dt = 0.0 if (self.last_stamp_s is None or self.stopped) else stamp_s - self.last_stamp_s
        if self.stopped:
            self.selector.reset()
            self.stopped = False
        self.last_stamp_s = stamp_s
        if imu_sample is not None and self.gravity.active:
            self.gravity.update(self.selector, *imu_sample)
        out = self.selector.compute(state, reference, dt)
        tau = out.torque_nm
        non_finite = not all_finite(tau)
        if non_finite:
            tau = np.zeros(2)
            self.selector.reset()
        return CoreStep(tau, out, dt, non_finite)


def controller_model(values) -> GimbalParams:
    """The controller's model from its ``model.*`` parameter values (flat ``values``; missing
    ones take the defaults): the URDF (or ``model.urdf_path``) with ``model.params_file``'s
    overrides, inertias scaled by ``model.inertia_scale``."""
    nominal = load_params(values.get('model.params_file') or None)
    if values.get('model.urdf_path'):
        nominal = GimbalParams.from_urdf(values['model.urdf_path'])
    scale = values.get('model.inertia_scale', 1.0)
    return nominal.scaled_inertia(scale) if scale != 1.0 else nominal


def make_controller_core(values) -> ControllerCore:
    """The :class:`ControllerCore` the controller node builds from the flat parameter
    ``values`` (any subset of its schema; the rest take the defaults of the model they name).

    Raises
    ------
    ControllerConfigError
        A value outside the schema (the message names the parameter and the rule).
    """
    nominal = controller_model(values)
    schema = controller_schema(nominal)
    unknown = sorted(set(values) - {p.name for p in schema})
    if unknown:
        raise ControllerConfigError(f'not parameters of the controller: {unknown}')
    merged = dict(schema.defaults, **values)
    try:
        schema.check(merged)
    except ParameterValueError as exc:
        raise ControllerConfigError(str(exc)) from None
    settings = settings_from_flat({k: merged[k] for k in merged if k in LAW_SCHEMA})
    return build_core(nominal, settings, merged)


def build_core(nominal, settings, node_values) -> ControllerCore:
    """The core on the model ``nominal`` with the laws' ``settings`` and the node's
    ``controller``, ``bumpless_time_constant_s`` and ``gravity_compensation`` values (raises
    :class:`ControllerConfigError`)."""
    selector = LawSelector(nominal, settings, node_values['controller'],
                           node_values['bumpless_time_constant_s'])
    return ControllerCore(selector, GravityCompensation(node_values['gravity_compensation'],
                                                        nominal.gravity_m_s2))
