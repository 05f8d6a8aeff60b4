"""gimbal_ros.diagnostics.RollingStats: the ring buffer keeps the last n samples and its
percentiles are np.percentile's (linear) on them."""
import math

import numpy as np
import pytest

from gimbal_ros.diagnostics import RollingStats


@pytest.mark.parametrize('n, count', [(1, 1), (1, 5), (7, 3), (7, 7), (7, 20), (5000, 12345)])
def test_percentiles_are_np_percentile_of_the_last_n_samples(n, count):
    rng = np.random.default_rng(3)
    samples = rng.exponential(1e-3, count)
    stats = RollingStats(n)
    for v in samples:
        stats.add(float(v))
    kept = samples[-n:]
    assert len(stats) == len(kept)
    ps = (0, 1, 25, 50, 90, 99, 99.9, 100)
    # np.percentile's own interpolation: equal to the last bit in practice; 1e-15 relative.
    np.testing.assert_allclose(stats.percentiles(*ps), np.percentile(kept, ps), rtol=1e-15,
                               atol=0)


def test_percentile_of_ties_and_of_two_samples():
    stats = RollingStats(10)
    stats.add(2.0)
    stats.add(4.0)
    assert stats.percentiles(0, 25, 50, 100) == [2.0, 2.5, 3.0, 4.0]
    for _ in range(10):
        stats.add(1.5)
    assert stats.percentiles(50, 99) == [1.5, 1.5]


def test_empty_stats_give_nan_and_bad_arguments_are_rejected():
    stats = RollingStats(4)
    assert all(math.isnan(v) for v in stats.percentiles(50, 99))
    stats.add(1.0)
    for bad in (-1, 101, float('nan')):
        with pytest.raises(ValueError, match=r'within \[0, 100\]'):
            stats.percentiles(bad)
    with pytest.raises(ValueError, match='n must be >= 1'):
        RollingStats(0)
