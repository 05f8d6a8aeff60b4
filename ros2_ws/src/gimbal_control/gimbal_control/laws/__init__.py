"""ROS-free inner-loop control laws of the gimbal (paper section 5), behind one interface.

``make_law(name, nominal_params, settings)`` builds any law by its registry name; every law has
``reset()`` and ``compute(state, reference, dt) -> ControlOutput``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from .adaptive import AdaptiveLaw
from .base import ControlLaw, ControlOutput
from .config import (AdaptiveConfig, CommonConfig, ControllerConfigError, PidGains,
                     RobustConfig)
from .inverse_dynamics import InverseDynamicsLaw
from .robust import RobustLaw

LAW_NAMES = ('inverse_dynamics', 'robust', 'adaptive')


@dataclass(frozen=True)
class LawSettings:
    """Every configurable quantity of every law (one gain set: ``paper`` or ``tuned``)."""

    common: CommonConfig = field(default_factory=CommonConfig)
    inverse_dynamics: PidGains = field(default_factory=PidGains)
    robust_pid: PidGains = field(default_factory=PidGains)
    robust: RobustConfig = field(default_factory=RobustConfig)
    adaptive: AdaptiveConfig = field(default_factory=AdaptiveConfig)


def make_law(name: str, nominal, settings: LawSettings) -> ControlLaw:
    """Build the law called ``name`` (one of :data:`LAW_NAMES`) on the nominal model ``nominal``.

    Raises
    ------
    ControllerConfigError
        Unknown name, or settings the law cannot use (e.g. ``H`` not Hurwitz for ``robust``).
    """
    if name == 'inverse_dynamics':
        return InverseDynamicsLaw(nominal, settings.common, settings.inverse_dynamics)
    if name == 'robust':
        return RobustLaw(nominal, settings.common, settings.robust_pid, settings.robust)
    if name == 'adaptive':
        return AdaptiveLaw(nominal, settings.common, settings.adaptive)
    raise ControllerConfigError(f'unknown controller {name!r}; choose one of {LAW_NAMES}')


__all__ = ['LAW_NAMES', 'LawSettings', 'make_law', 'ControlLaw', 'ControlOutput',
           'ControllerConfigError', 'CommonConfig', 'PidGains', 'RobustConfig', 'AdaptiveConfig',
           'InverseDynamicsLaw', 'RobustLaw', 'AdaptiveLaw']
