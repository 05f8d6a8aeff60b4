"""Crash-safe recording: periodic MCAP chunk flush, and ``reindex_bag`` for a killed recorder.

A recorder killed with SIGKILL leaves a rosbag2 folder with no ``metadata.yaml`` and an MCAP
file with no summary or footer, often ending inside a record; neither rosbags nor ``ros2 bag``
opens it. Two pieces make such a bag usable:

* :func:`flush_chunk`: the recorder closes the open MCAP chunk and flushes the file every
  ``flush_period_s``, so everything older than that period is on disk as complete chunks (the
  kernel keeps written pages when the process dies; an ``fsync`` is not needed for that).
* :func:`reindex` (CLI ``ros2 run gimbal_analysis reindex_bag BAG``, the counterpart of
  ``ros2 bag reindex``): reads the file front to back with the ``mcap`` stream reader, keeps
  every complete record up to the first truncated one, and writes a complete bag in place. The
  original file is kept next to it as ``<name>.mcap.truncated`` (nothing is deleted).
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore


class BagRecoveryError(RuntimeError):
    """The folder is not a recoverable rosbag2/MCAP bag (the message says why)."""


def flush_chunk(writer: Writer) -> bool:
    """Close the open MCAP chunk of a rosbags ``Writer`` and flush the file to the kernel.

    Relies on rosbags' ``McapWriter`` (``writer.storage``: ``chunk``, ``close_chunk()``,
    ``bio``), pinned at rosbags 0.11.9; ``tests/test_hardening.py`` checks it end to end.
    Returns ``True`` when a chunk was written.
    """
    storage = writer.storage
    if storage is None or not storage.chunk.bio.tell():
        return False
    storage.close_chunk()
    storage.bio.flush()
    return True


@dataclass
class RecoveryReport:
    """What :func:`reindex` found and kept."""

    bag: Path
    complete: bool                   # the bag was already complete; nothing was written
    messages: dict[str, int] = field(default_factory=dict)  # topic -> messages kept
    last_time_ns: int = 0            # log time of the last message kept
    stopped_at: str = ''             # why reading stopped (truncation), empty if at the footer

    def summary(self) -> str:
        """One line: what the recovery kept, up to when, and where the file ended."""
        if self.complete:
            return f'{self.bag}: complete bag (metadata.yaml and MCAP summary); nothing to do'
        total = sum(self.messages.values())
        return (f'{self.bag}: recovered {total} messages up to t = {self.last_time_ns * 1e-9:.3f}'
                f' s ({", ".join(f"{t}={n}" for t, n in self.messages.items())}); '
                f'stopped at: {self.stopped_at or "end of file"}')


def _mcap_file(bag: Path) -> Path:
    if not bag.is_dir():
        raise BagRecoveryError(f'{bag} is not a bag folder')
    files = sorted(bag.glob('*.mcap'))
    if len(files) != 1:
        raise BagRecoveryError(f'{bag} holds {len(files)} .mcap files; expected exactly 1')
    return files[0]


def _is_complete(bag: Path) -> bool:
    if not (bag / 'metadata.yaml').exists():
        return False
    from rosbags.rosbag2 import Reader
    try:
        with Reader(bag):
            return True
    except Exception:  # noqa: BLE001 - any reader failure means "not complete"
        return False


def reindex(bag: str | os.PathLike, typestore=None) -> RecoveryReport:
    """Make a bag whose recorder was killed readable again, in place.

    Parameters
    ----------
    bag : path
        The rosbag2 folder (one ``.mcap`` file).
    typestore : rosbags Typestore, optional
        Message definitions for the rewritten schemas (default ROS 2 Jazzy).

    Returns
    -------
    RecoveryReport
        Messages kept per topic, the last time kept and where reading stopped.

    Raises
    ------
    BagRecoveryError
        Not a bag folder, no readable MCAP header, or no complete message at all.
    """
    bag = Path(bag)
    src = _mcap_file(bag)
    if _is_complete(bag):
        return RecoveryReport(bag, complete=True)
    typestore = typestore or get_typestore(Stores.ROS2_JAZZY)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[Message] = []
    stopped_at = ''
    with open(src, 'rb') as fh:
        try:
            for record in StreamReader(fh, validate_crcs=True).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    messages.append(record)
        except (McapError, EOFError, ValueError) as exc:  # truncated record or chunk
            stopped_at = f'{type(exc).__name__} at byte {fh.tell()} of {src.stat().st_size}'
    if not messages:
        raise BagRecoveryError(f'{src}: no complete message found ({stopped_at or "empty"})')
    tmp_root = bag.parent / f'.reindex-{bag.name}-{os.getpid()}'
    tmp_bag = tmp_root / bag.name
    tmp_root.mkdir()
    report = RecoveryReport(bag, complete=False, stopped_at=stopped_at)
    try:
        writer = Writer(tmp_bag, version=9, storage_plugin=StoragePlugin.MCAP)
        writer.open()
        conns = {}
        for cid, ch in sorted(channels.items()):
            msgtype = schemas[ch.schema_id].name if ch.schema_id in schemas else None
            if msgtype is None:
                raise BagRecoveryError(f'channel {ch.topic}: schema {ch.schema_id} missing')
            conns[cid] = writer.add_connection(ch.topic, msgtype, typestore=typestore,
                                               serialization_format=ch.message_encoding)
            report.messages[ch.topic] = 0
        for m in sorted(messages, key=lambda m: m.log_time):
            if m.channel_id not in conns:
                continue
            writer.write(conns[m.channel_id], m.log_time, m.data)
            report.messages[channels[m.channel_id].topic] += 1
            report.last_time_ns = max(report.last_time_ns, m.log_time)
        writer.close()
        new_mcap = tmp_bag / f'{bag.name}.mcap'
        src.rename(src.with_name(src.name + '.truncated'))
        shutil.move(str(new_mcap), str(bag / f'{bag.name}.mcap'))
        shutil.move(str(tmp_bag / 'metadata.yaml'), str(bag / 'metadata.yaml'))
    finally:
        shutil.rmtree(tmp_root, ignore_errors=True)
    report.messages = {t: n for t, n in report.messages.items() if n}
    return report


def main(argv=None) -> int:
    """Command line of ``ros2 run gimbal_analysis reindex_bag``; returns the exit status."""
    ap = argparse.ArgumentParser(
        prog='reindex_bag',
        description='Make a bag left by a killed recorder readable (complete MCAP + '
                    'metadata.yaml, in place; the original is kept as .mcap.truncated).')
    ap.add_argument('bags', nargs='+', help='rosbag2 folders')
    args = ap.parse_args(argv)
    rc = 0
    for bag in args.bags:
        try:
            print(reindex(bag).summary())
        except BagRecoveryError as exc:
            print(f'reindex_bag: {exc}', file=sys.stderr)
            rc = 1
    return rc


if __name__ == '__main__':
    sys.exit(main())
