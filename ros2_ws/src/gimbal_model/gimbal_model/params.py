"""Physical parameters of the two-axis gimbal as frozen, validated dataclasses.

The URDF shipped in ``share/gimbal_model/urdf/gimbal.urdf`` is the one source of the physical
parameters. :meth:`GimbalParams.from_urdf` reads it; :meth:`GimbalParams.to_urdf` writes a
parameter set back to URDF text, which is how variants (a balanced gimbal, a perturbed one) reach
the Pinocchio truth model (both in :mod:`gimbal_model.urdf_io`). :func:`load_params` applies the
overrides of a YAML file on top of a URDF.

Conventions: SI units; link frames are the paper's D-H frames (Table 1); the inertia of a link is
about its centre of mass, expressed in its link frame.
"""
from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
import yaml

from .checks import frozen_array, require_positive
from .errors import InvalidParameterError

JOINT_NAMES = ('azimuth', 'elevation')
LINK_NAMES = ('azimuth_link', 'elevation_link')
STANDARD_GRAVITY_M_S2 = 9.80665


@dataclass(frozen=True)
class LinkParams:
    """Rigid-body parameters of one gimbal link.

    Attributes
    ----------
    name : str
        URDF link name.
    mass_kg : float
        Link mass (kg), > 0.
    com_m : ndarray (3,)
        Centre-of-mass position in the link (D-H) frame (m); a non-zero value is a mass imbalance.
    inertia_com_kgm2 : ndarray (3, 3)
        Inertia tensor about the centre of mass, in the link frame (kg m^2); symmetric positive
        definite and satisfying the triangle inequality of principal moments.
    """

    name: str
    mass_kg: float
    com_m: np.ndarray
    inertia_com_kgm2: np.ndarray

    def __post_init__(self):
        com = frozen_array(self.com_m, 3, f'{self.name}.com_m', InvalidParameterError)
        object.__setattr__(self, 'com_m', com)
        inertia = frozen_array(self.inertia_com_kgm2, (3, 3), f'{self.name}.inertia_com_kgm2',
                               InvalidParameterError)
        object.__setattr__(self, 'inertia_com_kgm2', inertia)
        require_positive(self, ('mass_kg',), InvalidParameterError, prefix=f'{self.name}.')
        if np.max(np.abs(inertia - inertia.T)) > 1e-12:
            raise InvalidParameterError(f'{self.name}.inertia_com_kgm2 is not symmetric')
        principal = np.linalg.eigvalsh(inertia)
        if principal[0] <= 0.0:
            raise InvalidParameterError(
                f'{self.name}.inertia_com_kgm2 is not positive definite '
                f'(principal moments {principal.tolist()})')
        if principal[2] > principal[0] + principal[1] + 1e-12:
            raise InvalidParameterError(
                f'{self.name}.inertia_com_kgm2 violates the triangle inequality '
                f'(principal moments {principal.tolist()}): not a physical body')

    @property
    def first_moment_kgm(self) -> np.ndarray:
        """Mass times centre-of-mass offset, ``m c`` in the link frame (kg m)."""
        return self.mass_kg * self.com_m

    @property
    def inertia_origin_kgm2(self) -> np.ndarray:
        """Inertia about the link-frame origin (the gimbal centre), parallel-axis theorem.

        ``J_o = I_c + m (c^T c I - c c^T)`` (kg m^2, link frame).
        """
        c = self.com_m
        return self.inertia_com_kgm2 + self.mass_kg * (c @ c * np.eye(3) - np.outer(c, c))


@dataclass(frozen=True)
class JointParams:
    """One revolute joint: limits and friction on the joint's relative rate.

    Attributes
    ----------
    name : str
        URDF joint name (``azimuth`` or ``elevation``).
    lower_rad, upper_rad : float
        Position limits (rad), lower < upper.
    effort_limit_nm : float
        Motor torque limit (N m), > 0.
    velocity_limit_rad_s : float
        Rate limit (rad/s), > 0.
    coulomb_friction_nm : float
        Coulomb friction level ``F_c`` (N m), >= 0 (paper section 4.3, ``F_s sgn(q_dot)``).
    viscous_friction_nm_s_rad : float
        Viscous friction coefficient ``b`` (N m s/rad), >= 0.
    """

    name: str
    lower_rad: float
    upper_rad: float
    effort_limit_nm: float
    velocity_limit_rad_s: float
    coulomb_friction_nm: float = 0.0
    viscous_friction_nm_s_rad: float = 0.0

    def __post_init__(self):
        for attr in ('lower_rad', 'upper_rad'):   # the limits and friction: require_positive
            if not np.isfinite(getattr(self, attr)):
                raise InvalidParameterError(f'{self.name}.{attr} must be finite')
        if not self.lower_rad < self.upper_rad:
            raise InvalidParameterError(
                f'{self.name}: lower_rad ({self.lower_rad}) must be < upper_rad '
                f'({self.upper_rad})')
        require_positive(self, ('effort_limit_nm', 'velocity_limit_rad_s'),
                         InvalidParameterError, prefix=f'{self.name}.')
        require_positive(self, ('coulomb_friction_nm', 'viscous_friction_nm_s_rad'),
                         InvalidParameterError, allow_zero=True, prefix=f'{self.name}.')


