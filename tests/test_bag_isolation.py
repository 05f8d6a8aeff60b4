"""Isolation from a bag (gimbal_loop.isolation.bag_isolation, issue #15 item 3): a recorded
lockstep run of the whole stack in hybrid stabilization gives the stabilization ratio the
offline compiled loop gives for the same run."""
import math
import os
import subprocess

import numpy as np
import pytest

from gimbal_loop.experiments import shake_scenario
from gimbal_loop.isolation import IsolationError, bag_isolation, main, stabilization_ratio
from gimbal_sim.base_motion import BaseMotion, BaseMotionConfig

pytestmark = [pytest.mark.dds, pytest.mark.slow]
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: The base motion of config/scenarios/shake_hold.yaml.
SHAKE_HOLD = BaseMotionConfig(profile='shake', amplitude_rad=(0.05, 0.05, 0.05),
                              frequency_hz=(1.0, 1.0, 1.0), phase_rad=(0.0, 1.0, 2.0),
                              start_s=1.0, stop_s=13.0, ramp_s=0.5)


@pytest.fixture(scope='module')
def hybrid_bag(tmp_path_factory):
    out = tmp_path_factory.mktemp('hybrid')
    proc = subprocess.run(['bash', os.path.join(ROOT, 'scripts', 'run_stack.sh'), '--out',
                           str(out), '--scenario', 'shake_hold', '--duration', '5.0',
                           '--stabilization', 'hybrid'], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out / 'bag'


def test_bag_ratio_equals_the_offline_loop_of_the_same_run(hybrid_bag, capsys):
    r = bag_isolation(str(hybrid_bag))
    assert r['frequency_hz'] == pytest.approx(1.0, abs=0.3)   # the spectrum's bin
    r = bag_isolation(str(hybrid_bag), frequency_hz=1.0)
    assert r['start_s'] == pytest.approx(2.0, abs=2e-3) and r['samples'] == 2000  # 2 periods
    run = shake_scenario('robust', 'tuned', 'hybrid', 5.0, motion_cfg=SHAKE_HOLD,
                         engine='compiled', world='ideal')
    keep = (run.t_s >= r['start_s'] - 1e-9) & (run.t_s < r['stop_s'] - 1e-9)
    los_rate = np.gradient(run.los_error_vector, run.t_s, axis=0)[keep]
    motion = BaseMotion(SHAKE_HOLD)
    base_rate = np.array([motion(float(t)).angular_velocity_base_rad_s for t in run.t_s[keep]])
    offline = 20 * math.log10(stabilization_ratio(run.t_s[keep], los_rate, base_rate, 1.0))
    with capsys.disabled():
        print(f"\nhybrid, 1 Hz shake: bag {r['ratio_db']:.2f} dB, offline {offline:.2f} dB, "
              f"LOS jitter {r['los_jitter_rms_mrad']:.3f} mrad")
    assert r['ratio_db'] == pytest.approx(offline, abs=0.1)
    assert r['ratio_db'] < -40.0                       # the goal of #15 at 1 Hz
    assert main(['--bag', str(hybrid_bag), '--frequency', '1.0']) == 0
    assert f"{r['ratio_db']:.1f} dB" in capsys.readouterr().out


def test_a_bag_without_base_motion_is_refused(hybrid_bag, tmp_path):
    with pytest.raises(IsolationError, match='period'):
        bag_isolation(str(hybrid_bag), frequency_hz=0.05)
    assert main(['--bag', str(tmp_path)]) == 1
