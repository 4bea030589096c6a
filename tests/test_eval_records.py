"""Records and the paper's metrics (``dele_wbc.eval.records``)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from eval_fakes import N_CHUNKS, STAGE_NAMES, FakeEnv, FakeFactory, Policy, controller_ms, retiming_ms

from dele_wbc.eval import LATENCY_KEYS, EvalResult, TrialRecord, evaluate, macro_summary
from dele_wbc.eval.interval import wilson_interval


def run(**kwargs):
    kwargs.setdefault("progress", False)
    kwargs.setdefault("n_trials", 4)
    factory = kwargs.pop("factory", FakeFactory())
    return evaluate(Policy(), factory, **kwargs)


def test_aggregates():
    result = run()
    assert result.num_stages == 4 and result.stage_names == STAGE_NAMES
    assert result.progress == pytest.approx(100 * (4 + 2 + 1 + 0) / 16)
    assert result.success_rate == 25.0
    assert result.n_success == 1 and result.n_unsafe == 1
    assert result.stage_reach == (75.0, 50.0, 25.0, 25.0)
    assert result.completion_time_mean == 4.5
    assert result.eval_s >= sum(t.wall_s for t in result.trials) * 0.99


def test_stage_labels():
    result = run(n_trials=1)
    assert result.stage_label(0) == "0 none"
    assert result.stage_label(4) == "4 open"


def test_latency_statistics_keep_seed_order():
    result = run(start_seed=0)
    controller = [controller_ms(s, k) for s in range(4) for k in range(1, N_CHUNKS[s] + 1)]
    retiming = [retiming_ms(s, k) for s in range(4) for k in range(1, N_CHUNKS[s] + 1)]
    stats = result.latency_stats()
    assert set(stats) == set(LATENCY_KEYS)
    assert stats["controller"]["median"] == pytest.approx(np.median(controller))
    assert stats["controller"]["p90"] == pytest.approx(np.percentile(controller, 90))
    assert stats["retiming"]["median"] == pytest.approx(np.median(retiming))
    assert stats["retiming"]["p90"] == pytest.approx(np.percentile(retiming, 90))
    assert stats["physics"]["median"] == 7.0
    total = sum(N_CHUNKS.values())
    assert all(stats[k]["n"] == total for k in LATENCY_KEYS)
    assert stats["policy"]["median"] >= 0.0
    np.testing.assert_allclose(result.latency_ms["controller"], controller)


def test_missing_latency_components_have_no_samples():
    class NoLatency(FakeEnv):
        def step(self, chunk):
            out = super().step(chunk)
            del out[4]["latency"]["retiming_ms"]
            return out

    result = run(factory=lambda seed: NoLatency(seed), n_trials=1)
    stats = result.latency_stats()
    assert stats["retiming"] == {"median": None, "p90": None, "mean": None, "n": 0}
    assert stats["controller"]["n"] == 5
    assert "retiming" in result.table()
    json.dumps(result.to_json())


def test_macro_summary():
    a = run(n_trials=4)
    b = EvalResult(
        task="pepsi",
        policy="fake",
        privileged=False,
        num_stages=5,
        stage_names=tuple(f"s{k}" for k in range(1, 6)),
        start_seed=0,
        trials=(
            TrialRecord(0, 0, 5, True, 10.0, False, None, 10.0, 10, 1.0, end="success"),
            TrialRecord(1, 1, 1, False, None, False, None, 180.0, 90, 1.0),
        ),
    )
    summary = macro_summary([a, b])
    assert summary["tasks"] == ["task", "pepsi"]
    assert summary["macro_progress"] == pytest.approx((43.75 + 60.0) / 2)
    assert summary["macro_success"] == pytest.approx((25.0 + 50.0) / 2)
    # overall: all successes over all trials (1 of 4 and 1 of 2: 2 of 6), not the mean of rates
    assert summary["overall_success"] == pytest.approx(100.0 * 2 / 6) and summary["n_success"] == 2
    assert summary["n_trials"] == 6
    assert summary["overall_success_ci95"] == pytest.approx([100 * x for x in wilson_interval(2, 6)])
    assert summary["pc_success_ci95"]["pepsi"] == pytest.approx([100 * x for x in wilson_interval(1, 2)])
    with pytest.raises(ValueError):
        macro_summary([])