def _per_joint(attribute: str, doc: str) -> property:
    """A read-only view ``[azimuth, elevation]`` of one :class:`JointParams` attribute."""
    return property(lambda self: np.array([getattr(j, attribute) for j in self.joints]),
                    doc=doc)


@dataclass(frozen=True)
class GimbalParams:
    """The whole gimbal: two links, two joints, friction smoothing and gravity.

    Attributes
    ----------
    links : tuple of LinkParams
        ``(azimuth_link, elevation_link)``.
    joints : tuple of JointParams
        ``(azimuth, elevation)``.
    friction_smoothing_rad_s : float
        Velocity scale ``v_s`` of the smooth sign ``tanh(q_dot / v_s)`` (rad/s), > 0.
    gravity_m_s2 : float
        Gravity magnitude (m/s^2), >= 0; the world z axis points up.
    """

    links: tuple
    joints: tuple
    friction_smoothing_rad_s: float = 0.005
    gravity_m_s2: float = STANDARD_GRAVITY_M_S2

    def __post_init__(self):
        object.__setattr__(self, 'links', tuple(self.links))
        object.__setattr__(self, 'joints', tuple(self.joints))
        if len(self.links) != 2 or len(self.joints) != 2:
            raise InvalidParameterError('the gimbal has exactly two links and two joints')
        if tuple(j.name for j in self.joints) != JOINT_NAMES:
            raise InvalidParameterError(f'joint names must be {JOINT_NAMES}, got '
                                        f'{tuple(j.name for j in self.joints)}')
        require_positive(self, ('friction_smoothing_rad_s',), InvalidParameterError)
        require_positive(self, ('gravity_m_s2',), InvalidParameterError, allow_zero=True)

    # ----------------------------------------------------------------- convenient views
    coulomb_friction_nm = _per_joint('coulomb_friction_nm',
                                     'Coulomb friction levels ``[F_c,az, F_c,el]`` (N m).')
    viscous_friction_nm_s_rad = _per_joint('viscous_friction_nm_s_rad',
                                           'Viscous coefficients ``[b_az, b_el]`` (N m s/rad).')
    effort_limit_nm = _per_joint('effort_limit_nm', 'Torque limits ``[az, el]`` (N m) from the '
                                 'URDF.')
    lower_limit_rad = _per_joint('lower_rad', 'Lower joint limits ``[az, el]`` (rad).')
    upper_limit_rad = _per_joint('upper_rad', 'Upper joint limits ``[az, el]`` (rad).')

    # ----------------------------------------------------------------- variants
    def with_link(self, index: int, **changes) -> 'GimbalParams':
        """Copy with fields of link ``index`` (0 azimuth, 1 elevation) replaced."""
        links = list(self.links)
        links[index] = dataclasses.replace(links[index], **changes)
        return dataclasses.replace(self, links=tuple(links))

    def with_joint(self, index: int, **changes) -> 'GimbalParams':
        """Copy with fields of joint ``index`` (0 azimuth, 1 elevation) replaced."""
        joints = list(self.joints)
        joints[index] = dataclasses.replace(joints[index], **changes)
        return dataclasses.replace(self, joints=tuple(joints))

    def balanced(self) -> 'GimbalParams':
        """Copy with both centres of mass at the gimbal centre (no mass imbalance)."""
        p = self
        for i in range(2):
            p = p.with_link(i, com_m=np.zeros(3))
        return p

    def frictionless(self) -> 'GimbalParams':
        """Copy with zero Coulomb and viscous friction on both joints."""
        p = self
        for i in range(2):
            p = p.with_joint(i, coulomb_friction_nm=0.0, viscous_friction_nm_s_rad=0.0)
        return p

    def scaled_inertia(self, factor: float) -> 'GimbalParams':
        """Copy with every inertia tensor and mass multiplied by ``factor`` (> 0).

        Used to build a controller's deliberately wrong nominal model (e.g. ``1.3``: 30 % off).
        """
        if not factor > 0:
            raise InvalidParameterError(f'inertia scale factor must be > 0, got {factor}')
        p = self
        for i, link in enumerate(self.links):
            p = p.with_link(i, mass_kg=link.mass_kg * factor,
                            inertia_com_kgm2=link.inertia_com_kgm2 * factor)
        return p

    # ----------------------------------------------------------------- URDF I/O
    @classmethod
    def from_urdf(cls, source: str | None = None, *,
                  friction_smoothing_rad_s: float = 0.005,
                  gravity_m_s2: float = STANDARD_GRAVITY_M_S2) -> 'GimbalParams':
        """Read the parameters from a URDF file path or URDF XML text (default: shipped URDF);
        :func:`gimbal_model.urdf_io.read_urdf`."""
        from .urdf_io import read_urdf
        return read_urdf(source, friction_smoothing_rad_s=friction_smoothing_rad_s,
                         gravity_m_s2=gravity_m_s2)

    def to_urdf(self) -> str:
        """URDF text of this parameter set; :func:`gimbal_model.urdf_io.write_urdf`."""
        from .urdf_io import write_urdf
        return write_urdf(self)


