"""The error budget command (gimbal_loop.error_budget): one row per source and law, the ideal
world's row equal to the ideal world's run, the table and chart written."""
import json

import pytest

from gimbal_loop.error_budget import main, run_budget, sources
from gimbal_loop.experiments import metrics, shake_scenario
from gimbal_sim.worlds import world_values

pytestmark = pytest.mark.slow


def test_budget_rows_cover_every_source_and_the_ideal_row_is_the_ideal_world():
    rows = run_budget('realistic', duration_s=0.3, laws=('robust',))
    names = [r['source'] for r in rows]
    expected = ['none (ideal world)', *sources(world_values('realistic')), 'all (realistic)',
                "all (realistic), the stabilizer's own attitude estimate"]
    assert names == expected
    ideal = metrics(shake_scenario('robust', 'tuned', True, 0.3, engine='compiled',
                                   world='ideal'))
    assert rows[0]['los_rms_mrad'] == pytest.approx(ideal['los_rms_mrad'], rel=1e-12)
    assert all(r['los_rms_mrad'] > 0 for r in rows)
    # The whole world is worse than the ideal one (every source adds error).
    assert rows[-2]['los_rms_mrad'] > rows[0]['los_rms_mrad']


def test_command_writes_table_json_and_chart(tmp_path):
    assert main(['--world', 'realistic', '--duration', '0.2', '--out', str(tmp_path)]) == 0
    rows = json.load(open(tmp_path / 'error_budget.json'))
    assert {r['law'] for r in rows} == {'inverse_dynamics', 'robust', 'adaptive'}
    assert 'LOS RMS / jitter' in (tmp_path / 'error_budget.md').read_text()
    assert (tmp_path / 'error_budget.png').stat().st_size > 10_000


def test_paper_gains_budget_is_the_paper_gain_runs_and_the_header_says_so(tmp_path):
    assert main(['--world', 'realistic', '--gains', 'paper', '--duration', '0.2',
                 '--out', str(tmp_path)]) == 0
    rows = json.load(open(tmp_path / 'error_budget.json'))
    assert {r['gains'] for r in rows} == {'paper'}
    ideal = metrics(shake_scenario('robust', 'paper', True, 0.2, engine='compiled',
                                   world='ideal'))
    first = next(r for r in rows if r['law'] == 'robust')
    assert first['los_rms_mrad'] == pytest.approx(ideal['los_rms_mrad'], rel=1e-12)
    text = (tmp_path / 'error_budget.md').read_text()
    assert text.startswith('# LOS error budget: world realistic, standard shake, 0.2 s, paper '
                           'gains, stabilization indirect')
    assert '`python -m gimbal_loop.error_budget --world realistic --gains paper`' in text


def test_an_unknown_gain_set_is_refused_with_the_choices():
    with pytest.raises(ValueError, match=r"gains must be one of \('tuned', 'paper'\)"):
        run_budget('realistic', duration_s=0.1, gains='fast')
