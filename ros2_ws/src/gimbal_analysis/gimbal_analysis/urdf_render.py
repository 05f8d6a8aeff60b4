"""A PNG rendering of the gimbal's URDF visual geometry with matplotlib (the Foxglove app is not
available offline): ``ros2 run gimbal_analysis render_urdf --out gimbal.png [--q AZ EL]``.

Each visual (:func:`gimbal_model.urdf_io.read_visuals`) is placed by the frame tree
(:class:`gimbal_model.frames.GimbalFrames`) at the joint angles given, drawn as polygons (boxes
as their six faces, cylinders as a side and two caps), with the link frames' axes and the LOS
ray along ``camera_link``'s x axis.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from gimbal_model.frames import GimbalFrames
from gimbal_model.urdf_io import Visual, read_visuals

#: The poses drawn by default: (title, azimuth, elevation) in rad.
DEFAULT_POSES = (('azimuth 0.6 rad, elevation 1.9 rad', 0.6, 1.9),
                 ('azimuth -0.9 rad, elevation 1.2 rad', -0.9, 1.2))
_SEGMENTS = 24


def visual_faces(visual: Visual) -> list[np.ndarray]:
    """The polygons (each an (n, 3) array, in the visual's own frame) of a box or cylinder
    (a sphere as a 12-sided polyhedron of latitude bands)."""
    if visual.kind == 'box':
        hx, hy, hz = (0.5 * s for s in visual.size_m)
        c = np.array([[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1)
                      for sz in (-1, 1)])
        quads = ((0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4),
                 (1, 3, 7, 5))
        return [c[list(q)] for q in quads]
    a = np.linspace(0.0, 2.0 * np.pi, _SEGMENTS, endpoint=False)
    if visual.kind == 'cylinder':
        r, length = visual.size_m
        ring = np.column_stack([r * np.cos(a), r * np.sin(a), np.zeros_like(a)])
        top, bottom = ring + [0, 0, 0.5 * length], ring - [0, 0, 0.5 * length]
        sides = [np.array([bottom[i], bottom[i - 1], top[i - 1], top[i]])
                 for i in range(_SEGMENTS)]
        return sides + [top, bottom]
    (r,) = visual.size_m
    lat = np.linspace(-0.5 * np.pi, 0.5 * np.pi, 7)
    faces = []
    for lo, hi in zip(lat[:-1], lat[1:]):
        for i in range(_SEGMENTS):
            pts = [(lo, a[i]), (lo, a[i - 1]), (hi, a[i - 1]), (hi, a[i])]
            faces.append(np.array([[r * np.cos(p) * np.cos(t), r * np.cos(p) * np.sin(t),
                                    r * np.sin(p)] for p, t in pts]))
    return faces


def world_faces(q_rad, rotation_world_from_base=None, visuals=None, frames=None) -> list:
    """``[(polygon in world (n, 3), rgba)]`` of every visual at joint angles ``q_rad``."""
    frames = frames or GimbalFrames.from_urdf()
    poses = frames.world_poses(q_rad, np.eye(3) if rotation_world_from_base is None
                               else rotation_world_from_base)
    out = []
    for v in (read_visuals() if visuals is None else visuals):
        p, r = poses[v.link]
        for face in visual_faces(v):
            out.append((p + (face @ v.rotation.T + v.xyz_m) @ r.T, v.rgba))
    return out


def render(path: str, poses=DEFAULT_POSES, dpi: int = 120) -> str:
    """Draw the gimbal at each ``(title, azimuth_rad, elevation_rad)`` side by side into the
    PNG ``path``; returns the path."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    frames, visuals = GimbalFrames.from_urdf(), read_visuals()
    fig = plt.figure(figsize=(5.2 * len(poses), 5.4))
    for k, (title, az, el) in enumerate(poses):
        ax = fig.add_subplot(1, len(poses), k + 1, projection='3d')
        faces = world_faces((az, el), None, visuals, frames)
        ax.add_collection3d(Poly3DCollection([f for f, _ in faces],
                                             facecolors=[c for _, c in faces],
                                             edgecolors=(0, 0, 0, 0.25), linewidths=0.3))
        world = frames.world_poses((az, el), np.eye(3))
        for name in ('base_link', 'azimuth_link', 'elevation_link', 'camera_link'):
            p, r = world[name]
            for axis, colour in zip(r.T, ('r', 'g', 'b')):
                ax.quiver(*p, *(0.06 * axis), color=colour, linewidth=1.0)
        p, r = world['camera_link']
        ax.quiver(*p, *(0.25 * r[:, 0]), color=(0.1, 0.7, 0.2), linewidth=2.0)
        ax.text(*(p + 0.26 * r[:, 0]), 'LOS', color=(0.1, 0.5, 0.2))
        lim = 0.2
        ax.set(xlim=(-lim, lim), ylim=(-lim, lim), zlim=(-lim, lim), xlabel='x world (m)',
               ylabel='y world (m)', zlabel='z world (m)', title=title)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=18, azim=-60)
    fig.suptitle('gimbal.urdf visual geometry (frames: x red, y green, z blue)')
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def main(argv=None) -> int:
    """Command line of ``ros2 run gimbal_analysis render_urdf``; returns the exit status."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--out', required=True, help='PNG to write')
    ap.add_argument('--q', nargs=2, type=float, metavar=('AZ', 'EL'), action='append',
                    help='joint angles (rad) of a pose to draw; repeat for several '
                         '(default: two poses)')
    args = ap.parse_args(argv)
    poses = DEFAULT_POSES if not args.q else tuple(
        (f'azimuth {az:g} rad, elevation {el:g} rad', az, el) for az, el in args.q)
    print(render(args.out, poses))
    return 0


if __name__ == '__main__':
    sys.exit(main())