_LINK_KEYS = {'mass_kg', 'com_m', 'inertia_com_kgm2'}
_JOINT_KEYS = {f.name for f in dataclasses.fields(JointParams)} - {'name'}


def _override_index(kind: str, name: str, changes: Mapping, names: tuple, keys: set) -> int:
    """Index of the ``kind`` (link or joint) ``name`` of an override; raises
    :class:`InvalidParameterError` for an unknown name or key."""
    if name not in names:
        raise InvalidParameterError(f'unknown {kind} {name!r}; {kind}s are {names}')
    bad = set(changes) - keys
    if bad:
        raise InvalidParameterError(f'unknown keys {sorted(bad)} for {kind} {name}')
    return names.index(name)


def apply_overrides(params: GimbalParams, overrides: Mapping[str, Any]) -> GimbalParams:
    """Apply a mapping of overrides (the YAML format of :func:`load_params`) to ``params``.

    Recognised keys: ``inertia_scale``, ``friction_smoothing_rad_s``, ``gravity_m_s2``,
    ``links: {azimuth_link|elevation_link: {mass_kg, com_m, inertia_com_kgm2}}`` and
    ``joints: {azimuth|elevation: {coulomb_friction_nm, viscous_friction_nm_s_rad, ...}}``.
    Unknown keys raise :class:`InvalidParameterError` (a typo must not pass silently).
    """
    allowed = {'urdf', 'inertia_scale', 'friction_smoothing_rad_s', 'gravity_m_s2', 'links',
               'joints'}
    unknown = set(overrides) - allowed
    if unknown:
        raise InvalidParameterError(f'unknown parameter keys {sorted(unknown)}; allowed: '
                                    f'{sorted(allowed)}')
    p = params
    for key in ('friction_smoothing_rad_s', 'gravity_m_s2'):
        if key in overrides:
            p = dataclasses.replace(p, **{key: float(overrides[key])})
    for name, changes in (overrides.get('links') or {}).items():
        p = p.with_link(_override_index('link', name, changes, LINK_NAMES, _LINK_KEYS),
                        **changes)
    for name, changes in (overrides.get('joints') or {}).items():
        p = p.with_joint(_override_index('joint', name, changes, JOINT_NAMES, _JOINT_KEYS),
                         **{k: float(v) for k, v in changes.items()})
    if 'inertia_scale' in overrides:
        p = p.scaled_inertia(float(overrides['inertia_scale']))
    return p


def load_params(yaml_path: str | None = None) -> GimbalParams:
    """Load parameters: the URDF (``urdf:`` key, default the shipped one) plus YAML overrides.

    Parameters
    ----------
    yaml_path : str or None
        YAML file in the format of :func:`apply_overrides`; ``None`` gives the URDF as is.

    Raises
    ------
    InvalidParameterError
        A value violates an invariant (non-positive-definite inertia, negative friction, ...).
    """
    if yaml_path is None:
        return GimbalParams.from_urdf()
    with open(yaml_path, encoding='utf-8') as fh:
        data = yaml.safe_load(fh) or {}
    if not isinstance(data, Mapping):
        raise InvalidParameterError(f'{yaml_path}: top level must be a mapping')
    urdf = data.get('urdf')
    if urdf and not os.path.isabs(urdf):
        urdf = os.path.join(os.path.dirname(os.path.abspath(yaml_path)), urdf)
    return apply_overrides(GimbalParams.from_urdf(urdf), data)


__all__ = ['JOINT_NAMES', 'LINK_NAMES', 'STANDARD_GRAVITY_M_S2', 'LinkParams', 'JointParams',
           'GimbalParams', 'apply_overrides', 'load_params']
