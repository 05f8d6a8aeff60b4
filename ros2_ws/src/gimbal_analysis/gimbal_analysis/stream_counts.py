"""Stored against published, per stream, for one recorded run.

``python -m gimbal_analysis.stream_counts RUN_DIR [--exact]``: ``RUN_DIR`` holds ``bag/`` and
the node logs (``*.log``, as ``run_stack.sh`` writes them). Every node prints its published
counts when it stops (``published: /topic=N ...``, :mod:`gimbal_ros.accounting`); the bag's
``metadata.yaml`` has the stored counts, and the recorder's accounting (``custom_data``) the
gaps it saw in the stamps. One line per stream: ``stored/published``. With ``--exact`` (a
lockstep run, where nothing may be lost) any difference exits 1.
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import sys

import yaml

from gimbal_ros.accounting import ACCOUNTING_KEY, parse_published


def bag_metadata(bag: str) -> dict:
    """The ``rosbag2_bagfile_information`` of the bag folder ``bag``'s ``metadata.yaml``."""
    with open(os.path.join(bag, 'metadata.yaml')) as fh:
        return yaml.safe_load(fh)['rosbag2_bagfile_information']


def stored_counts(meta: dict) -> dict[str, int]:
    """Messages stored per topic, from the bag's metadata ``meta``."""
    return {t['topic_metadata']['name']: int(t['message_count'])
            for t in meta['topics_with_message_count']}


def recorder_accounting(meta: dict) -> dict:
    """The recorder's per-topic accounting from ``custom_data`` ({} for other bags)."""
    raw = (meta.get('custom_data') or {}).get(ACCOUNTING_KEY)
    return json.loads(raw) if raw else {}


def published_counts(run_dir: str) -> dict[str, int]:
    """Messages published per topic, summed over the ``published:`` lines of the run's logs."""
    out: dict[str, int] = {}
    for log in sorted(glob.glob(os.path.join(run_dir, '*.log'))):
        with open(log, errors='replace') as fh:
            for topic, n in parse_published(fh.read()).items():
                out[topic] = out.get(topic, 0) + n
    return out


def compare(run_dir: str) -> list[dict]:
    """Rows ``{topic, stored, published, missing}`` for every stream a node counted."""
    meta = bag_metadata(os.path.join(run_dir, 'bag'))
    stored, acc = stored_counts(meta), recorder_accounting(meta)
    rows = []
    for topic, published in sorted(published_counts(run_dir).items()):
        if topic not in stored:
            continue  # not recorded (not in the recorder's topics)
        rows.append({'topic': topic, 'stored': stored[topic], 'published': published,
                     'missing': acc.get(topic, {}).get('missing')})
    return rows


def main(argv=None) -> int:
    """Command line of ``python -m gimbal_analysis.stream_counts``; returns the exit status."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('run_dir')
    ap.add_argument('--exact', action='store_true',
                    help='exit 1 unless every stream stored exactly what was published')
    args = ap.parse_args(argv)
    try:
        rows = compare(args.run_dir)
    except (OSError, KeyError, yaml.YAMLError) as exc:
        print(f'stream_counts: cannot read {args.run_dir}: {exc}', file=sys.stderr)
        return 2
    if not rows:
        print('stream_counts: no published counts in the node logs', file=sys.stderr)
        return 1 if args.exact else 0
    short = [r for r in rows if r['stored'] != r['published']]
    print('stored/published: ' + ', '.join(
        f"{r['topic']} {r['stored']}/{r['published']}"
        + (f" (gaps in the stamps: {r['missing']})" if r['missing'] else '') for r in rows))
    if short:
        print('incomplete: ' + ', '.join(f"{r['topic']} lost {r['published'] - r['stored']}"
                                         for r in short))
    return 1 if (args.exact and short) else 0


if __name__ == '__main__':
    sys.exit(main())
