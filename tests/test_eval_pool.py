"""Local worker processes (``dele_wbc.eval.pool``): same records, faults kept to their trial, no orphans."""

from __future__ import annotations

import json
import multiprocessing
import os
import pickle
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from eval_fakes import FakeFactory, Policy, Recorder, broken_env, fake_env

from dele_wbc.errors import ConfigError, RolloutError
from dele_wbc.eval import Factory, RolloutSpec, evaluate, without_timings
from dele_wbc.eval.pool import run_pool
from dele_wbc.eval.worker import RemoteTraceback

TESTS = Path(__file__).parent


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie is dead but not yet reaped
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.slow
def test_two_workers_give_the_serial_records_videos_and_episodes(tmp_path):
    runs = {}
    for label, workers in (("serial", 1), ("pool", 2)):
        out = tmp_path / label
        result = evaluate(
            Factory(Policy),
            Factory(fake_env),
            n_trials=5,
            start_seed=3,
            task="fake",
            video_dir=out / "videos",
            progress=False,
            workers=workers,
            observer=Factory(Recorder),
            record_dir=out / "episodes",
        )
        runs[label] = (result, out)
    (serial, s_out), (pool, p_out) = runs["serial"], runs["pool"]
    a, b = serial.to_json(), pool.to_json()
    assert [e["seed"] for e in b["per_episode"]] == [3, 4, 5, 6, 7]
    assert without_timings(json.loads(json.dumps(a)).copy() | {"video_paths": []}) == without_timings(
        b | {"video_paths": []}
    )
    assert [Path(p).relative_to(p_out) for p in b["video_paths"]] == [
        Path(p).relative_to(s_out) for p in a["video_paths"]
    ]
    for i in range(5):
        name = f"videos/eval_episode_{i}.mp4"
        assert (s_out / name).read_bytes() == (p_out / name).read_bytes(), name
    pids = set()
    for i in range(5):
        ep = f"episodes/episode_{i:06d}/episode.jsonl"
        s_rows = [json.loads(x) for x in (s_out / ep).read_text().splitlines()]
        p_rows = [json.loads(x) for x in (p_out / ep).read_text().splitlines()]
        assert s_rows[0].pop("pid") == os.getpid()
        pids.add(p_rows[0].pop("pid"))
        assert s_rows == p_rows
    assert len(pids) == 2 and os.getpid() not in pids, "two worker processes ran the trials"
    assert serial.latency_ms["controller"].size == pool.latency_ms["controller"].size


@pytest.mark.slow
def test_a_raising_policy_and_a_dying_worker_end_only_their_trials():
    policy = Factory(Policy, {"fail_at": {1: 2}, "exit_at": {2: (3, 1), 3: "SIGKILL"}})
    result = evaluate(policy, FakeFactory(), n_trials=6, progress=False, workers=2)
    t = result.trials
    assert t[1].end == "policy_error" and t[1].error == "ValueError: shape mismatch in the action head"
    assert t[1].highest_stage == 2  # kept: the worker lived
    assert t[2].end == "worker_died" and t[2].error == "worker process died: exit code 3"
    assert t[3].end == "worker_died" and t[3].error == "worker process died: killed by SIGKILL"
    # seed 2 died at its second chunk: what its worker last reported (chunk 1, 1 s, stage 1)
    assert (t[2].highest_stage, t[2].n_chunks, t[2].sim_time, t[2].success) == (1, 1, 1.0, False)
    # seed 3 died before its first chunk: nothing heard, so unknown rather than 0
    assert (t[3].highest_stage, t[3].n_chunks, t[3].sim_time) == (0, None, None)
    assert result.to_json()["per_episode"][3]["n_chunks"] is None
    serial = evaluate(Policy(), FakeFactory(), n_trials=6, progress=False)
    for k in (0, 4, 5):
        assert (
            without_timings(result.to_json())["per_episode"][k] == without_timings(serial.to_json())["per_episode"][k]
        )
    assert "worker_died: worker process died: exit code 3" in result.table()
    assert multiprocessing.active_children() == []


