"""ROS-free inner-loop control laws of the gimbal (paper section 5), behind one interface.

``make_law(name, nominal_params, settings)`` builds any law by its registry name; every law has
``reset()`` and ``compute(state, reference, dt) -> ControlOutput``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

from gimbal_model.checks import require_one_of

from .adaptive import AdaptiveLaw
from .base import ControlLaw, ControlOutput
from .config import (AdaptiveConfig, CommonConfig, ControllerConfigError, PidGains,
                     RobustConfig)
from .inverse_dynamics import InverseDynamicsLaw
from .robust import RobustLaw


class LawInfo(NamedTuple):
    """A law of the registry: its ``controller`` name, its code in compiled loops and
    ``controller_state`` (``law_index``), its class, and the names of its extra outputs."""

    name: str
    code: int
    cls: type
    extra_names: tuple


#: The registry: every law by name, in code order. The controller node, the compiled loop and
#: the bag analysis all read it.
LAWS = {info.name: info for info in (
    LawInfo('inverse_dynamics', 0, InverseDynamicsLaw, InverseDynamicsLaw.extra_names),
    LawInfo('robust', 1, RobustLaw, RobustLaw.extra_names),
    LawInfo('adaptive', 2, AdaptiveLaw, AdaptiveLaw.extra_names))}
LAW_NAMES = tuple(LAWS)
LAW_CODE_INVERSE_DYNAMICS, LAW_CODE_ROBUST, LAW_CODE_ADAPTIVE = (LAWS[n].code for n in LAW_NAMES)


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
    require_one_of('controller', name, LAW_NAMES, ControllerConfigError)
    if name == 'inverse_dynamics':
        return InverseDynamicsLaw(nominal, settings.common, settings.inverse_dynamics)
    if name == 'robust':
        return RobustLaw(nominal, settings.common, settings.robust_pid, settings.robust)
    return AdaptiveLaw(nominal, settings.common, settings.adaptive)


__all__ = ['LAWS', 'LawInfo', 'LAW_NAMES', 'LawSettings', 'make_law', 'ControlLaw',
           'ControlOutput', 'ControllerConfigError', 'CommonConfig', 'PidGains', 'RobustConfig',
           'AdaptiveConfig', 'InverseDynamicsLaw', 'RobustLaw', 'AdaptiveLaw']
