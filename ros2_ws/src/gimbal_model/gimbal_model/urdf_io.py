"""URDF I/O: the shipped URDF's path; the inertial and joint parameters
(:class:`gimbal_model.params.GimbalParams`) read from it and written back as URDF text; its
visual geometry and fixed joints (the camera), for the 3D scene."""
from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from .errors import InvalidParameterError
from .params import (JOINT_NAMES, LINK_NAMES, STANDARD_GRAVITY_M_S2, GimbalParams, JointParams,
                     LinkParams)
from .rotations import euler_zyx_matrix


def default_urdf_path() -> str:
    """Path of the shipped gimbal URDF (installed share directory, or the source tree)."""
    here = os.path.dirname(os.path.abspath(__file__))
    candidates = [os.path.join(here, '..', 'urdf', 'gimbal.urdf')]
    try:  # installed through colcon: share/gimbal_model/urdf
        from ament_index_python.packages import get_package_share_directory

        candidates.insert(0, os.path.join(get_package_share_directory('gimbal_model'), 'urdf',
                                          'gimbal.urdf'))
    except Exception:  # noqa: BLE001 - ament index absent or package not indexed
        pass
    for path in candidates:
        if os.path.isfile(path):
            return os.path.normpath(path)
    raise FileNotFoundError('gimbal.urdf not found in: ' + ', '.join(candidates))


def read_urdf(source: str | None = None, *, friction_smoothing_rad_s: float = 0.005,
              gravity_m_s2: float = STANDARD_GRAVITY_M_S2) -> GimbalParams:
    """The parameters of a URDF file path or URDF XML text (default: the shipped URDF).

    Raises
    ------
    InvalidParameterError
        Not XML, or a link's ``<inertial>`` or a joint missing.
    """
    root = _urdf_root(source)
    links = []
    for name in LINK_NAMES:
        node = root.find(f"link[@name='{name}']")
        if node is None or node.find('inertial') is None:
            raise InvalidParameterError(f'URDF lacks link {name!r} with an <inertial>')
        inertial = node.find('inertial')
        origin = inertial.find('origin')
        xyz = _floats(origin.get('xyz', '0 0 0')) if origin is not None else np.zeros(3)
        rpy = _floats(origin.get('rpy', '0 0 0')) if origin is not None else np.zeros(3)
        i = inertial.find('inertia')
        ixx, ixy, ixz, iyy, iyz, izz = (float(i.get(k, 0.0)) for k in
                                        ('ixx', 'ixy', 'ixz', 'iyy', 'iyz', 'izz'))
        inertia_local = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        rot = _rpy_matrix(rpy)
        links.append(LinkParams(name=name, mass_kg=float(inertial.find('mass').get('value')),
                                com_m=xyz, inertia_com_kgm2=rot @ inertia_local @ rot.T))
    joints = []
    for name in JOINT_NAMES:
        node = root.find(f"joint[@name='{name}']")
        if node is None:
            raise InvalidParameterError(f'URDF lacks joint {name!r}')
        limit = node.find('limit')
        dyn = node.find('dynamics')
        joints.append(JointParams(
            name=name,
            lower_rad=float(limit.get('lower')), upper_rad=float(limit.get('upper')),
            effort_limit_nm=float(limit.get('effort')),
            velocity_limit_rad_s=float(limit.get('velocity')),
            coulomb_friction_nm=float(dyn.get('friction', 0.0)) if dyn is not None else 0.0,
            viscous_friction_nm_s_rad=float(dyn.get('damping', 0.0)) if dyn is not None
            else 0.0))
    return GimbalParams(links=tuple(links), joints=tuple(joints),
                        friction_smoothing_rad_s=friction_smoothing_rad_s,
                        gravity_m_s2=gravity_m_s2)


def write_urdf(params: GimbalParams) -> str:
    """URDF text of ``params`` (same frames and joint axes as the shipped URDF)."""
    half_pi = repr(np.pi / 2)
    joint_origin = {'azimuth': (f'-{half_pi} 0 0', '0 -1 0', 'base_link', 'azimuth_link'),
                    'elevation': (f'{half_pi} 0 0', '0 1 0', 'azimuth_link',
                                  'elevation_link')}
    parts = ['<?xml version="1.0"?>', '<robot name="gimbal">', '  <link name="base_link"/>']
    for joint, link in zip(params.joints, params.links):
        rpy, axis, parent, child = joint_origin[joint.name]
        parts += [
            f'  <joint name="{joint.name}" type="revolute">',
            f'    <parent link="{parent}"/>', f'    <child link="{child}"/>',
            f'    <origin xyz="0 0 0" rpy="{rpy}"/>', f'    <axis xyz="{axis}"/>',
            f'    <limit lower="{_num(joint.lower_rad)}" upper="{_num(joint.upper_rad)}" '
            f'effort="{_num(joint.effort_limit_nm)}" '
            f'velocity="{_num(joint.velocity_limit_rad_s)}"/>',
            f'    <dynamics damping="{_num(joint.viscous_friction_nm_s_rad)}" '
            f'friction="{_num(joint.coulomb_friction_nm)}"/>',
            '  </joint>']
        i = link.inertia_com_kgm2
        c = link.com_m
        parts += [
            f'  <link name="{link.name}">', '    <inertial>',
            f'      <origin xyz="{_num(c[0])} {_num(c[1])} {_num(c[2])}" rpy="0 0 0"/>',
            f'      <mass value="{_num(link.mass_kg)}"/>',
            f'      <inertia ixx="{_num(i[0, 0])}" ixy="{_num(i[0, 1])}" ixz="{_num(i[0, 2])}" '
            f'iyy="{_num(i[1, 1])}" iyz="{_num(i[1, 2])}" izz="{_num(i[2, 2])}"/>',
            '    </inertial>', '  </link>']
    parts.append('</robot>')
    return '\n'.join(parts) + '\n'