@pytest.mark.slow
def test_a_fault_of_the_stack_in_a_worker_is_raised_here():
    with pytest.raises(RuntimeError, match="physics diverged") as info:
        evaluate(Policy(), broken_env, n_trials=3, progress=False, workers=2)
    assert isinstance(info.value.__cause__, RemoteTraceback)
    assert "in step" in str(info.value.__cause__)
    assert multiprocessing.active_children() == []


def test_what_cannot_travel_fails_before_any_process_starts():
    t = time.perf_counter()
    with pytest.raises(ConfigError, match="EnvSpec"):
        evaluate(Policy(), lambda seed: fake_env(), n_trials=2, progress=False, workers=2)
    assert time.perf_counter() - t < 1.0 and multiprocessing.active_children() == []


class ExitOnUnpickle:
    def __reduce__(self):
        return (os._exit, (5,))


@pytest.mark.slow
def test_a_worker_that_cannot_start_is_a_rollout_error():
    spec = RolloutSpec(Policy(), FakeFactory(), n_trials=2)
    with pytest.raises(RolloutError, match="exited before it started .*exit code 5.*__main__"):
        run_pool(spec, pickle.dumps(ExitOnUnpickle()), [0, 1], 2, on_outcome=lambda outcome: None)
    assert multiprocessing.active_children() == []


SCRIPT = textwrap.dedent("""
    import signal
    import sys
    # Ctrl-C raises KeyboardInterrupt, as in a terminal, even where the test runner itself was
    # started in the background of a shell, which leaves SIGINT ignored in every child
    signal.signal(signal.SIGINT, signal.default_int_handler)
    sys.path.insert(0, {tests!r})
    from eval_fakes import FakeFactory, Policy
    from dele_wbc.eval import Factory, evaluate
    if __name__ == "__main__":
        evaluate(Factory(Policy, {{"delay": 0.3, "pid_dir": sys.argv[1]}}), FakeFactory(),
                 n_trials=6, workers=2, progress=True)
""")


def start_evaluation(tmp_path):
    script = tmp_path / "evaluate.py"
    script.write_text(SCRIPT.format(tests=str(TESTS)))
    pid_dir = tmp_path / "pids"
    pid_dir.mkdir()
    proc = subprocess.Popen(
        [sys.executable, str(script), str(pid_dir)], stderr=subprocess.PIPE, text=True, start_new_session=True
    )  # its own process group, like a terminal's job
    deadline = time.monotonic() + 60
    while len(list(pid_dir.iterdir())) < 2:
        assert proc.poll() is None, proc.stderr.read()
        assert time.monotonic() < deadline, "the workers did not start"
        time.sleep(0.1)
    return proc, [int(p.name) for p in pid_dir.iterdir()]


@pytest.mark.slow
def test_ctrl_c_stops_every_worker(tmp_path):
    proc, pids = start_evaluation(tmp_path)
    os.killpg(proc.pid, signal.SIGINT)  # the terminal sends it to the whole group
    _, err = proc.communicate(timeout=30)
    assert proc.returncode != 0 and "RolloutInterrupted: KeyboardInterrupt after" in err, err[-2000:]
    assert err.count("Traceback") == 1, "one traceback, the parent's: the workers ignore SIGINT"
    deadline = time.monotonic() + 5
    while any(alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(alive(p) for p in pids), "orphaned workers"


@pytest.mark.slow
def test_workers_exit_when_their_parent_is_killed(tmp_path):
    proc, pids = start_evaluation(tmp_path)
    proc.kill()
    proc.communicate(timeout=30)
    deadline = time.monotonic() + 10
    while any(alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(alive(p) for p in pids), "a worker outlived its parent"


def test_usable_cores_are_this_process_affinity():
    from dele_wbc.eval import usable_cores

    expected = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    assert usable_cores() == expected >= 1
