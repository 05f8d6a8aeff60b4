"""Read a stack bag (rosbag2, MCAP or sqlite3) into plain numpy arrays, with a progress bar."""
from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader

from gimbal_model.rotations import quaternion_matrices
from gimbal_ros.accounting import ACCOUNTING_KEY
from gimbal_ros.cdr import decode_float64_array, decode_imu, decode_joint_state
from gimbal_ros.messages import is_timed_target

from .bag_columns import read_columns

NEEDED = ('/gimbal/joint_states', '/gimbal/controller_state', '/gimbal/torque_command',
          '/sim/base_truth', '/los/error', '/gimbal/joint_target', '/los/target',
          '/gimbal/joint_reference', '/diagnostics')
#: The simulator's DiagnosticStatus name (its last one carries the run's valid_realtime).
SIM_STATUS_NAME = 'gimbal_sim: plant'


def _ctl_width(fields: tuple) -> int:
    """How many leading fields of ``/gimbal/controller_state`` every law has: 11 since it
    carries ``stamp_s`` (the joint state it answers), 10 in bags recorded before."""
    return 11 if tuple(fields[10:11]) == ('stamp_s',) else 10


@dataclass
class BagData:
    """Arrays of one run. Times in s (sim time in lockstep)."""

    path: str
    js_t: np.ndarray = None          # joint-state stamps
    js_rx: np.ndarray = None         # bag receive time of the joint states
    q: np.ndarray = None             # (N, 2) rad
    qd: np.ndarray = None
    effort: np.ndarray = None        # applied torque (N m)
    ctl_t: np.ndarray = None         # time of each controller_state (see read_bag)
    ctl_fields: tuple = ()
    ctl: np.ndarray = None           # (M, k) controller_state, common fields only
    tau_t: np.ndarray = None
    tau: np.ndarray = None
    ref_t: np.ndarray = None
    ref: np.ndarray = None           # (R, 6)
    truth_t: np.ndarray = None
    truth_r: np.ndarray = None       # (T, 3, 3) R_WB
    truth_omega: np.ndarray = None   # (T, 3) base angular velocity (rad/s, base frame)
    los_t: np.ndarray = None
    los_stamp: np.ndarray = None     # /los/error stamp_s (the IMU/joint-state pair), if recorded
    los: np.ndarray = None           # (L, 5) /los/error
    commands: list = field(default_factory=list)   # (t acts at, topic, [az, el])
    counts: dict = field(default_factory=dict)
    metadata_counts: dict = field(default_factory=dict)
    sim_status: dict = field(default_factory=dict)   # the simulator's last diagnostics values
    recording: dict = field(default_factory=dict)    # the recorder's accounting (custom_data)


def read_bag(path: str, progress: bool = True, at_once: bool = True) -> BagData:
    """Deserialize the topics the analysis needs (others are only counted).

    ``at_once``: the 1 kHz streams whose messages are all alike are read as columns
    (:mod:`.bag_columns`), the others message by message; ``False`` reads every message on its
    own. The result is the same. A realistic 15 s ``shake_hold`` bag (120 000 messages): 0.97 s
    against 1.73 s, of which the columns 0.07 s; the rest is rosbags' MCAP reader.
    """
    import yaml
    data = BagData(str(path))
    meta = yaml.safe_load(open(Path(path) / 'metadata.yaml'))['rosbag2_bagfile_information']
    data.metadata_counts = {t['topic_metadata']['name']: t['message_count']
                            for t in meta['topics_with_message_count']}
    raw_accounting = (meta.get('custom_data') or {}).get(ACCOUNTING_KEY)
    if raw_accounting:
        import json
        data.recording = json.loads(raw_accounting)
    total = max(meta['message_count'], 1)
    rows = {k: [] for k in NEEDED}
    times = {k: [] for k in NEEDED}
    raws = {k: [] for k in COLUMNS}  # the 1 kHz streams, decoded at once after the loop
    counts: dict[str, int] = {}
    with AnyReader([Path(path)]) as reader:
        seen, next_report = 0, 0.1
        for conn, t_ns, raw in reader.messages():
            topic = conn.topic
            counts[topic] = counts.get(topic, 0) + 1
            seen += 1
            if progress and seen / total >= next_report:
                bar = '#' * int(20 * seen / total)
                print(f'\r  reading {Path(path).name}: [{bar:<20s}] {100 * seen / total:3.0f} %',
                      end='', file=sys.stderr, flush=True)
                next_report += 0.1
            if topic not in rows:
                continue
            times[topic].append(t_ns * 1e-9)
            if topic in raws:
                if conn.msgtype == COLUMNS[topic][0]:
                    raws[topic].append(raw)
                    continue
                # Another type on this topic: the stream is read message by message, in order.
                _add_stream(data, rows, topic, raws.pop(topic), reader, at_once)
            _add_row(data, rows, topic, reader.deserialize(raw, conn.msgtype), t_ns)
        if progress:
            print(file=sys.stderr)
        for topic, stream in raws.items():
            _add_stream(data, rows, topic, stream, reader, at_once)
    data.counts = counts
    js = np.array(rows['/gimbal/joint_states']).reshape(-1, 7)
    data.js_t, data.q, data.qd, data.effort = js[:, 0], js[:, 1:3], js[:, 3:5], js[:, 5:7]
    data.js_rx = np.array(times['/gimbal/joint_states'])
    data.ctl_t = np.array(times['/gimbal/controller_state'])
    ctl_width = _ctl_width(data.ctl_fields)
    data.ctl = np.array(rows['/gimbal/controller_state']).reshape(-1, ctl_width)
    data.ctl_fields = data.ctl_fields[:ctl_width]
    data.tau_t = np.array(times['/gimbal/torque_command'])
    data.tau = np.array(rows['/gimbal/torque_command']).reshape(-1, 2)
    data.ref_t = np.array(times['/gimbal/joint_reference'])
    data.ref = np.array(rows['/gimbal/joint_reference']).reshape(-1, 6)
    tr = np.array(rows['/sim/base_truth']).reshape(-1, 8)
    data.truth_t, data.truth_r = tr[:, 0], quaternion_matrices(tr[:, 1:5]) if len(tr) else None
    data.truth_omega = tr[:, 5:8]
    data.los_t = np.array(times['/los/error'])
    # 6 fields since stamp_s was added (the pair's stamp); bags recorded before have 5.
    width = len(rows['/los/error'][0]) if rows['/los/error'] else 6
    los = np.array(rows['/los/error']).reshape(-1, width) if rows['/los/error'] else \
        np.zeros((0, 6))
    data.los = los[:, :5]
    data.los_stamp = los[:, 5] if width >= 6 else None
    # A controller_state's time is the stamp of the joint state it answers: its stamp_s. Bags
    # recorded before it carried one: in lockstep each one answers one joint state, in order
    # (stored = published on both), so its time is that state's stamp; the recorder's receive
    # time moves by a step or two with the order in which /clock and it arrive (a settling time
    # of one step-exact trajectory printed 0.585 s in one run, 0.587 s in another). Otherwise
    # (real time, or counts that differ) the receive time.
    if ctl_width == 11:
        data.ctl_t = data.ctl[:, 10].copy()
    elif data.sim_status.get('mode') == 'lockstep' and len(data.ctl_t) == len(data.js_t):
        data.ctl_t = data.js_t.copy()
    return data