def _num(value) -> str:
    """Shortest exact text of a float for URDF."""
    return repr(float(value))


def _floats(text: str) -> np.ndarray:
    return np.array([float(v) for v in text.split()])


def _rpy_matrix(rpy) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: ``R = Rz(yaw) Ry(pitch) Rx(roll)``."""
    return euler_zyx_matrix(float(rpy[0]), float(rpy[1]), float(rpy[2]))


@dataclass(frozen=True)
class Visual:
    """One ``<visual>`` of a URDF link: its geometry in the link frame.

    Attributes
    ----------
    link : str
        The link it belongs to.
    kind : str
        ``box``, ``cylinder`` or ``sphere``.
    size_m : tuple of float
        Box: (x, y, z) edge lengths; cylinder: (radius, length) with the axis along the
        visual's z; sphere: (radius,).
    xyz_m : numpy.ndarray (3,)
        Origin of the visual in the link frame.
    rotation : numpy.ndarray (3, 3)
        Orientation of the visual in the link frame (from its ``rpy``).
    rgba : tuple of float
        Colour of its material (grey if it names none).
    """

    link: str
    kind: str
    size_m: tuple
    xyz_m: np.ndarray
    rotation: np.ndarray
    rgba: tuple


@dataclass(frozen=True)
class FixedJoint:
    """A ``type="fixed"`` URDF joint: ``child`` at ``xyz_m``, turned by ``rotation`` (columns:
    the child's axes in the parent frame)."""

    name: str
    parent: str
    child: str
    xyz_m: np.ndarray
    rotation: np.ndarray


def _urdf_root(source: str | None) -> ET.Element:
    if source is None:
        source = default_urdf_path()
    text = source
    if not source.lstrip().startswith('<'):
        with open(source, encoding='utf-8') as f:
            text = f.read()
    try:
        return ET.fromstring(text)
    except ET.ParseError as exc:
        raise InvalidParameterError(f'URDF is not valid XML: {exc}') from exc


def _origin(node) -> tuple[np.ndarray, np.ndarray]:
    origin = node.find('origin') if node is not None else None
    xyz = _floats(origin.get('xyz', '0 0 0')) if origin is not None else np.zeros(3)
    rpy = _floats(origin.get('rpy', '0 0 0')) if origin is not None else np.zeros(3)
    return xyz, _rpy_matrix(rpy)


def read_visuals(source: str | None = None) -> list[Visual]:
    """Every ``<visual>`` of the URDF (default: the shipped one), link by link.

    Raises
    ------
    InvalidParameterError
        Not XML, a geometry other than box, cylinder or sphere, or a material without colour.
    """
    root = _urdf_root(source)
    colours = {}
    for m in root.findall('material'):
        c = m.find('color')
        if c is not None:
            colours[m.get('name')] = tuple(_floats(c.get('rgba')))
    out = []
    for link in root.findall('link'):
        for vis in link.findall('visual'):
            geometry = vis.find('geometry')
            shape = geometry[0] if geometry is not None and len(geometry) else None
            if shape is None or shape.tag not in ('box', 'cylinder', 'sphere'):
                raise InvalidParameterError(
                    f'link {link.get("name")!r}: visual geometry must be a box, cylinder or '
                    f'sphere, not {getattr(shape, "tag", None)!r}')
            size = {'box': lambda s: tuple(_floats(s.get('size'))),
                    'cylinder': lambda s: (float(s.get('radius')), float(s.get('length'))),
                    'sphere': lambda s: (float(s.get('radius')),)}[shape.tag](shape)
            mat = vis.find('material')
            rgba = (0.5, 0.5, 0.5, 1.0)
            if mat is not None:
                inline = mat.find('color')
                if inline is not None:
                    rgba = tuple(_floats(inline.get('rgba')))
                elif mat.get('name') in colours:
                    rgba = colours[mat.get('name')]
                else:
                    raise InvalidParameterError(f'material {mat.get("name")!r} has no colour')
            xyz, rot = _origin(vis)
            out.append(Visual(link.get('name'), shape.tag, size, xyz, rot, rgba))
    return out


def read_fixed_joint(child: str, source: str | None = None) -> FixedJoint:
    """The fixed joint whose child is ``child`` (e.g. ``camera_link``).

    Raises
    ------
    InvalidParameterError
        No fixed joint has that child.
    """
    root = _urdf_root(source)
    for joint in root.findall('joint'):
        if joint.get('type') == 'fixed' and joint.find('child').get('link') == child:
            xyz, rot = _origin(joint)
            return FixedJoint(joint.get('name'), joint.find('parent').get('link'), child,
                              xyz, rot)
    raise InvalidParameterError(f'URDF has no fixed joint to {child!r}')
