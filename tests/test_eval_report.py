"""The table and the JSON record (``dele_wbc.eval.report``)."""

from __future__ import annotations

import json

import pytest
from eval_fakes import STAGE_NAMES, FakeFactory, Policy

from dele_wbc.eval import LATENCY_KEYS, TIMING_FIELDS, evaluate, without_timings
from dele_wbc.eval.interval import wilson_interval


def run(policy=None, **kwargs):
    kwargs.setdefault("progress", False)
    kwargs.setdefault("n_trials", 4)
    return evaluate(policy or Policy(), FakeFactory(), **kwargs)


def test_json_record(tmp_path):
    result = run(Policy(name="expert", privileged=True), task="door")
    record = result.to_json()
    assert record["task"] == "door" and record["policy"] == "expert" and record["privileged"]
    assert record["num_stages"] == 4 and record["stage_names"] == list(STAGE_NAMES)
    episodes = record["per_episode"]
    assert [e["episode_ix"] for e in episodes] == [0, 1, 2, 3]
    assert [e["seed"] for e in episodes] == [0, 1, 2, 3]
    for key in ("episode_ix", "sum_reward", "max_reward", "success", "seed"):
        assert all(key in e for e in episodes)
    e0 = episodes[0]
    assert e0["success"] is True and e0["highest_stage"] == 4
    assert e0["highest_stage_name"] == "open"
    assert e0["completion_time"] == 4.5 and e0["progress"] == 100.0
    assert episodes[3]["highest_stage_name"] == "none"
    assert episodes[2]["unsafe"] is True and episodes[2]["unsafe_reason"].startswith("robot struck")
    agg = record["aggregated"]
    for key in ("avg_sum_reward", "avg_max_reward", "pc_success", "eval_s", "eval_ep_s"):
        assert key in agg
    assert agg["pc_success"] == 25.0
    assert agg["pc_success_ci95"] == pytest.approx([100 * x for x in wilson_interval(1, 4)])
    assert agg["progress"] == pytest.approx(43.75)
    assert agg["stage_reach"] == [75.0, 50.0, 25.0, 25.0]
    assert agg["avg_sum_reward"] == pytest.approx((5 + 6 + 2 + 0) / 4)
    assert agg["avg_max_reward"] == pytest.approx(0.75)
    assert agg["eval_ep_s"] == pytest.approx(agg["eval_s"] / 4)
    assert agg["completion_time_mean"] == 4.5
    assert set(agg["latency_ms"]) == set(LATENCY_KEYS)
    assert set(agg["latency_ms"]["controller"]) == {"median", "p90", "mean", "n"}
    assert record["video_paths"] == []
    path = result.write_json(tmp_path / "out" / "eval_info.json")
    assert json.loads(path.read_text()) == json.loads(json.dumps(record))


def test_without_timings_drops_exactly_the_wall_clock_fields():
    a, b = run().to_json(), run().to_json()
    assert a != b, "two runs differ in their timings"
    assert without_timings(a) == without_timings(b)
    stripped = without_timings(a)
    for section, keys in TIMING_FIELDS.items():
        for key in keys:
            if section == "per_episode":
                assert all(key not in e for e in stripped["per_episode"])
                assert all(key in e for e in a["per_episode"]), "the original is left alone"
            else:
                assert key not in stripped["aggregated"] and key in a["aggregated"]
    assert stripped["per_episode"][0]["seed"] == 0 and "n_chunks" in stripped["per_episode"][0]


def test_table():
    result = run(Policy(name="expert"), task="door")
    text = result.table()
    lines = text.splitlines()
    assert lines[0].startswith("door: expert, 4 trials, seeds 0..3")
    assert "4 open" in lines[2] and "yes" in lines[2] and "4.50" in lines[2]
    assert "2 grasp" in lines[3] and "budget" in lines[3]
    assert "robot struck the frame" in lines[4]
    assert "0 none" in lines[5]
    assert "Prog.  43.8 %" in text and "Succ.  25.0 % (1/4; 95 % interval 4.6-69.9 %)" in text
    assert "unsafe 1/4" in text
    for k, name in enumerate(STAGE_NAMES, start=1):
        assert f"{k} {name}" in text
    assert "mean 4.50 s over 1" in text
    for key in ("policy", "controller", "retiming", "physics"):
        assert any(line.strip().startswith(key) for line in lines)