#: The 1 kHz streams that :func:`read_bag` reads at once (:mod:`.bag_columns`): type, decoder.
COLUMNS = {'/gimbal/joint_states': ('sensor_msgs/msg/JointState', decode_joint_state),
           '/sim/base_truth': ('sensor_msgs/msg/Imu', decode_imu),
           '/gimbal/controller_state': ('std_msgs/msg/Float64MultiArray', decode_float64_array),
           '/gimbal/torque_command': ('std_msgs/msg/Float64MultiArray', decode_float64_array),
           '/gimbal/joint_reference': ('std_msgs/msg/Float64MultiArray', decode_float64_array),
           '/los/error': ('std_msgs/msg/Float64MultiArray', decode_float64_array)}


def _add_row(data: BagData, rows: dict, topic: str, msg, t_ns: int) -> None:
    """One deserialized message into ``rows`` (or ``data``, for the diagnostics and targets)."""
    if topic == '/gimbal/joint_states':
        rows[topic].append((msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec,
                            *msg.position[:2], *msg.velocity[:2], *msg.effort[:2]))
    elif topic == '/sim/base_truth':
        o, w = msg.orientation, msg.angular_velocity
        rows[topic].append((msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec,
                            o.x, o.y, o.z, o.w, w.x, w.y, w.z))
    elif topic == '/gimbal/controller_state':
        if not data.ctl_fields:
            data.ctl_fields = tuple(msg.layout.dim[0].label.split(':', 1)[1].split(','))
        rows[topic].append(np.asarray(msg.data[:_ctl_width(data.ctl_fields)], float))
    elif topic == '/diagnostics':
        for status in msg.status:
            if status.name == SIM_STATUS_NAME:
                data.sim_status = {kv.key: kv.value for kv in status.values}
                data.sim_status['message'] = status.message
    elif topic in ('/gimbal/joint_target', '/los/target'):
        # A timed target [az, el, stamp_s] acts at its stamp, not when it was logged.
        timed = is_timed_target(msg)
        data.commands.append((float(msg.data[2]) if timed else t_ns * 1e-9, topic,
                              list(msg.data[:2])))
    else:
        rows[topic].append(np.asarray(msg.data, float))


def _stream_rows(topic: str, cols: list | None, ctl_width: int):
    """The rows of a whole stream from its columns (:func:`.bag_columns.read_columns`), as
    :func:`_add_row` builds them one by one; ``None`` if the columns are not of that shape.
    ``ctl_width``: the controller states' common fields (:func:`_ctl_width`)."""
    if cols is None:
        return None
    if topic == '/gimbal/joint_states':  # stamp, position, velocity, effort
        if len(cols) != 4 or any(c.shape[1] < 2 for c in cols[1:]):
            return None
        return np.column_stack([cols[0], cols[1][:, :2], cols[2][:, :2], cols[3][:, :2]])
    if topic == '/sim/base_truth':  # stamp, orientation, its covariance, angular velocity, ...
        return np.column_stack([cols[0], cols[1], cols[3]]) if len(cols) == 6 else None
    if len(cols) != 1:  # a Float64MultiArray: its data
        return None
    if topic == '/gimbal/controller_state':
        return list(cols[0][:, :ctl_width]) if cols[0].shape[1] >= ctl_width else None
    return list(cols[0])


def _add_stream(data: BagData, rows: dict, topic: str, stream: list, reader,
                at_once: bool) -> None:
    """A whole 1 kHz stream into ``rows``: at once when its messages are alike, else message by
    message (:func:`_add_row`); the rows are the same either way (``tests/test_bag_columns.py``).
    """
    if not stream:
        return
    msgtype, decoder = COLUMNS[topic]
    if topic == '/gimbal/controller_state' and not data.ctl_fields:  # the first one's labels
        _add_row(data, {topic: []}, topic, reader.deserialize(stream[0], msgtype), 0)
    whole = (_stream_rows(topic, read_columns(stream, decoder), _ctl_width(data.ctl_fields))
             if at_once else None)
    if whole is not None:
        rows[topic].extend(whole)
        return
    for raw in stream:
        _add_row(data, rows, topic, reader.deserialize(raw, msgtype), 0)
