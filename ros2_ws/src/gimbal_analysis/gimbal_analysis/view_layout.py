"""The shipped Foxglove layout (``config/foxglove_layout.json``), built with the Foxglove SDK's
layout types: a 3D view (the URDF from ``/robot_description`` moved by ``/tf``, the LOS and
target rays), and plots of the LOS error, the torques and the tracking (joint positions against
the references). It names only channels :mod:`gimbal_analysis.view_node` serves, and every one
of them but the rays is also in the recorder's bags, so the layout works live and on a bag.

``python -m gimbal_analysis.view_layout --write PATH`` writes it (the shipped file is this
output; a test checks they agree).
"""
from __future__ import annotations

import argparse
import json
import os
import re
import sys

#: Plot series: (message path, label). Indices: ``/los/error`` data [0] total, [1] azimuth,
#: [2] elevation (rad); torques [0] azimuth, [1] elevation (N m); references [0], [1] the
#: joint positions (rad).
LOS_ERROR_SERIES = (('/los/error.data[0]', 'LOS error total (rad)'),
                    ('/los/error.data[1]', 'LOS error azimuth (rad)'),
                    ('/los/error.data[2]', 'LOS error elevation (rad)'))
TORQUE_SERIES = (('/gimbal/torque_command.data[0]', 'torque azimuth (N m)'),
                 ('/gimbal/torque_command.data[1]', 'torque elevation (N m)'))
TRACKING_SERIES = (('/gimbal/joint_states.position[0]', 'azimuth (rad)'),
                   ('/gimbal/joint_reference.data[0]', 'azimuth reference (rad)'),
                   ('/gimbal/joint_states.position[1]', 'elevation (rad)'),
                   ('/gimbal/joint_reference.data[1]', 'elevation reference (rad)'))


def build_layout():
    """The layout as a ``foxglove.layouts.Layout``."""
    import foxglove.layouts as fl

    from gimbal_analysis.view_streams import RAYS_TOPIC

    def plot(title, series):
        return fl.PlotPanel(title=title, config=fl.PlotConfig(
            paths=[fl.PlotSeries(value=path, label=label) for path, label in series]))

    three_d = fl.ThreeDeePanel(title='gimbal', config=fl.ThreeDeeConfig(
        fixed_frame='world', follow_tf='base_link',
        layers={
            'grid': fl.BaseRendererGridLayerSettings(frame_id='world', size=2.0,
                                                     divisions=20.0),
            'urdf': fl.BaseRendererUrdfLayerSettings(
                label='gimbal URDF', source_type='topic', topic='/robot_description',
                control_mode='transforms', display_mode='visual'),
        },
        topics={RAYS_TOPIC: fl.BaseRendererSceneUpdateTopicSettings(visible=True)}))
    return fl.Layout(content=fl.SplitContainer(direction='row', items=[
        fl.SplitItem(proportion=3, content=three_d),
        fl.SplitItem(proportion=2, content=fl.SplitContainer(direction='column', items=[
            fl.SplitItem(proportion=1, content=plot('LOS error', LOS_ERROR_SERIES)),
            fl.SplitItem(proportion=1, content=plot('torques', TORQUE_SERIES)),
            fl.SplitItem(proportion=1, content=plot('tracking', TRACKING_SERIES)),
        ])),
    ]))


def layout_json() -> str:
    """The layout file's text (indented JSON, one trailing newline)."""
    return json.dumps(json.loads(build_layout().to_json()), indent=2, sort_keys=True) + '\n'


def layout_topics(text: str) -> set[str]:
    """Every topic a layout's text names: the message paths' topics (``/a/b.field[0]`` ->
    ``/a/b``) and the 3D panel's topic keys and URDF topic."""
    data = json.loads(text)
    names = set()

    def walk(node):
        if isinstance(node, dict):
            for key, value in node.items():
                if key == 'topics' and isinstance(value, dict):
                    names.update(value)
                elif key in ('value', 'topic') and isinstance(value, str) and \
                        value.startswith('/'):
                    names.add(re.split(r'[.\[{]', value, maxsplit=1)[0])
                walk(value)
        elif isinstance(node, list):
            for item in node:
                walk(item)
    walk(data)
    return names


def shipped_layout_path() -> str:
    """The installed layout (share/gimbal_analysis/config), else the source tree's."""
    here = os.path.dirname(os.path.abspath(__file__))
    candidates = [os.path.join(here, '..', 'config', 'foxglove_layout.json')]
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.insert(0, os.path.join(get_package_share_directory('gimbal_analysis'),
                                          'config', 'foxglove_layout.json'))
    except Exception:  # noqa: BLE001 - no ament index
        pass
    for path in candidates:
        if os.path.isfile(path):
            return os.path.normpath(path)
    raise FileNotFoundError('foxglove_layout.json not found in: ' + ', '.join(candidates))


def main(argv=None) -> int:
    """Command line of ``python -m gimbal_analysis.view_layout``; returns the exit status."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--write', metavar='PATH', help='write the layout there (default: stdout)')
    args = ap.parse_args(argv)
    text = layout_json()
    if args.write:
        with open(args.write, 'w', encoding='utf-8') as fh:
            fh.write(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
