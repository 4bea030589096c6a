"""What runs trials in any process (``dele_wbc.eval.worker``)."""

from __future__ import annotations

import pickle

import pytest
from eval_fakes import Broken, FakeFactory, Policy, Recorder, fake_env

import dele_wbc.errors
from dele_wbc.errors import ConfigError
from dele_wbc.eval import Factory, RolloutSpec
from dele_wbc.eval.worker import RemoteFault, RemoteTraceback, Worker, died, ray_trial, throttled


def test_an_env_factory_is_called_for_each_trial_and_closed():
    spec = RolloutSpec(Factory(Policy), FakeFactory(), n_trials=3, start_seed=5)
    worker = Worker(spec)
    outcomes = [worker.run(i) for i in (2, 0, 1)]
    assert [o.record.seed for o in outcomes] == [7, 5, 6]
    assert worker.policy() is worker.policy(), "the policy is built once per worker"
    assert [e.reset_seeds for e in spec.env.envs] == [[7], [5], [6]] and all(e.closed for e in spec.env.envs)
    assert outcomes[1].policy_name == "fake" and outcomes[1].num_stages == 4
    assert outcomes[1].latency["physics"] == [7.0] * 6  # seed 5: six chunks


def test_a_built_environment_is_reused_and_gives_the_records_of_fresh_ones():
    worker = Worker(RolloutSpec(Policy(), Factory(fake_env), n_trials=4))
    reused = [worker.run(i).record for i in range(4)]
    env = worker._env
    assert env.reset_seeds == [0, 1, 2, 3] and not env.closed
    worker.close()
    assert env.closed and worker._env is None
    fresh = [Worker(RolloutSpec(Policy(), FakeFactory(), n_trials=4)).run(i).record for i in (3, 1, 0, 2)]
    key = lambda r: (r.seed, r.highest_stage, r.end, r.n_chunks, r.sim_time)  # noqa: E731
    assert sorted(map(key, reused)) == sorted(map(key, fresh))


def test_observer_and_record_dir(tmp_path):
    spec = RolloutSpec(Policy(), FakeFactory(), n_trials=2, observer=Factory(Recorder), record_dir=tmp_path)
    worker = Worker(spec)
    o = worker.run(1)
    path = tmp_path / "episode_000001" / "episode.jsonl"
    assert o.recorded == {"path": str(path), "frames": 7, "end": "budget"} and path.is_file()


def test_video_comes_back_as_mp4_bytes():
    o = Worker(RolloutSpec(Policy(), FakeFactory(), n_trials=1, video=True)).run(0)
    assert o.video[4:8] == b"ftyp" and o.record.video_path is None
    assert Worker(RolloutSpec(Policy(), FakeFactory(), n_trials=1)).run(0).video is None


def test_remote_fault_raises_the_original_with_the_workers_traceback():
    try:
        raise ConfigError("bad override door_width=9")
    except ConfigError as exc:
        fault = RemoteFault.capture(exc, 3)
    exc = pickle.loads(pickle.dumps(fault)).exception_here()
    assert isinstance(exc, ConfigError) and str(exc) == "bad override door_width=9"
    assert isinstance(exc.__cause__, RemoteTraceback) and "trial 3" in str(exc.__cause__)
    assert "raise ConfigError" in str(exc.__cause__)

    class Unpicklable(Exception):
        pass

    try:
        raise Unpicklable("local")
    except Unpicklable as exc:
        fault = RemoteFault.capture(exc, None)
    again = fault.exception_here()
    assert isinstance(again, RuntimeError) and "Unpicklable: local" in str(again)


def test_died_is_a_failure_with_its_reason_and_unknown_progress():
    o = died(RolloutSpec(Policy(), FakeFactory(), start_seed=10), 2, "worker process died: killed by SIGKILL")
    r = o.record
    assert (r.seed, r.episode_ix, r.end, r.success, r.highest_stage) == (12, 2, "worker_died", False, 0)
    assert r.error == "worker process died: killed by SIGKILL" and o.num_stages is None
    assert r.n_chunks is None and r.sim_time is None, "unknown, not 0"


def test_died_keeps_what_was_last_heard():
    spec = RolloutSpec(Policy(), FakeFactory())
    r = died(spec, 0, "worker process died: exit code 3", 4.0, heard=(7, 6.5, 2)).record
    assert (r.n_chunks, r.sim_time, r.highest_stage, r.wall_s) == (7, 6.5, 2, 4.0)


def test_throttled_progress_sends_each_trials_first_chunk_and_every_stage_change():
    sent = []
    on_chunk = throttled(sent.append, period_s=3600.0)
    for args in ((0, 1, 1.0, 0), (0, 2, 2.0, 0), (0, 3, 3.0, 1), (0, 4, 4.0, 1), (1, 1, 1.0, 1), (1, 2, 2.0, 1)):
        on_chunk(*args)
    assert [m[1:] for m in sent] == [(0, 1, 1.0, 0), (0, 3, 3.0, 1), (1, 1, 1.0, 1)]


@pytest.mark.parametrize("name", sorted(n for n in dir(dele_wbc.errors) if n.endswith(("Error", "Interrupted"))))
def test_every_error_of_the_stack_arrives_from_a_worker_as_itself(name):
    cls = getattr(dele_wbc.errors, name)
    exc = cls([], 3) if name == "RolloutInterrupted" else cls("bad value 9")
    again = RemoteFault.capture(exc, 0).exception_here()
    assert type(again) is cls and str(again) == str(exc)


def test_ray_trial_keeps_the_worker_of_its_rollout():
    import dele_wbc.eval.worker as w

    spec = RolloutSpec(Policy(), FakeFactory(), n_trials=2)
    assert ray_trial("a", spec, 0).record.seed == 0
    first = w._ray_worker[1]
    assert ray_trial("a", spec, 1).record.seed == 1 and w._ray_worker[1] is first
    ray_trial("b", spec, 0)
    assert w._ray_worker[1] is not first
    fault = ray_trial("c", RolloutSpec(Policy(), lambda seed: Broken(seed)), 0)
    assert isinstance(fault, RemoteFault) and "physics diverged" in fault.description
    w._ray_worker = None
