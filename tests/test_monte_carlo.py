"""Monte Carlo campaigns (gimbal_loop.monte_carlo) on dask.distributed and on a local process
pool: the same draws give the same numbers on both, and a failing run is reported with its
seed without stopping the campaign."""
import dataclasses
import json
import math
import os

import pytest

from gimbal_loop.monte_carlo import (MonteCarloError, draw, draws, main, run_campaign,
                                     summarize, table)

DURATION_S = 0.3


def test_a_draw_is_a_pure_function_of_its_seed_and_within_its_ranges():
    a, b = draw('robust', 'realistic', 1234), draw('robust', 'realistic', 1234)
    assert a == b and draw('robust', 'realistic', 1235) != a
    for d in draws(['robust', 'adaptive'], 'ideal', 50):
        assert 0.8 <= d.inertia_scale <= 1.2 and 0.7 <= d.friction_scale <= 1.3
        assert 0.5 <= d.gyro_noise_scale <= 2.0
        assert all(0.02 <= c <= 0.06 for c in d.coulomb_nm)
        assert all(abs(v) <= 0.003 for link in d.com_offset_m for v in link)
    seeds = [d.seed for d in draws(['robust', 'adaptive'], 'ideal', 3, first_seed=7)]
    assert seeds == [7, 8, 9, 7, 8, 9]  # the same seeds for every law


@pytest.mark.slow
def test_dask_local_cluster_and_local_pool_give_the_same_numbers_and_report_a_failure():
    """A 2-worker LocalCluster, 4 short realistic-world runs, the first draw again in hybrid
    stabilization, plus one invalid draw (inertia scale -1): the 5 come back with finite
    figures (the hybrid one its own), the invalid one as a failure with its seed and reason;
    the local process pool gives the same figures, bit for bit."""
    campaign = draws(['robust', 'adaptive'], 'realistic', 2)
    bad = dataclasses.replace(campaign[0], seed=99, inertia_scale=-1.0)
    hybrid = dataclasses.replace(campaign[0], mode='hybrid')
    campaign = campaign[:2] + [bad] + campaign[2:] + [hybrid]
    on_dask = run_campaign(campaign, DURATION_S, executor='dask', workers=2, progress=False)
    on_pool = run_campaign(campaign, DURATION_S, executor='local', workers=2, progress=False)
    assert [r['seed'] for r in on_dask] == [d.seed for d in campaign]
    failed = [r for r in on_dask if r['error']]
    assert [r['seed'] for r in failed] == [99]
    assert 'InvalidParameterError' in failed[0]['error'] and '-1' in failed[0]['error']
    assert math.isnan(failed[0]['los_rms_mrad'])
    for a, b in zip(on_dask, on_pool):
        for k in ('los_rms_mrad', 'los_max_mrad', 'tracking_rms_mrad', 'saturated_fraction',
                  'error'):
            assert a[k] == b[k] or (a[k] != a[k] and b[k] != b[k]), k  # equal, or both NaN
    good = [r for r in on_dask if not r['error']]
    assert len(good) == 5 and all(0.0 < r['los_rms_mrad'] < 100.0 for r in good)
    assert on_dask[-1]['mode'] == 'hybrid'
    assert on_dask[-1]['los_rms_mrad'] != on_dask[0]['los_rms_mrad']
    rows = summarize(on_dask)
    robust = next(r for r in rows if (r['law'], r['mode']) == ('robust', 'indirect'))
    assert robust['runs'] == 3 and robust['failed'] == 1 and robust['failed_seeds'] == [99]
    assert [r['runs'] for r in rows if r['mode'] == 'hybrid'] == [1]
    assert '1 (99)' in table(rows) and '| robust | hybrid | 1 |' in table(rows)


def test_bad_settings_are_refused_with_the_reason():
    with pytest.raises(MonteCarloError, match='executor'):
        run_campaign([], 1.0, executor='spark')
    with pytest.raises(MonteCarloError, match='duration_s'):
        run_campaign([], 0.0, executor='local')


@pytest.mark.slow
def test_the_command_writes_the_table_runs_and_histogram(tmp_path, capsys):
    out = tmp_path / 'mc'
    assert main(['--runs', '2', '--duration', str(DURATION_S), '--laws', 'robust',
                 '--executor', 'local', '--workers', '1', '--out', str(out)]) == 0
    text = capsys.readouterr().out
    assert '| robust | indirect | 2 |' in text and '2 runs of 0.3 s (local, 1 workers)' in text
    summary = json.loads((out / 'monte_carlo.json').read_text())
    assert summary['summary'][0]['runs'] == 2 and summary['failures'] == []
    lines = (out / 'monte_carlo.csv').read_text().strip().splitlines()
    assert len(lines) == 3 and 'los_rms_mrad' in lines[0]
    assert os.path.getsize(out / 'monte_carlo_hist.png') > 10_000
