"""One trial of the protocol (``dele_wbc.eval.protocol``) against a deterministic fake environment."""

from __future__ import annotations

import json

import numpy as np
import pytest
from eval_fakes import (
    HIGHEST,
    N_CHUNKS,
    SCHEDULES,
    STAGE_NAMES,
    Broken,
    FakeEnv,
    FakeFactory,
    Policy,
    Recorder,
)

from dele_wbc.actions import ChunkPrefix
from dele_wbc.eval import END_REASONS, ChunkPolicy, PrefixChunkPolicy, evaluate, run_trial


def run(policy=None, factory=None, **kwargs):
    kwargs.setdefault("progress", False)
    kwargs.setdefault("n_trials", 4)
    return evaluate(policy or Policy(), factory or FakeFactory(), **kwargs)


def test_policy_protocol():
    assert isinstance(Policy(), ChunkPolicy)


def test_trials_seeds_and_records():
    policy, factory = Policy(), FakeFactory()
    result = run(policy, factory, start_seed=10)
    seeds = [10, 11, 12, 13]
    assert [t.seed for t in result.trials] == seeds
    assert [t.episode_ix for t in result.trials] == [0, 1, 2, 3]
    assert policy.seeds == seeds
    assert [e.seed for e in factory.envs] == seeds
    assert [e.reset_seeds for e in factory.envs] == [[s] for s in seeds]
    assert all(e.closed for e in factory.envs), "an env_factory's environment is closed after its trial"
    for t in result.trials:
        s = t.seed % 4
        assert t.highest_stage == HIGHEST[s]
        assert t.n_chunks == N_CHUNKS[s]
        assert t.sim_time == float(N_CHUNKS[s])
        assert t.end == SCHEDULES[s][1] and t.end in END_REASONS
        assert t.success == (s == 0)
        assert t.unsafe == (s == 2)
        assert t.truncated == (SCHEDULES[s][1] == "budget")
        assert t.error is None and t.wall_s >= 0.0
    by_seed = {t.seed % 4: t for t in result.trials}
    assert by_seed[0].completion_time == 4.5
    assert by_seed[1].completion_time is None
    assert by_seed[2].unsafe_reason == "robot struck the frame: elbow"
    assert by_seed[0].unsafe_reason is None
    assert by_seed[0].sum_reward == 5.0 and by_seed[0].max_reward == 1.0
    assert by_seed[3].sum_reward == 0.0 and by_seed[3].max_reward == 0.0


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
    result = run(Policy(output=np.full((60, 14), np.nan)), n_trials=1)
    (t,) = result.trials
    assert t.end == "budget" and t.truncated and t.highest_stage == 0
    assert t.n_chunks == 6 and t.error is None
    assert run(Policy(output="not an array"), n_trials=1).trials[0].end == "budget"


def test_action_error_raised_by_the_env_is_the_policys_failure():
    result = run(Policy(output=np.zeros((60, 13))), FakeFactory(strict=True), n_trials=2)
    for t in result.trials:
        assert t.end == "malformed_chunk" and not t.success and t.n_chunks == 0
        assert t.error.startswith("ActionError: action array has shape (60, 13)")


def test_other_env_errors_propagate():
    with pytest.raises(RuntimeError, match="physics diverged"):
        run(factory=lambda seed: Broken(seed))


def test_environments_must_agree_on_the_number_of_stages():
    with pytest.raises(ValueError, match="stages"):
        run(factory=lambda seed: FakeEnv(seed, num_stages=4 if seed == 0 else 5), n_trials=2)


def test_stage_names_come_from_the_environment():
    assert run(n_trials=1).stage_names == STAGE_NAMES  # its stage_names attribute
    assert run(factory=FakeFactory(names="info"), n_trials=1).stage_names == STAGE_NAMES
    result = run(factory=FakeFactory(num_stages=5, names=None), n_trials=1, task="pepsi")
    assert result.stage_names == tuple(f"stage {k}" for k in range(1, 6))
    assert result.task == "pepsi"


def test_run_trial_alone(tmp_path):
    env = FakeEnv()
    calls = []
    run_ = run_trial(Policy(), env, seed=4, episode_ix=2, video=True, on_chunk=lambda *a: calls.append(a))
    assert run_.record.seed == 4 and run_.record.episode_ix == 2 and run_.record.success
    assert run_.num_stages == 4 and run_.stage_names == STAGE_NAMES
    assert len(run_.frames) == N_CHUNKS[0] + 1 and run_.frames[0].shape == (33, 47, 3)
    assert calls == [(2, k, float(k), SCHEDULES[0][0][k - 1]) for k in range(1, 6)]
    assert not env.closed, "the caller owns the environment"


def test_observer_sees_every_chunk_in_the_trials_directory(tmp_path):
    recorder = Recorder()
    run_ = run_trial(Policy(fail_at={1: 2}), FakeEnv(), seed=1, episode_ix=0, observer=recorder, directory=tmp_path)
    assert run_.record.end == "policy_error"
    assert run_.recorded == {"path": str(tmp_path / "episode.jsonl"), "frames": 3, "end": "policy_error"}
    rows = [json.loads(line) for line in (tmp_path / "episode.jsonl").read_text().splitlines()]
    assert rows[0]["seed"] == 1 and [r["k"] for r in rows] == [0, 1, 2]


def test_environment_without_num_stages_is_an_error():
    class Nameless(FakeEnv):
        def _info(self):
            info = super()._info()
            del info["num_stages"]
            return info

    with pytest.raises(ValueError, match="num_stages"):
        run(factory=lambda seed: Nameless(seed), n_trials=1)


def test_held_chunks_are_counted_as_faults():
    """A chunk the environment holds on (``info["fault"]``) counts in the record, the JSON and
    the table: the evaluation reports how many chunks failed validation."""
    good = run(n_trials=2)
    assert all(t.n_faults == 0 for t in good.trials)
    bad = run(Policy(output=np.full((60, 14), np.nan)), n_trials=2)
    assert all(t.n_faults == t.n_chunks > 0 for t in bad.trials)
    assert all(t["n_faults"] == t["n_chunks"] for t in bad.to_json()["per_episode"])
    assert f"faults {sum(t.n_chunks for t in bad.trials)} of" in bad.table()


class PrefixedEnv(FakeEnv):
    """A FakeEnv that reports a prefix after every step (an asynchronous env) and is told
    the policy's time."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.policy_ms = []

    def step(self, chunk):
        obs, reward, terminated, truncated, info = super().step(chunk)
        info["prefix"] = ChunkPrefix(np.zeros((4, 14)), 2)
        return obs, reward, terminated, truncated, info

    def note_policy_time(self, ms):
        self.policy_ms.append(ms)


class PrefixPolicy(Policy):
    def __init__(self):
        super().__init__()
        self.prefixes = []

    def act_with_prefix(self, obs, info, prefix):
        self.prefixes.append(prefix)
        return self.act(obs, info)


def test_an_asynchronous_env_has_chunks_requested_with_the_prefix():
    env, policy = PrefixedEnv(), PrefixPolicy()
    run_ = run_trial(policy, env, seed=0, episode_ix=0)
    n = run_.record.n_chunks
    assert isinstance(policy, PrefixChunkPolicy) and len(policy.prefixes) == n - 1  # the first has none
    assert all(p.delay == 2 for p in policy.prefixes)
    assert len(env.policy_ms) == n and all(ms >= 0.0 for ms in env.policy_ms)
    plain = run_trial(Policy(), PrefixedEnv(), seed=0, episode_ix=0).record  # asked with act
    assert (plain.n_chunks, plain.success) == (n, run_.record.success)
