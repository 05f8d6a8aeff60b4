"""The README's parameter tables, generated from the nodes' schemas (:mod:`gimbal_ros.schema`).

``python -m gimbal_bringup.param_docs --write README.md`` rewrites the block between the
markers; ``--check README.md`` exits 1 when it has drifted (``tests/test_parameter_schema.py``
does the same check).
"""
from __future__ import annotations

import argparse
import sys

BEGIN = '<!-- BEGIN generated parameter tables (python -m gimbal_bringup.param_docs) -->'
END = '<!-- END generated parameter tables -->'


def node_schemas() -> dict:
    """``{executable: schema}`` of every node of the stack, in the README's order."""
    from gimbal_analysis.commander_node import PARAMETERS as COMMANDER
    from gimbal_analysis.recorder_node import PARAMETERS as RECORDER
    from gimbal_analysis.view_node import PARAMETERS as VIEW
    from gimbal_control.parameters import CONTROLLER_SCHEMA
    from gimbal_mavlink.mavlink_node import PARAMETERS as MAVLINK
    from gimbal_sim.parameters import SIM_SCHEMA
    from los_stabilizer.parameters import STABILIZER_SCHEMA
    return {'gimbal_sim gimbal_sim_node': SIM_SCHEMA,
            'gimbal_control gimbal_controller_node': CONTROLLER_SCHEMA,
            'los_stabilizer los_stabilizer_node': STABILIZER_SCHEMA,
            'gimbal_analysis bag_recorder': RECORDER,
            'gimbal_analysis scenario_commander': COMMANDER,
            'gimbal_analysis gimbal_view': VIEW,
            'gimbal_mavlink mavlink_gimbal': MAVLINK}


def generated_block() -> str:
    """The README's generated block: every node's parameter table between the markers."""
    parts = [BEGIN]
    for executable, schema in node_schemas().items():
        parts += ['', f'#### `{schema.node_name}` (`ros2 run {executable}`)', '',
                  schema.markdown()]
    parts += ['', END]
    return '\n'.join(parts)


def replace_block(text: str) -> str:
    """``text`` with the generated block in place of the old one (ValueError without markers)."""
    try:
        a, b = text.index(BEGIN), text.index(END) + len(END)
    except ValueError:
        raise ValueError(f'no "{BEGIN}" ... "{END}" markers') from None
    return text[:a] + generated_block() + text[b:]


def main(argv=None) -> int:
    """Command line of ``python -m gimbal_bringup.param_docs``; returns the exit status."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument('--write', metavar='README', help='rewrite the block in this file')
    mode.add_argument('--check', metavar='README', help='exit 1 if the block has drifted')
    args = ap.parse_args(argv)
    path = args.write or args.check
    with open(path, encoding='utf-8') as fh:
        text = fh.read()
    new = replace_block(text)
    if args.check:
        if new != text:
            print(f'{path}: the parameter tables differ from the schemas; run python -m '
                  f'gimbal_bringup.param_docs --write {path}', file=sys.stderr)
            return 1
        return 0
    with open(path, 'w', encoding='utf-8') as fh:
        fh.write(new)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
