"""Recording and analysis: run_stack.sh -> MCAP bag -> rosbags / mcap readers -> analyze_bag."""
import json
import os
import re
import subprocess

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from gimbal_analysis.analyze import analyze
from gimbal_analysis.stream_counts import compare

pytestmark = [pytest.mark.dds, pytest.mark.slow]
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run_stack(out, *args):
    proc = subprocess.run(['bash', os.path.join(ROOT, 'scripts', 'run_stack.sh'), '--out',
                           str(out), *args], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc.stdout


def published_states(out) -> int:
    log = open(os.path.join(out, 'sim.log')).read()
    steps = int(re.search(r'done: (\d+) steps', log).group(1))
    return steps + 1  # state 0 plus one per step


def assert_lossless(out) -> dict:
    """Every stream a node counted is in the bag exactly as often as it was published."""
    rows = {r['topic']: r for r in compare(str(out))}
    assert rows['/gimbal/joint_states']['published'] == published_states(out)
    for topic in ('/gimbal/joint_states', '/gimbal/torque_command', '/gimbal/controller_state',
                  '/gimbal/joint_reference', '/gimbal/base_imu', '/sim/base_truth',
                  '/los/error', '/clock'):
        assert rows[topic]['published'] > 0, topic
    assert all(r['stored'] == r['published'] for r in rows.values()), rows
    # The loop itself produced every sample (no lockstep timeout: every state was answered),
    # so the stamped streams have no gaps either.
    timeouts = int(re.search(r'(\d+) lockstep timeouts', open(os.path.join(out, 'sim.log'))
                             .read()).group(1))
    assert timeouts == 0
    assert all(not r['missing'] for r in rows.values()), rows
    return rows


@pytest.fixture(scope='module')
def lockstep_bag(tmp_path_factory):
    out = tmp_path_factory.mktemp('lockstep')
    run_stack(out, '--scenario', 'trapezoid_azimuth', '--duration', '3.0')
    return out


def test_bag_opens_with_rosbags_and_mcap_and_counts_match(lockstep_bag):
    bag = lockstep_bag / 'bag'
    import yaml
    meta = yaml.safe_load(open(bag / 'metadata.yaml'))['rosbag2_bagfile_information']
    assert meta['storage_identifier'] == 'mcap'
    expected = {t['topic_metadata']['name']: t['message_count']
                for t in meta['topics_with_message_count']}
    counts = {}
    with AnyReader([bag]) as reader:
        for conn, _, raw in reader.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == '/gimbal/joint_states' and counts[conn.topic] == 1:
                msg = reader.deserialize(raw, conn.msgtype)
                assert list(msg.name) == ['azimuth', 'elevation']
    assert {k: v for k, v in counts.items()} == {k: v for k, v in expected.items() if v}
    mcap_files = [f for f in os.listdir(bag) if f.endswith('.mcap')]
    with open(bag / mcap_files[0], 'rb') as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert {s.encoding for s in summary.schemas.values()} == {'ros2msg'}
        assert {c.message_encoding for c in summary.channels.values()} == {'cdr'}
        mcap_counts = {summary.channels[cid].topic: n
                       for cid, n in summary.statistics.channel_message_counts.items()}
    assert {k: v for k, v in mcap_counts.items() if v} == {k: v for k, v in expected.items() if v}
    assert counts['/gimbal/joint_states'] == published_states(lockstep_bag)
    assert_lossless(lockstep_bag)


def test_bag_has_the_3d_scene_tf_and_robot_description(lockstep_bag):
    """/tf at 50 Hz of the joint-state stamps (world -> base_link -> azimuth_link ->
    elevation_link -> camera_link, the base from the truth, the joints from the states) and the
    URDF on /robot_description, readable by rosbags and by mcap's ROS 2 decoder."""
    from mcap_ros2.decoder import DecoderFactory
    from gimbal_model.kinematics import DH_TABLE, dh_rotation, los_vector
    from gimbal_model.rotations import quaternion_matrix
    bag = lockstep_bag / 'bag'
    states, tfs, description = {}, [], None
    with AnyReader([bag]) as reader:
        for conn, _, raw in reader.messages():
            if conn.topic == '/gimbal/joint_states':
                m = reader.deserialize(raw, conn.msgtype)
                states[(m.header.stamp.sec, m.header.stamp.nanosec)] = list(m.position)
            elif conn.topic == '/tf':
                tfs.append(reader.deserialize(raw, conn.msgtype))
            elif conn.topic == '/robot_description':
                description = reader.deserialize(raw, conn.msgtype).data
    assert description is not None and '<robot name="gimbal">' in description
    assert len(tfs) == pytest.approx(len(states) / 20, abs=2)  # 50 Hz of a 1 kHz loop
    for tf in tfs:
        frames = [(t.header.frame_id, t.child_frame_id) for t in tf.transforms]
        assert frames == [('world', 'base_link'), ('base_link', 'azimuth_link'),
                          ('azimuth_link', 'elevation_link'), ('elevation_link', 'camera_link')]
        stamp = tf.transforms[1].header.stamp
        q = states[(stamp.sec, stamp.nanosec)]
        for t, (theta, row) in zip(tf.transforms[1:3], zip(q, DH_TABLE)):
            r = t.transform.rotation
            np.testing.assert_allclose(quaternion_matrix(r.x, r.y, r.z, r.w),
                                       dh_rotation(theta, row[1]), atol=1e-12)
        # camera_link: x along the LOS of eq. (1), in the base frame
        r_cam = [quaternion_matrix(*(getattr(t.transform.rotation, k) for k in 'xyzw'))
                 for t in tf.transforms[1:]]
        np.testing.assert_allclose((r_cam[0] @ r_cam[1] @ r_cam[2])[:, 0], los_vector(q),
                                   atol=1e-12)
    mcap_file = next(f for f in os.listdir(bag) if f.endswith('.mcap'))
    with open(bag / mcap_file, 'rb') as fh:
        decoded = [m for _, _, _, m in make_reader(fh, decoder_factories=[DecoderFactory()])
                   .iter_decoded_messages(topics=['/tf', '/robot_description'])]
    assert len(decoded) == len(tfs) + 1
    assert decoded[0].data == description


@pytest.mark.parametrize('sim_time', [True, False], ids=['sim-clock', 'reception-time'])
def test_lockstep_loses_nothing_with_a_slow_recorder(tmp_path, sim_time):
    """The recorder takes 0.5 ms per message (about 4 ms per step against the loop's fraction
    of that): the simulator waits for it (lockstep_window_steps) and the bag is complete.
    Both ways the recorder takes messages: stamped with the sim clock in the executor's
    callbacks (run_stack's lockstep default), and with use_sim_time false, stamped with the DDS
    reception time by its own thread (gimbal_ros.reception)."""
    out = run_stack(tmp_path, '--scenario', 'shake_hold', '--duration', '1.0',
                    '--recorder-param', 'write_delay_s:=0.0005',
                    *([] if sim_time else ['--recorder-param', 'use_sim_time:=false']))
    assert 'incomplete' not in out
    assert_lossless(tmp_path)
    waits = int(re.search(r'(\d+) waits for the recorder',
                          open(tmp_path / 'sim.log').read()).group(1))
    assert waits > 0  # the window was exercised
    with AnyReader([tmp_path / 'bag']) as reader:
        first_ns = next(t for c, t, _ in reader.messages() if c.topic == '/gimbal/joint_states')
    assert (first_ns < 10**12) == sim_time  # sim time starts at 0; the wall clock is the epoch


def test_law_gain_set_and_overlay_reach_the_nodes(tmp_path):
    run_stack(tmp_path, '--scenario', 'trapezoid_azimuth', '--duration', '0.5', '--law',
              'adaptive', '--gains', 'paper', '--overlay', 'encoder_16bit')
    log = open(tmp_path / 'controller.log').read()
    assert "controller 'adaptive' ready" in log
    rows = analyze([str(tmp_path / 'bag')], str(tmp_path / 'a'), plots=False, progress=False)
    assert rows[0]['law'] == 'adaptive'
    lsb = 2 * 3.141592653589793 / 65536  # the overlay's 16-bit encoder
    with AnyReader([tmp_path / 'bag']) as reader:
        q = [list(reader.deserialize(raw, c.msgtype).position)
             for c, _, raw in reader.messages() if c.topic == '/gimbal/joint_states']
    assert len(q) == published_states(tmp_path)
    assert all(abs(v / lsb - round(v / lsb)) < 1e-6 for row in q for v in row)


def test_the_composed_stack_records_the_separate_processes_run(lockstep_bag, tmp_path):
    """gimbal_bringup's gimbal_stack (simulator, controller and stabilizer as one process and
    one executor), lockstep: lossless, and step for step the run of the separate processes."""
    from gimbal_analysis.bag_io import read_bag
    run_stack(tmp_path, '--scenario', 'trapezoid_azimuth', '--duration', '3.0', '--composed')
    assert_lossless(tmp_path)
    composed, separate = (read_bag(str(out / 'bag'), progress=False)
                          for out in (tmp_path, lockstep_bag))
    np.testing.assert_array_equal(composed.js_t, separate.js_t)
    np.testing.assert_array_equal(composed.q, separate.q)
    np.testing.assert_array_equal(composed.tau, separate.tau)


def test_a_monitoring_rate_thins_the_monitoring_topics_and_leaves_the_loop_alone(lockstep_bag,
                                                                                 tmp_path):
    """``--monitor-rate 250`` (every node's ``monitor_rate_hz``), lockstep, composed: the loop's
    topics are the full-rate run's sample for sample; ``/sim/base_truth``, ``/los/error`` and
    ``/gimbal/controller_state`` carry exactly the stamps 4 n ms, with the full-rate run's
    values at those stamps; lossless, and the recorder finds those streams' period 4 ms with
    nothing missing."""
    from gimbal_analysis.bag_io import read_bag
    run_stack(tmp_path, '--scenario', 'trapezoid_azimuth', '--duration', '3.0', '--composed',
              '--monitor-rate', '250')
    assert_lossless(tmp_path)
    full, thin = (read_bag(str(out / 'bag'), progress=False) for out in (lockstep_bag, tmp_path))
    for name in ('js_t', 'q', 'qd', 'effort', 'tau', 'ref'):
        np.testing.assert_array_equal(getattr(thin, name), getattr(full, name), err_msg=name)

    def at_4ms(t):
        return np.round(np.asarray(t) * 1e3).astype(int) % 4 == 0

    assert len(full.truth_t) == len(full.js_t)  # one a step at full rate
    due = at_4ms(full.truth_t)
    np.testing.assert_array_equal(thin.truth_t, full.truth_t[due])
    np.testing.assert_array_equal(thin.truth_r, full.truth_r[due])
    due = at_4ms(full.los_stamp)
    np.testing.assert_array_equal(thin.los_stamp, full.los_stamp[due])
    np.testing.assert_array_equal(thin.los, full.los[due])
    due = at_4ms(full.ctl_t)
    np.testing.assert_array_equal(thin.ctl_t, full.ctl_t[due])
    np.testing.assert_array_equal(thin.ctl_t, thin.ctl[:, thin.ctl_fields.index('stamp_s')])
    same = [i for i, f in enumerate(full.ctl_fields) if f != 'compute_time_s']
    np.testing.assert_array_equal(thin.ctl[:, same], full.ctl[due][:, same])
    assert len(thin.truth_t) == len(full.js_t[at_4ms(full.js_t)]) > 700
    for topic in ('/sim/base_truth', '/los/error'):
        assert thin.recording[topic]['period_s'] == pytest.approx(4e-3, abs=1e-9), topic
        assert thin.recording[topic]['missing'] == 0, topic
    from gimbal_analysis.analyze import bag_metrics
    m_full, m_thin = bag_metrics(full), bag_metrics(thin)
    print('\nRMS at 1 kHz / at 250 Hz (mrad): ' + ', '.join(
        f"{k} {np.round(m_full[k]['rms'], 4)} / {np.round(m_thin[k]['rms'], 4)}"
        for k in ('los_error_true_mrad', 'tracking_error_mrad')))


@pytest.mark.parametrize('stack', [(), ('--composed',)], ids=['processes', 'composed'])
def test_realtime_run_reports_what_it_lost(tmp_path, stack):
    """Real time on a machine of any speed: the run completes, and what it reports is true.
    Every stamped stream's stored count plus the gaps the recorder counted in its stamps is
    what was published; the simulator's verdict (valid_realtime) is in the bag and agrees with
    its own late/stale counts; analyze_bag --strict fails exactly when the run is not valid.
    Composed, the simulator steps from the executor's timer (realtime_stepping: executor)."""
    from gimbal_analysis.analyze import main as analyze_main
    run_stack(tmp_path, '--scenario', 'shake_hold', '--mode', 'realtime', '--duration', '3.0',
              *stack)
    rows = {r['topic']: r for r in compare(str(tmp_path))}
    for topic in ('/gimbal/joint_states', '/gimbal/base_imu', '/sim/base_truth'):
        r = rows[topic]
        assert r['stored'] + (r['missing'] or 0) == r['published'], r
    rows_a = analyze([str(tmp_path / 'bag')], str(tmp_path / 'a'), plots=False, progress=False)
    v = rows_a[0]['validity']
    assert v['mode'] == 'realtime' and v['recorder_accounting']
    log = open(tmp_path / 'sim.log').read()
    bad = int(re.search(r'(\d+) late or stale', log).group(1))
    invalid = bad / (published_states(tmp_path) - 1) > 0.001
    assert v['valid_realtime'] == ('false' if invalid else 'true'), (v, bad)
    if invalid:
        assert 'real time not held' in log
    rc = analyze_main([str(tmp_path / 'bag'), '--no-plots', '--quiet', '--strict', '--out',
                       str(tmp_path / 'b')])
    assert rc == (0 if v['valid'] else 4)


def test_analysis_writes_metrics_plots_report(lockstep_bag, tmp_path):
    rows = analyze([str(lockstep_bag / 'bag')], str(tmp_path), progress=False)
    m = json.load(open(tmp_path / 'metrics.json'))
    assert m['metadata_counts_match']
    assert m['law'] == 'robust'
    assert m['loop']['missing_steps'] == 0
    assert m['loop']['torque_per_state'] == pytest.approx(1.0, abs=1e-3)
    assert max(m['tracking_error_mrad']['rms']) < 0.5   # tuned robust on the 1 rad slew
    assert m['settling_time_s'] is not None
    for png in ('tracking.png', 'error.png', 'torque.png', 'los_error.png'):
        assert (tmp_path / png).stat().st_size > 10_000
    assert 'track RMS' in (tmp_path / 'report.md').read_text()
    assert rows[0]['rate_hz'] == pytest.approx(1000.0, rel=1e-6)


def test_a_recorded_bag_reads_the_same_at_once_and_message_by_message(lockstep_bag):
    """The 1 kHz streams of a bag the stack recorded are read as columns (bag_columns): the
    BagData is the per-message reading's, every array equal bit for bit."""
    import dataclasses
    from gimbal_analysis.bag_io import read_bag
    bag = str(lockstep_bag / 'bag')
    fast, slow = read_bag(bag, progress=False), read_bag(bag, progress=False, at_once=False)
    for f in dataclasses.fields(fast):
        x, y = getattr(fast, f.name), getattr(slow, f.name)
        if isinstance(x, np.ndarray):
            assert x.shape == y.shape and np.array_equal(x, y, equal_nan=True), f.name
        else:
            assert x == y, f.name
    assert len(fast.js_t) == published_states(lockstep_bag)


def test_analysis_in_worker_processes_equals_one_process(lockstep_bag, tmp_path):
    """--jobs: two runs analysed at once, each in a process of its own, write what one process
    writes (the same comparison table, metrics but for the time each took, plots), in the order
    of the bags; a bad --jobs is refused with the reason."""
    import shutil
    from gimbal_analysis.analyze import main as analyze_main
    bags = []
    for name in ('run_a', 'run_b'):
        shutil.copytree(lockstep_bag / 'bag', tmp_path / name / 'bag')
        bags.append(str(tmp_path / name / 'bag'))
    rows_1 = analyze(bags, str(tmp_path / 'one'), progress=False, jobs=1)
    rows_2 = analyze(bags, str(tmp_path / 'two'), progress=False, jobs=2)
    assert [r['run'] for r in rows_2] == ['run_a', 'run_b']
    assert json.dumps(rows_1) == json.dumps(rows_2)
    one, two = tmp_path / 'one', tmp_path / 'two'
    assert (one / 'comparison.md').read_text() == (two / 'comparison.md').read_text()

    def metrics(folder):
        m = json.load(open(folder / 'metrics.json'))
        for run in m.values():
            assert run.pop('analysis_time_s') > 0
        return m
    assert metrics(one) == metrics(two)
    for run in ('run_a', 'run_b'):
        for png in ('tracking.png', 'error.png', 'torque.png', 'los_error.png'):
            assert (two / run / png).stat().st_size > 10_000
    assert analyze_main([*bags, '--jobs', '0', '--out', str(tmp_path / 'bad')]) == 2


def test_lockstep_controller_states_are_timed_by_the_state_they_answer(lockstep_bag):
    """controller_state carries no stamp: in lockstep its time is the stamp of the joint state
    it answers (the i-th of each, stored = published), so the settling time does not move with
    the recorder's receive order (it printed 0.585 s and 0.587 s for one trajectory)."""
    from gimbal_analysis.bag_io import read_bag
    d = read_bag(str(lockstep_bag / 'bag'), progress=False)
    assert d.sim_status['mode'] == 'lockstep'
    assert len(d.ctl_t) == len(d.js_t) == published_states(lockstep_bag)
    np.testing.assert_array_equal(d.ctl_t, d.js_t)
    np.testing.assert_allclose(np.diff(d.ctl_t), 1e-3, atol=1e-9)
