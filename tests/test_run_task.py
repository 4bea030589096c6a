"""``examples/run_task.py``: one task or all of them, and the macro table."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
import run_task  # noqa: E402

from dele_wbc.errors import ConfigError, RolloutError, RolloutInterrupted  # noqa: E402
from dele_wbc.eval import EvalResult, TrialRecord  # noqa: E402
from dele_wbc.tasks import expert_path, task_names  # noqa: E402


def _result(task, k, stages, successes):
    trials = tuple(
        TrialRecord(i, i, s, ok, 20.0 if ok else None, False, None, 30.0, 10, 1.0, end="success" if ok else "budget")
        for i, (s, ok) in enumerate(zip(stages, successes, strict=True))
    )
    return EvalResult(
        task=task,
        policy="fake",
        privileged=True,
        num_stages=k,
        stage_names=tuple(f"s{j}" for j in range(1, k + 1)),
        start_seed=0,
        trials=trials,
    )


def test_macro_table_weights_tasks_equally_and_counts_all_trials():
    door = _result("door", 4, [4, 4, 2, 4], [True, True, False, True])  # Prog. 87.5, 3/4
    pepsi = _result("pepsi", 5, [5, 1], [True, False])  # Prog. 60, 1/2
    text = run_task.macro_table([door, pepsi])
    rows = {line.split()[0]: line for line in text.splitlines()}
    assert "87.5" in rows["door"] and "75.0" in rows["door"] and "3/4" in rows["door"]
    assert "95.0" in rows["door"] and "16.66" in rows["door"]  # the paper's DELE-w0.5 beside
    assert rows["Macro"].split()[2] == "73.8"  # (87.5 + 60) / 2, not the trials' mean
    assert "66.7" in rows["Overall"] and "4/6" in rows["Overall"]  # 4 successes of 6 trials
    assert "30.0-90.3" in rows["Overall"] and "30.1-95.4" in rows["door"]  # the Wilson intervals


@pytest.mark.slow
def test_all_runs_every_registered_task_and_writes_one_record(tmp_path, capsys):
    out = tmp_path / "all.json"
    code = run_task.main(
        ["--task", "all", "--policy", "expert", "--trials", "1", "--max-chunks", "1", "--image-size", "16"]
        + ["--json", str(out)]
    )
    assert code == 0, "the evaluation ran: status 0, though nothing succeeds in one chunk"
    printed = capsys.readouterr().out
    assert "Macro Prog." in printed and "Overall" in printed
    record = json.loads(out.read_text())
    assert list(record["tasks"]) == list(task_names())
    assert record["macro"]["n_trials"] == len(task_names())
    assert record["tasks"]["door"]["stage_names"][0] == "handle contact"


def test_unknown_task_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as info:
        run_task.main(["--task", "laundry"])
    assert info.value.code == 2 and "invalid choice" in capsys.readouterr().err


def test_euler_steps_reach_the_dele_policy_and_only_it():
    factory = run_task.policy_factory("dele", "door", None, 30)
    assert factory.kwargs["steps"] == 30 and factory.kwargs["checkpoint"] is None
    assert run_task.policy_factory("dele", "door").kwargs["steps"] is None  # the checkpoint's own (10)
    with pytest.raises(ConfigError, match="for --policy dele"):
        run_task.policy_factory("expert", "door", None, 30)
    with pytest.raises(ConfigError, match="positive"):
        run_task.policy_factory("dele", "door", None, 0)


def test_rtc_settings_reach_the_dele_policy_and_only_it():
    factory = run_task.policy_factory("dele", "door", rtc={"beta": 1.0})
    assert factory.kwargs["rtc"] == {"beta": 1.0}
    assert "rtc" not in run_task.policy_factory("dele", "door", rtc={}).kwargs  # the sampler's defaults
    with pytest.raises(ConfigError, match="policy 'expert' has none"):
        run_task.policy_factory("expert", "door", rtc={"beta": 1.0})
    with pytest.raises(ConfigError, match="policy 'remote' has none"):
        run_task.policy_factory("remote", "door", server="ws://h:1", rtc={"schedule": "zeros"})


def test_the_door_defaults_to_the_learned_policy_and_the_other_tasks_to_their_experts():
    door = run_task.policy_factory(None, "door")
    assert door.target == run_task.DELE_POLICY and door.kwargs["checkpoint"] is None  # the committed one
    for task in task_names():
        if task != "door":
            assert run_task.policy_factory(None, task).target == expert_path(task)
    assert run_task.policy_factory("expert", "door").target == expert_path("door")


def test_remote_runs_the_policy_served_at_the_url_and_only_with_one():
    factory = run_task.policy_factory(None, "pepsi", server="ws://127.0.0.1:8000")
    assert factory.target == run_task.REMOTE_POLICY and factory.kwargs == {"url": "ws://127.0.0.1:8000"}
    assert run_task.policy_factory("remote", "door", server="ws://h:1").target == run_task.REMOTE_POLICY
    with pytest.raises(ConfigError, match="go together"):
        run_task.policy_factory("remote", "door")
    with pytest.raises(ConfigError, match="go together"):
        run_task.policy_factory("expert", "door", server="ws://h:1")
    with pytest.raises(ConfigError, match="the server's"):
        run_task.policy_factory("remote", "door", Path("ck"), server="ws://h:1")


@pytest.mark.slow
def test_a_served_checkpoint_runs_a_trial_through_the_command(tmp_path):
    """``--server``: the committed door checkpoint behind ``dele.serve`` drives a short trial."""
    from dele.runner import DeleChunkPolicy
    from dele.serve.server import PolicyServer
    from dele.serve.service import DeleService

    out = tmp_path / "remote.json"
    with PolicyServer(DeleService(DeleChunkPolicy()), host="127.0.0.1", port=0) as server:
        args = ["--task", "door", "--server", server.url, "--trials", "1", "--max-chunks", "2", "--workers", "1"]
        assert run_task.main([*args, "--json", str(out)]) in (0, 1)  # 1: the trial did not succeed in 2 chunks
    episode = json.loads(out.read_text())["per_episode"]
    assert len(episode) == 1 and episode[0]["n_chunks"] == 2, episode


# -- exit statuses and what is written, with the evaluation replaced by a fake (no trial runs) --

EXPERT = ["--task", "door", "--policy", "expert", "--workers", "1"]


@pytest.fixture
def fake_evaluate(monkeypatch):
    """``run_task.evaluate`` returning ``calls["result"]`` (or raising ``calls["raise"]``)."""
    calls = {"n": 0, "result": _result("door", 4, [4, 2, 2, 1], [True, False, False, False])}

    def evaluate(policy, env, **kwargs):
        calls["n"] += 1
        calls["kwargs"] = kwargs
        if "raise" in calls:
            raise calls["raise"]
        return calls["result"]

    monkeypatch.setattr(run_task, "evaluate", evaluate)
    return calls


def test_an_evaluation_that_ran_exits_0_whatever_its_success_rate(fake_evaluate, capsys):
    assert run_task.main(EXPERT) == 0 and fake_evaluate["n"] == 1
    assert "Wall time" in capsys.readouterr().out


def test_a_seed_set_names_the_first_seed_and_the_trials(fake_evaluate):
    from dele_wbc.eval.seeds import FINAL, VALIDATION

    assert run_task.main([*EXPERT, "--seed-set", "final"]) == 0
    assert fake_evaluate["kwargs"]["start_seed"] == FINAL.start and fake_evaluate["kwargs"]["n_trials"] == len(FINAL)
    assert run_task.main([*EXPERT, "--seed-set", "validation"]) == 0
    assert fake_evaluate["kwargs"]["start_seed"] == VALIDATION.start
    assert run_task.main(EXPERT) == 0  # the defaults: seed 0, the paper's 20 trials
    assert fake_evaluate["kwargs"]["start_seed"] == 0 and fake_evaluate["kwargs"]["n_trials"] == 20


@pytest.mark.parametrize("extra", [["--seed", "3"], ["--trials", "5"]])
def test_a_seed_set_with_its_own_seeds_is_a_usage_error(fake_evaluate, capsys, extra):
    with pytest.raises(SystemExit) as info:
        run_task.main([*EXPERT, "--seed-set", "final", *extra])
    assert info.value.code == 2 and "--seed-set final names its seeds" in capsys.readouterr().err
    assert fake_evaluate["n"] == 0


@pytest.mark.parametrize("rate, code", [("0.25", 0), ("0", 0), ("0.26", 1), ("1", 1)])
def test_fail_under_gates_on_the_success_rate(fake_evaluate, capsys, rate, code):
    assert run_task.main([*EXPERT, "--fail-under", rate]) == code  # 1 success in 4 trials
    err = capsys.readouterr().err
    assert (f"below --fail-under {float(rate):g}" in err) == (code == 1)


@pytest.mark.parametrize(
    "option, value, message",
    [
        ("--seed", "-5", "a seed is a non-negative int"),
        ("--trials", "0", "must be a positive int"),
        ("--n-exec", "0", "must be a positive int"),
        ("--image-size", "0", "must be a positive int"),
        ("--workers", "0", "must be a positive int"),
        ("--max-chunks", "0", "must be a positive int"),
        ("--euler-steps", "0", "must be a positive int"),
        ("--fail-under", "2", "a success rate is a fraction in [0, 1]"),
        ("--trials", "x", "invalid positive int value"),
    ],
)
def test_bad_numbers_are_usage_errors_before_any_work(fake_evaluate, capsys, option, value, message):
    with pytest.raises(SystemExit) as info:
        run_task.main([*EXPERT, option, value])
    err = capsys.readouterr().err.strip().splitlines()
    assert info.value.code == 2 and message in err[-1] and f": error: argument {option}: " in err[-1]
    assert fake_evaluate["n"] == 0


def test_unwritable_outputs_are_usage_errors_before_any_trial(fake_evaluate, tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    for argv in (["--json", str(tmp_path)], ["--json", str(blocker / "r.json")], ["--video", str(blocker / "a.mp4")]):
        with pytest.raises(SystemExit) as info:
            run_task.main([*EXPERT, *argv])
        assert info.value.code == 2 and argv[1] in capsys.readouterr().err.splitlines()[-1]
    with pytest.raises(SystemExit):  # with all, each task's video path is checked
        run_task.main(["--task", "all", "--policy", "expert", "--video", str(blocker / "a.mp4")])
    assert fake_evaluate["n"] == 0


def test_a_record_that_fails_late_is_written_elsewhere_and_exits_1(fake_evaluate, tmp_path, capsys, monkeypatch):
    target = tmp_path / "out" / "r.json"
    run_one = run_task.run_one

    def run_one_then_block(*args):
        result = run_one(*args)
        target.parent.rmdir()
        target.parent.write_text("now a file")  # the folder checked at the start is gone
        return result

    monkeypatch.setattr(run_task, "run_one", run_one_then_block)
    assert run_task.main([*EXPERT, "--json", str(target)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: --json {target} cannot be written")
    fallback = Path(err[0].rsplit("the record is in ", 1)[1])
    try:
        assert json.loads(fallback.read_text())["n_trials"] == 4
    finally:
        fallback.unlink()


def test_ctrl_c_writes_the_finished_trials_and_exits_130(fake_evaluate, tmp_path, capsys):
    partial = _result("door", 4, [4, 1], [True, False])
    fake_evaluate["raise"] = RolloutInterrupted([], 20, partial)
    out = tmp_path / "r.json"
    assert run_task.main([*EXPERT, "--json", str(out)]) == 130
    captured = capsys.readouterr()
    assert captured.err.strip().splitlines() == [f"interrupted: 2 of 20 trials finished; its record is in {out}"]
    record = json.loads(out.read_text())
    assert record["interrupted"] is True and record["n_trials"] == 2 and "Traceback" not in captured.err
    assert record["command"] == [*EXPERT, "--json", str(out)]  # the options the record was made with
    assert "Prog." in captured.out, "the finished trials' table"
    fake_evaluate["raise"] = RolloutInterrupted([], 20, None)
    assert run_task.main(EXPERT) == 130
    assert capsys.readouterr().err.strip() == "interrupted: 0 of 20 trials finished; nothing written"


@pytest.mark.parametrize(
    "error, code, line",
    [
        (
            ConfigError("DoorConfig.door_width = 9 is outside [0.6, 1.2]"),
            2,
            ": error: DoorConfig.door_width",
        ),
        (RolloutError("no trial reported the number of stages"), 1, "error: RolloutError: no trial reported"),
    ],
)
def test_errors_while_it_runs_are_one_line(fake_evaluate, capsys, error, code, line):
    fake_evaluate["raise"] = error
    if code == 2:
        with pytest.raises(SystemExit) as info:
            run_task.main(EXPERT)
        assert info.value.code == 2
    else:
        assert run_task.main(EXPERT) == code
    err = capsys.readouterr().err.strip().splitlines()
    assert line in err[-1] and not any("Traceback" in x for x in err)


def test_a_checkpoint_error_from_a_worker_is_a_usage_error(fake_evaluate, capsys):
    from dele.errors import CheckpointError

    fake_evaluate["raise"] = CheckpointError("/ckpt/model.safetensors", "truncated")
    with pytest.raises(SystemExit) as info:
        run_task.main(["--task", "door", "--policy", "dele", "--workers", "2"])
    assert info.value.code == 2
    assert capsys.readouterr().err.splitlines()[-1].endswith(": error: /ckpt/model.safetensors: truncated")


def _broken_checkpoints(tmp_path):
    from dele.runner import DEFAULT_CHECKPOINT

    empty = tmp_path / "empty"
    empty.mkdir()
    truncated = tmp_path / "truncated"
    shutil.copytree(DEFAULT_CHECKPOINT, truncated)
    weights = truncated / "model.safetensors"
    weights.write_bytes(weights.read_bytes()[:1000])
    unknown = tmp_path / "unknown"
    shutil.copytree(DEFAULT_CHECKPOINT, unknown)
    config = json.loads((unknown / "config.json").read_text())
    config["model"]["no_such_field"] = 1
    (unknown / "config.json").write_text(json.dumps(config))
    return {
        tmp_path / "missing": "no such checkpoint folder",
        empty: "config.json: file is missing",
        truncated: "truncated or altered",
        unknown: "no_such_field",
    }


def test_a_bad_checkpoint_fails_in_this_process_before_any_worker(fake_evaluate, tmp_path, capsys):
    for path, problem in _broken_checkpoints(tmp_path).items():
        with pytest.raises(SystemExit) as info:
            run_task.main(["--task", "door", "--checkpoint", str(path), "--workers", "2"])
        last = capsys.readouterr().err.strip().splitlines()[-1]
        assert info.value.code == 2 and ": error: --checkpoint: " in last and problem in last
    assert fake_evaluate["n"] == 0


def test_workers_default_to_the_cores_and_ray_to_one(fake_evaluate, capsys):
    run_task.main(["--task", "door", "--policy", "expert", "--trials", "1000"])
    assert fake_evaluate["kwargs"]["workers"] == run_task.default_workers(1000)
    run_task.main(["--task", "door", "--policy", "expert", "--trials", "1"])
    assert fake_evaluate["kwargs"]["workers"] == 1, "at most one per trial"
    run_task.main(["--task", "door", "--policy", "expert", "--ray", "auto"])
    assert fake_evaluate["kwargs"]["workers"] == 1 and fake_evaluate["kwargs"]["ray"] == "auto"
    with pytest.raises(SystemExit) as info:
        run_task.main(["--task", "door", "--policy", "expert", "--ray", "--workers", "2"])
    assert info.value.code == 2 and "not both" in capsys.readouterr().err


def test_help_documents_the_exit_statuses(capsys):
    with pytest.raises(SystemExit) as info:
        run_task.main(["--help"])
    out = capsys.readouterr().out
    assert info.value.code == 0
    for status in ("0 ", "1 ", "2 ", "130 "):
        assert f"\n  {status}" in out.split("exit status:")[1]


def test_an_error_in_a_later_task_still_writes_what_ran(fake_evaluate, tmp_path, monkeypatch, capsys):
    first = fake_evaluate["result"]

    def evaluate(policy, env, **kwargs):
        fake_evaluate["n"] += 1
        if fake_evaluate["n"] > 1:
            raise RolloutError("no trial reported the number of stages")
        return first

    monkeypatch.setattr(run_task, "evaluate", evaluate)
    out = tmp_path / "all.json"
    assert run_task.main(["--task", "all", "--policy", "expert", "--json", str(out)]) == 1
    assert list(json.loads(out.read_text())["tasks"]) == ["door"]
    assert capsys.readouterr().err.strip().splitlines()[-1].startswith("error: RolloutError: ")


# -- asynchronous execution --


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--latency-ms", "100"], "--latency-ms requires --async"),
        (["--request-steps", "3", "--latency-measured"], "--latency-measured, --request-steps requires --async"),
        (["--async", "--latency-ms", "-5"], "LatencyModel.fixed_ms = -5.0 is outside its range"),
        (["--async", "--latency-jitter-ms", "nan"], "LatencyModel.jitter_ms = nan"),
        (["--async", "--latency-measured", "--latency-jitter-ms", "5"], "LatencyModel.jitter_ms = 5.0 must be 0"),
        (["--async", "--request-steps", "15"], "AsyncExecution.request_steps = 15 must be below n_exec = 15"),
        (["--async", "--latency-ms", "900"], "AsyncExecution.latency = "),
    ],
)
def test_bad_latency_options_are_usage_errors_naming_the_field(fake_evaluate, capsys, options, message):
    with pytest.raises(SystemExit) as info:
        run_task.main([*EXPERT, *options])
    assert info.value.code == 2 and message in capsys.readouterr().err
    assert fake_evaluate["n"] == 0


def test_async_options_reach_the_environment(monkeypatch, capsys):
    seen = {}

    def evaluate(policy, env, **kwargs):
        seen["env"] = env
        return _result("door", 4, [4], [True])

    monkeypatch.setattr(run_task, "evaluate", evaluate)
    assert run_task.main([*EXPERT, "--trials", "1", "--async", "--latency-ms", "100", "--latency-jitter-ms", "50"]) == 0
    latency = seen["env"].execution.latency
    assert (latency.fixed_ms, latency.jitter_ms, latency.measured) == (100.0, 50.0, False)
    assert "asynchronous (latency 100 ms + U[0, 50) ms seeded)" in capsys.readouterr().out
    assert run_task.main([*EXPERT, "--trials", "1"]) == 0
    assert seen["env"].execution is None


@pytest.mark.slow
def test_async_records_are_the_same_serially_on_workers_and_on_ray(tmp_path, ray_local, capsys):
    """The deterministic latency modes (a fixed part and a seeded random part); and a zero
    latency gives the synchronous record."""
    from dele_wbc.eval.report import without_timings

    short = [*EXPERT[:-2], "--trials", "2", "--max-chunks", "4", "--image-size", "32"]
    late = ["--async", "--latency-ms", "100", "--latency-jitter-ms", "150"]
    records = {}
    for label, options in (
        ("serial", [*late, "--workers", "1"]),
        ("workers", [*late, "--workers", "2"]),
        ("ray", [*late, "--ray"]),
        ("sync", ["--workers", "1"]),
        ("zero", ["--async", "--latency-ms", "0", "--workers", "1"]),
    ):
        path = tmp_path / f"{label}.json"
        assert run_task.main([*short, *options, "--json", str(path)]) == 0, capsys.readouterr().err
        records[label] = without_timings(json.loads(path.read_text()))
        assert records[label].pop("command")[-2:] == ["--json", str(path)]  # the options, which differ here
    assert records["serial"]["per_episode"][1]["n_chunks"] == 4
    assert records["serial"] == records["workers"] == records["ray"]
    assert records["serial"] != records["sync"], "the latency moved the switches"
    assert records["zero"] == records["sync"], "a zero delay is synchronous execution"


# -- --rerun: each trial logged for Rerun (the extra dele-wbc[rerun]) --


def test_rerun_without_rerun_sdk_is_a_usage_error_before_any_trial(fake_evaluate, tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "rerun", None)  # import rerun raises ImportError
    with pytest.raises(SystemExit) as info:
        run_task.main([*EXPERT, "--rerun", str(tmp_path / "door.rrd")])
    err = capsys.readouterr().err.splitlines()[-1]
    assert info.value.code == 2 and "pip install 'dele-wbc[rerun]'" in err
    assert fake_evaluate["n"] == 0 and not (tmp_path / "door.rrd").exists()


def test_rerun_with_async_or_an_unwritable_path_is_a_usage_error(fake_evaluate, tmp_path, capsys):
    pytest.importorskip("rerun", reason="rerun-sdk is the optional extra dele-wbc[rerun]; CI's dev install has none")
    blocker = tmp_path / "file"
    blocker.write_text("x")
    for argv, message in (
        (["--async", "--latency-ms", "100", "--rerun", str(tmp_path / "a.rrd")], "without --async"),
        (["--rerun", str(blocker / "a.rrd")], str(blocker / "a.rrd")),
    ):
        with pytest.raises(SystemExit) as info:
            run_task.main([*EXPERT, *argv])
        assert info.value.code == 2 and message in capsys.readouterr().err.splitlines()[-1]
    assert fake_evaluate["n"] == 0
    assert run_task.main([*EXPERT, "--rerun", str(tmp_path / "a.rrd")]) == 0
    assert fake_evaluate["kwargs"]["observer"].target == run_task.RERUN_OBSERVER


@pytest.mark.slow
def test_rerun_writes_each_trial_and_leaves_the_record_unchanged(tmp_path, capsys):
    """``--rerun FILE.rrd``: trial 0 in FILE.rrd, trial 1 in FILE_1.rrd, each a recording of
    its own seed; the JSON record is the one without --rerun (its command line aside)."""
    rr = pytest.importorskip(
        "rerun", reason="rerun-sdk is the optional extra dele-wbc[rerun]; CI's dev install has none"
    )
    from dele_wbc.eval.report import without_timings

    short = [*EXPERT, "--trials", "2", "--max-chunks", "2", "--image-size", "32"]
    rrd = tmp_path / "door.rrd"
    records = {}
    for label, options in (("plain", []), ("rerun", ["--rerun", str(rrd)])):
        path = tmp_path / f"{label}.json"
        assert run_task.main([*short, *options, "--json", str(path)]) == 0, capsys.readouterr().err
        records[label] = without_timings(json.loads(path.read_text()))
        assert records[label].pop("command") == [*short, *options, "--json", str(path)]
    assert records["plain"] == records["rerun"]
    for i, path in enumerate((rrd, tmp_path / "door_1.rrd")):
        assert path.stat().st_size > 0
        (recording,) = rr.chunk.RrdReader(path).recordings()
        assert recording.recording_id == f"door-seed-{i}"
