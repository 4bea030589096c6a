"""Tests of the evaluation protocol against a small deterministic fake environment."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dele_wbc.actions import ActionChunk
from dele_wbc.errors import ActionError
from dele_wbc.eval import (
    END_REASONS,
    LATENCY_KEYS,
    ChunkPolicy,
    EvalResult,
    TrialRecord,
    evaluate,
    macro_summary,
    write_mp4,
)
from dele_wbc.tasks.door.monitor import STAGE_NAMES

BUDGET = 6.0  # sim seconds; one chunk = 1 s

# seed % 4 -> (stage after each chunk, ending at the last chunk)
SCHEDULES = {
    0: ([1, 2, 3, 3, 4], "success"),
    1: ([1, 2, 2, 2, 2, 2], "budget"),
    2: ([1, 1], "unsafe"),
    3: ([0, 0, 0, 0, 0, 0], "budget"),
}
HIGHEST = {0: 4, 1: 2, 2: 1, 3: 0}
N_CHUNKS = {s: len(v[0]) for s, v in SCHEDULES.items()}


def controller_ms(seed, k):
    return 2.0 + seed + 0.1 * k


def retiming_ms(seed, k):
    return 0.5 * (k % 3) + 0.01 * seed


class FakeEnv:
    """Follows the schedule of its seed; holds on a chunk it cannot use (or raises, if strict)."""

    def __init__(self, seed, strict=False, num_stages=4, frame_shape=(33, 47, 3)):
        self.seed = seed
        self.strict = strict
        self.num_stages = num_stages
        self.frame_shape = frame_shape
        self.closed = False
        self.reset_seeds = []

    def _info(self):
        stages, end = SCHEDULES[self.seed % 4]
        stage = stages[self.k - 1] if self.k else 0
        last = self.k == len(stages)
        info = {
            "stage": stage,
            "success": last and end == "success",
            "unsafe": last and end == "unsafe",
            "unsafe_reason": "robot struck the frame: elbow" if last and end == "unsafe" else None,
            "completion_time": self.t - 0.5 if last and end == "success" else None,
            "sim_time": self.t,
            "num_stages": self.num_stages,
            "door_angle": 0.1 * self.k,  # privileged
        }
        return info

    def reset(self, *, seed):
        self.reset_seeds.append(seed)
        self.k = 0
        self.t = 0.0
        return {"image": np.zeros(2), "k": 0}, self._info()

    def step(self, chunk):
        self.t += 1.0
        try:
            if not isinstance(chunk, ActionChunk):
                chunk = ActionChunk.from_array(chunk)
            held = False
        except ActionError:
            if self.strict:
                raise
            held = True
        if held:
            info = self._info()
            info.update(success=False, unsafe=False, unsafe_reason=None, completion_time=None)
            terminated, truncated = False, self.t >= BUDGET
        else:
            self.k += 1
            info = self._info()
            terminated = info["success"] or info["unsafe"]
            truncated = not terminated and self.t >= BUDGET
        info["held"] = held
        info["latency"] = {
            "controller_ms": controller_ms(self.seed, self.k),
            "retiming_ms": retiming_ms(self.seed, self.k),
            "physics_ms": 7.0,
        }
        reward = 1.0 if info["stage"] > 0 else 0.0
        return {"image": np.zeros(2), "k": self.k}, reward, terminated, truncated, info

    def render_frame(self):
        frame = np.zeros(self.frame_shape, dtype=np.uint8)
        frame[..., 0] = min(255, 40 * self.k)
        return frame

    def close(self):
        self.closed = True


class Factory:
    def __init__(self, **kwargs):
        self.kwargs = kwargs
        self.envs = []

    def __call__(self, seed):
        env = FakeEnv(seed, **self.kwargs)
        self.envs.append(env)
        return env


class Policy:
    def __init__(self, name="fake", privileged=False, output=None, fail_at=None, fail_reset=()):
        self.name = name
        self.privileged = privileged
        self.output = output
        self.fail_at = fail_at  # {seed: chunk index at which act raises}
        self.fail_reset = fail_reset
        self.seeds = []
        self.infos = []

    def reset(self, seed):
        self.seeds.append(seed)
        self.n = 0
        if seed in self.fail_reset:
            raise RuntimeError("no checkpoint")

    def act(self, obs, info):
        self.infos.append(info)
        if self.fail_at and self.fail_at.get(self.seeds[-1]) == self.n:
            raise ValueError("shape mismatch in the action head")
        self.n += 1
        if self.output is not None:
            return self.output
        return np.zeros((60, 14))


def run(policy=None, factory=None, **kwargs):
    kwargs.setdefault("progress", False)
    kwargs.setdefault("n_trials", 4)
    return evaluate(policy or Policy(), factory or Factory(), **kwargs)


def test_policy_protocol():
    assert isinstance(Policy(), ChunkPolicy)


def test_trials_seeds_and_records():
    policy, factory = Policy(), Factory()
    result = run(policy, factory, start_seed=10)
    seeds = [10, 11, 12, 13]
    assert [t.seed for t in result.trials] == seeds
    assert [t.episode_ix for t in result.trials] == [0, 1, 2, 3]
    assert policy.seeds == seeds
    assert [e.seed for e in factory.envs] == seeds
    assert [e.reset_seeds for e in factory.envs] == [[s] for s in seeds]
    assert all(e.closed for e in factory.envs)
    for t in result.trials:
        s = t.seed % 4
        assert t.highest_stage == HIGHEST[s]
        assert t.n_chunks == N_CHUNKS[s]
        assert t.sim_time == float(N_CHUNKS[s])
        assert t.end == SCHEDULES[s][1]
        assert t.end in END_REASONS
        assert t.success == (s == 0)
        assert t.unsafe == (s == 2)
        assert t.truncated == (SCHEDULES[s][1] == "budget")
        assert t.error is None
        assert t.wall_s >= 0.0
    by_seed = {t.seed % 4: t for t in result.trials}
    assert by_seed[0].completion_time == 4.5
    assert by_seed[1].completion_time is None
    assert by_seed[2].unsafe_reason == "robot struck the frame: elbow"
    assert by_seed[0].unsafe_reason is None
    assert by_seed[0].sum_reward == 5.0 and by_seed[0].max_reward == 1.0
    assert by_seed[3].sum_reward == 0.0 and by_seed[3].max_reward == 0.0


def test_aggregates():
    result = run()
    assert result.num_stages == 4
    assert result.stage_names == STAGE_NAMES
    assert result.progress == pytest.approx(100 * (4 + 2 + 1 + 0) / 16)
    assert result.success_rate == 25.0
    assert result.n_success == 1 and result.n_unsafe == 1
    assert result.stage_reach == (75.0, 50.0, 25.0, 25.0)
    assert result.completion_time_mean == 4.5
    assert result.eval_s >= sum(t.wall_s for t in result.trials) * 0.99


def test_latency_statistics():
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


def test_privileged_info_only_for_experts():
    expert = Policy(privileged=True)
    run(expert, n_trials=1)
    assert all(isinstance(i, dict) for i in expert.infos)
    assert expert.infos[0]["sim_time"] == 0.0 and expert.infos[0]["num_stages"] == 4
    assert [i["sim_time"] for i in expert.infos] == [0.0, 1.0, 2.0, 3.0, 4.0]
    learned = Policy(privileged=False)
    run(learned, n_trials=1)
    assert learned.infos == [None] * 5


def test_max_chunks_stops_a_trial():
    result = run(max_chunks=2)
    for t in result.trials:
        assert t.n_chunks == 2
        if t.seed % 4 == 2:
            assert t.end == "unsafe"  # its ending came on chunk 2
        else:
            assert t.end == "max_chunks" and not t.success and not t.truncated
    with pytest.raises(ValueError, match="max_chunks"):
        run(max_chunks=0)
    with pytest.raises(ValueError, match="n_trials"):
        run(n_trials=0)


def test_policy_exception_is_a_failed_trial_not_a_crash():
    policy = Policy(fail_at={0: 3, 1: 0}, fail_reset=(3,))
    result = run(policy)
    t0, t1, t2, t3 = result.trials
    assert t0.end == "policy_error" and not t0.success
    assert t0.error == "ValueError: shape mismatch in the action head"
    assert t0.n_chunks == 3 and t0.highest_stage == 3  # the stage reached is kept
    assert t1.end == "policy_error" and t1.n_chunks == 0 and t1.highest_stage == 0
    assert t2.end == "unsafe"  # the evaluation went on
    assert t3.end == "policy_error" and t3.error == "reset: RuntimeError: no checkpoint"
    assert result.success_rate == 0.0
    assert result.progress == pytest.approx(100 * (3 + 0 + 1 + 0) / 16)
    assert "policy_error: ValueError: shape mismatch" in result.table()


def test_malformed_chunks_are_held_by_the_env():
    bad = np.full((60, 14), np.nan)
    result = run(Policy(output=bad), n_trials=1)
    (t,) = result.trials
    assert t.end == "budget" and t.truncated and t.highest_stage == 0
    assert t.n_chunks == 6 and t.error is None
    result = run(Policy(output="not an array"), n_trials=1)
    assert result.trials[0].end == "budget"


def test_action_error_raised_by_the_env_is_the_policys_failure():
    result = run(Policy(output=np.zeros((60, 13))), Factory(strict=True), n_trials=2)
    for t in result.trials:
        assert t.end == "malformed_chunk" and not t.success and t.n_chunks == 0
        assert t.error.startswith("ActionError: action array has shape (60, 13)")


def test_other_env_errors_propagate():
    class Broken(FakeEnv):
        def step(self, chunk):
            raise RuntimeError("physics diverged")

    with pytest.raises(RuntimeError, match="physics diverged"):
        run(factory=lambda seed: Broken(seed))


def test_environments_must_agree_on_the_number_of_stages():
    with pytest.raises(ValueError, match="stages"):
        run(factory=lambda seed: FakeEnv(seed, num_stages=4 if seed == 0 else 5), n_trials=2)


def test_unknown_task_gets_generic_stage_names():
    result = run(factory=Factory(num_stages=5), n_trials=1, task="pepsi")
    assert result.stage_names == tuple(f"stage {k}" for k in range(1, 6))
    assert result.task == "pepsi"


def test_json_record(tmp_path):
    result = run(Policy(name="expert", privileged=True))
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
    assert e0["highest_stage_name"] == "sustained opening"
    assert e0["completion_time"] == 4.5 and e0["progress"] == 100.0
    assert episodes[3]["highest_stage_name"] == "none"
    assert episodes[2]["unsafe"] is True and episodes[2]["unsafe_reason"].startswith("robot struck")
    agg = record["aggregated"]
    for key in ("avg_sum_reward", "avg_max_reward", "pc_success", "eval_s", "eval_ep_s"):
        assert key in agg
    assert agg["pc_success"] == 25.0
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


def test_table():
    result = run(Policy(name="expert"))
    text = result.table()
    lines = text.splitlines()
    assert lines[0].startswith("door: expert, 4 trials, seeds 0..3")
    assert "4 sustained opening" in lines[2] and "yes" in lines[2] and "4.50" in lines[2]
    assert "2 stable grasp" in lines[3] and "budget" in lines[3]
    assert "robot struck the frame" in lines[4]
    assert "0 none" in lines[5]
    assert "Prog.  43.8 %" in text and "Succ.  25.0 % (1/4)" in text
    assert "unsafe 1/4" in text
    for k, name in enumerate(STAGE_NAMES, start=1):
        assert f"{k} {name}" in text
    assert "mean 4.50 s over 1" in text
    for key in ("policy", "controller", "retiming", "physics"):
        assert any(line.strip().startswith(key) for line in lines)


def test_progress_bar_on_stderr(capsys):
    run(progress=True)
    err = capsys.readouterr().err
    assert "trial 4/4" in err and "success 1/4 (25 %)" in err
    run(progress=False)
    assert capsys.readouterr().err == ""


def test_progress_bar_redraws_in_place_on_a_terminal():
    import io

    from dele_wbc.eval import _ProgressBar

    class Tty(io.StringIO):
        def isatty(self):
            return True

    stream = Tty()
    bar = _ProgressBar(2, "p", stream)
    bar.chunk(0, 1, 1.0, 1)
    bar.trial_done([TrialRecord(0, 0, 4, True, 3.0, False, None, 4.0, 4, 0.1, end="success")])
    bar.close()
    out = stream.getvalue()
    assert out.count("\r") == 2 and out.endswith("\n")
    assert "trial 1/2" in out and "success 1/1 (100 %)" in out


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
    assert summary["macro_progress"] == pytest.approx((43.75 + 60.0) / 2)
    assert summary["macro_success"] == pytest.approx((25.0 + 50.0) / 2)
    assert summary["n_trials"] == 6
    with pytest.raises(ValueError):
        macro_summary([])


def test_videos(tmp_path):
    import imageio_ffmpeg as ffmpeg  # a dependency of the project: no skip

    result = run(n_trials=2, video_dir=tmp_path / "videos")
    for i, t in enumerate(result.trials):
        path = tmp_path / "videos" / f"eval_episode_{i}.mp4"
        assert t.video_path == str(path) and path.is_file()
        reader = ffmpeg.read_frames(str(path))
        meta = next(reader)
        assert meta["size"] == (48, 34)  # padded to even sizes
        assert sum(1 for _ in reader) == t.n_chunks + 1  # after the reset and every chunk
    assert result.to_json()["video_paths"] == [t.video_path for t in result.trials]


def test_write_mp4_checks_its_frames(tmp_path):
    ok = np.zeros((16, 16, 3), dtype=np.uint8)
    assert write_mp4(tmp_path / "a.mp4", [ok, ok], fps=10).is_file()
    with pytest.raises(ValueError, match="at least one"):
        write_mp4(tmp_path / "b.mp4", [], fps=10)
    with pytest.raises(ValueError, match="uint8"):
        write_mp4(tmp_path / "c.mp4", [ok.astype(float)], fps=10)
    with pytest.raises(ValueError, match="frame 1"):
        write_mp4(tmp_path / "d.mp4", [ok, np.zeros((8, 8, 3), np.uint8)], fps=10)
    with pytest.raises(ValueError, match="fps"):
        write_mp4(tmp_path / "e.mp4", [ok], fps=0)
