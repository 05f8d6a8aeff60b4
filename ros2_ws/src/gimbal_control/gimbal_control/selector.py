"""Run-time selection of the inner-loop law with bumpless transfer (ROS-free)."""
from __future__ import annotations

import math

import numpy as np

from gimbal_model.checks import require_one_of

from .laws import LAW_NAMES, ControlOutput, ControllerConfigError, LawSettings, make_law
from .laws.adaptive import AdaptiveLaw
from .laws.base import ComputedTorqueLaw


class LawSelector:
    """Holds one instance of every law and forwards ``compute`` to the active one.

    Bumpless transfer: when the law changes (or its gains do), the torque step
    ``tau_before - tau_new`` is captured as an offset that decays exponentially with
    ``bumpless_time_constant_s``, so the commanded torque is continuous at the switch.

    Parameters
    ----------
    nominal : GimbalParams
        The controller's model of the gimbal.
    settings : LawSettings
        Gains of every law.
    active : str
        Initial law, one of :data:`LAW_NAMES`.
    bumpless_time_constant_s : float
        Decay time of the transfer offset (s), > 0.
    """

    def __init__(self, nominal, settings: LawSettings, active: str = 'robust',
                 bumpless_time_constant_s: float = 0.2):
        require_one_of('controller', active, LAW_NAMES, ControllerConfigError)
        if not bumpless_time_constant_s > 0:
            raise ControllerConfigError('bumpless_time_constant_s must be > 0')
        self.nominal = nominal
        self.settings = settings
        self.tau_b = bumpless_time_constant_s
        self.laws = {name: make_law(name, nominal, settings) for name in LAW_NAMES}
        self._gravity_base = None   # set_gravity_base's vector, kept across update_settings
        self.active_name = active
        self.offset = np.zeros(2)
        self.last_torque = None
        self._pending = False

    @property
    def active(self):
        """The active law (a :class:`ControlLaw`)."""
        return self.laws[self.active_name]

    def select(self, name: str) -> None:
        """Switch to law ``name`` at the next ``compute`` (raises on an unknown name)."""
        require_one_of('controller', name, LAW_NAMES, ControllerConfigError)
        if name == self.active_name:
            return
        law = self.laws[name]
        if isinstance(law, ComputedTorqueLaw):
            law.reset()  # a stale integral from an earlier activation would be a bump
        self.active_name = name
        self._pending = True

    def update_settings(self, settings: LawSettings) -> None:
        """Rebuild every law with new gains (validated first), keeping integrals and ``pi_hat``."""
        new = {name: make_law(name, self.nominal, settings) for name in LAW_NAMES}
        for name, law in new.items():
            old = self.laws[name]
            if isinstance(law, ComputedTorqueLaw):
                law.integral[:] = old.integral
            elif isinstance(law, AdaptiveLaw):
                law.pi_hat[:] = old.pi_hat
            if self._gravity_base is not None:
                law.set_gravity_base(self._gravity_base)
        self.laws, self.settings, self._pending = new, settings, True

    def set_bumpless_time_constant(self, tau_s: float) -> None:
        """Decay time of the transfer offset (s), > 0."""
        if not tau_s > 0:
            raise ControllerConfigError('bumpless_time_constant_s must be > 0')
        self.tau_b = float(tau_s)

    def set_gravity_base(self, gravity_base_m_s2) -> None:
        """Every law's compensated gravity (:meth:`ControlLaw.set_gravity_base`)."""
        self._gravity_base = np.array(gravity_base_m_s2, dtype=float)
        for law in self.laws.values():
            law.set_gravity_base(self._gravity_base)

    def reset(self) -> None:
        """Reset every law and drop the transfer offset and the last torque."""
        for law in self.laws.values():
            law.reset()
        self.offset[:] = 0.0
        self.last_torque = None
        self._pending = False

    def compute(self, state, reference, dt: float) -> ControlOutput:
        """The active law's :meth:`ControlLaw.compute`, plus the bumpless-transfer offset.

        At the first step after a switch the offset is ``tau_before - tau_new``; it then decays
        as ``exp(-dt / bumpless_time_constant_s)``. The sum is clipped to the torque limit and
        ``saturated`` is set from it.
        """
        out = self.active.compute(state, reference, dt)
        if self._pending and self.last_torque is not None:
            self.offset = self.last_torque - out.torque_nm
        elif dt > 0:
            self.offset *= math.exp(-dt / self.tau_b)
        self._pending = False
        if self.offset.any():
            limit = self.active.common.torque_limit_nm
            raw = out.torque_nm + self.offset
            out.torque_nm = np.clip(raw, -limit, limit)
            out.saturated = np.abs(raw) >= limit
        self.last_torque = out.torque_nm.copy()
        return out
