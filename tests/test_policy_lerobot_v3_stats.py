"""Tests of dele.lerobot_v3.stats: exact running moments over every frame, quantiles over the sampled ones."""

from __future__ import annotations

import numpy as np
from dele.lerobot_v3 import STAT_KEYS
from dele.lerobot_v3.stats import QUANTILES, RunningStats, spaced
from float_helpers import float_tol


def test_running_stats_equal_numpy_over_all_rows():
    rng = np.random.default_rng(0)
    parts = [rng.normal(size=(n, 3, 2)) * 5 + 1 for n in (7, 1, 12)]
    stats = RunningStats()
    for p in parts:
        stats.add(p, p)
    out = stats.result()
    assert set(out) == set(STAT_KEYS) and set(QUANTILES) < set(STAT_KEYS)
    allrows = np.concatenate(parts)
    np.testing.assert_allclose(out["mean"], allrows.mean(0), rtol=1e-12)
    np.testing.assert_allclose(out["std"], allrows.std(0), rtol=1e-10)
    assert np.array_equal(out["min"], allrows.min(0)) and np.array_equal(out["max"], allrows.max(0))
    # the quantiles are of the float32 samples, interpolated in float64 (a product and a sum)
    q90 = np.quantile(allrows.astype(np.float32).astype(np.float64), 0.9, axis=0)
    np.testing.assert_allclose(out["q90"], q90, atol=float_tol(q90, terms=2), rtol=0)
    assert out["count"] == [20]


def test_an_empty_feature_has_no_stats_and_spaced_picks_evenly():
    assert RunningStats().result() is None
    assert spaced(5, 10).tolist() == [0, 1, 2, 3, 4]
    assert spaced(101, 5).tolist() == [0, 25, 50, 75, 100]
