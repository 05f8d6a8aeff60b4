"""replay_controller: the controller core open loop over a recorded bag (gimbal_analysis
.replay_controller). A lockstep bag replayed with its own settings gives its torques to 1e-9 N m;
another law gives a difference, the same twice; a real-time bag says how it paired."""
import json
import os
import signal
import subprocess
import time
import uuid

import numpy as np
import pytest

from dds import commands_with
from gimbal_analysis.replay_controller import ReplayError, controller_values, main, replay

pytestmark = [pytest.mark.dds, pytest.mark.slow]
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARE = os.path.join(ROOT, 'ros2_ws', 'install')
SCENARIO = os.path.join(SHARE, 'gimbal_analysis', 'share', 'gimbal_analysis', 'config',
                        'scenarios', 'shake_hold.yaml')


def world(name):
    return os.path.join(SHARE, 'gimbal_sim', 'share', 'gimbal_sim', 'config', 'worlds',
                        f'{name}.yaml')


def record(out, *args):
    proc = subprocess.run(['bash', os.path.join(ROOT, 'scripts', 'run_stack.sh'), '--out',
                           str(out), '--scenario', 'shake_hold', '--duration', '1.0', *args],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return os.path.join(str(out), 'bag')


@pytest.fixture(scope='module')
def lockstep_bag(tmp_path_factory):
    """1 s of shake_hold in the realistic world, robust law, tuned gains (run_stack's)."""
    return record(tmp_path_factory.mktemp('lockstep'), '--law', 'robust', '--world', 'realistic')


def settings():
    """What run_stack.sh gave the controller: the tuned gains, the scenario, the world."""
    return controller_values('tuned', [SCENARIO, world('realistic')])


def test_lockstep_replay_with_the_recorded_settings_gives_the_recorded_torques(lockstep_bag):
    result = replay(lockstep_bag, 'recorded', settings())
    s = result['summary']
    assert s['mode'] == 'lockstep' and s['laws_run'] == ['robust']
    assert s['paired'] == s['states'] > 900
    assert max(s['torque_difference_max_nm']) <= 1e-9, s
    assert np.abs(result['recorded_nm']).max() > 1e-3  # the base shook the gimbal


def test_another_law_gives_a_documented_difference_and_the_same_twice(lockstep_bag):
    a = replay(lockstep_bag, 'adaptive', settings())['summary']
    b = replay(lockstep_bag, 'adaptive', settings())['summary']
    assert a['torque_difference_rms_nm'] == b['torque_difference_rms_nm']
    assert min(a['torque_difference_rms_nm']) > 1e-4, a
    # A gain change on the same law: smaller than a law change, not zero.
    rho = replay(lockstep_bag, 'robust', dict(settings(), **{'robust.kp': [1000.0, 1000.0]}))
    assert 0 < max(rho['summary']['torque_difference_max_nm'])


def test_command_writes_summary_and_plot_and_rejects_bad_settings(lockstep_bag, tmp_path,
                                                                  capsys):
    args = [lockstep_bag, '--params-file', SCENARIO, '--params-file', world('realistic'),
            '--out', str(tmp_path)]
    assert main(args) == 0
    summary = json.load(open(tmp_path / 'replay.json'))
    assert max(summary['torque_difference_max_nm']) <= 1e-9
    assert (tmp_path / 'replay.png').stat().st_size > 10_000
    assert main(args + ['--law', 'pid']) == 2
    assert "--law 'pid'" in capsys.readouterr().err
    assert main(args + ['-p', 'robust.rho:=-1.0']) == 2
    assert 'rho must be finite and > 0' in capsys.readouterr().err
    with pytest.raises(ReplayError, match='name:=value'):
        controller_values(None, [], ['robust.rho=2'])


def record_with_a_stall(out, *args, stall_s=0.2):
    """A real-time run of 3 s in which the simulator is stopped (SIGSTOP) for ``stall_s`` once
    the controller has its first joint state (its log says so; from then on its state watchdog
    is armed): the watchdog (50 ms) trips, as on a loaded machine."""
    marker = f'GIMBAL_TEST_MARK={uuid.uuid4().hex}'
    proc = subprocess.Popen(['bash', os.path.join(ROOT, 'scripts', 'run_stack.sh'), '--out',
                             str(out), '--scenario', 'shake_hold', '--duration', '3.0', *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=dict(os.environ, GIMBAL_TEST_MARK=marker.split('=', 1)[1]))
    try:
        log, deadline = out / 'controller.log', time.monotonic() + 120
        # (Not 'no reference yet': on a loaded machine the first reference can come first.)
        while not (log.exists() and 'watchdog (0.05 s) is armed' in log.read_text()):
            assert proc.poll() is None and time.monotonic() < deadline, 'no state reached ' \
                'the controller'
            time.sleep(0.05)
        sim, = [pid for pid, cmd in commands_with(marker) if 'gimbal_sim_node' in cmd]
        os.kill(sim, signal.SIGSTOP)
        time.sleep(stall_s)
        os.kill(sim, signal.SIGCONT)
        output = proc.communicate(timeout=300)[0]
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, output
    return os.path.join(str(out), 'bag')


def test_realtime_bag_says_how_it_paired(tmp_path):
    bag = record_with_a_stall(tmp_path, '--law', 'robust', '--mode', 'realtime')
    assert 'no joint state for 0.05 s' in (tmp_path / 'controller.log').read_text()
    values = controller_values('tuned', [SCENARIO, world('ideal')])
    result = replay(bag, 'recorded', values)
    s = result['summary']
    # The watchdog's zero torques are recognised: no state is paired with them, and the
    # replay restarts the core after them as the node did (else the integrators differ).
    assert s['watchdog_stops'] >= 1
    assert s['mode'] == 'realtime' and 'receive order' in s['pairing']
    pairs = result['pairs']
    assert pairs.shape == (s["states"], 7)
    torque_idx = pairs[:, 5][pairs[:, 5] >= 0]
    assert len(set(torque_idx)) == len(torque_idx) == s['paired']  # one state per torque
    assert s['paired'] > 0.5 * s['states']
    assert all(np.isfinite(s['torque_difference_rms_nm'] + s['reference_age_ms_p50_p99']))
    # Each torque found its state and reference from the controller's own errors, and the
    # core fed those gives the recorded torque (the controller's dt spans skipped states).
    assert s['pairs_identified_exactly'] >= 0.95 * s['paired']
    # An exact pair whose every earlier core step (since the last restart) was replayed gives
    # the recorded torque (the laws' memory is the node's); a start-up burst whose torques no
    # state was paired with breaks that history up to the next watchdog restart (seen once in
    # CI: 32 such pairs before the stall, 2.2e-4 N m off; all later ones 0.0).
    assert s['exact_pairs_with_exact_history'] >= 0.9 * s['paired'], s
    assert max(s['torque_difference_max_nm_exact_history']) <= 1e-9, s
    # The recorded law replays nearer the record than another law does.
    other = replay(bag, 'adaptive', values)['summary']
    assert max(s['torque_difference_rms_nm']) < max(other['torque_difference_rms_nm'])
    assert main([bag, '--params-file', SCENARIO, '--out', str(tmp_path / 'r'), '--no-plot']) == 0
    assert (tmp_path / 'r' / 'replay_pairs.csv').read_text().count('\n') == s['states'] + 1


def test_exact_history_breaks_at_an_unpaired_or_guessed_torque_until_the_next_restart():
    from gimbal_analysis.replay_controller import exact_history
    # torques 0..9; torque 2 answers no state (a step the replay did not take), 5 and 8 are
    # stops, torque 7 was paired by the receive order alone (state 6, not exact).
    tau_idx = np.array([0, 1, -1, 3, 4, 6, 7, 9])  # per state: the torque it was paired with
    exact = np.array([True, True, False, True, True, True, False, True])
    stops = np.zeros(10, dtype=bool)
    stops[[5, 8]] = True
    ok = exact_history(tau_idx, exact, stops, 10)
    assert ok.tolist() == [True, True, False, False, False, False, True, False, False, True]
