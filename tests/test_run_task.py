"""``examples/run_task.py``: one task or all of them, and the macro table."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
import run_task  # noqa: E402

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


@pytest.mark.slow
def test_all_runs_every_registered_task_and_writes_one_record(tmp_path, capsys):
    out = tmp_path / "all.json"
    code = run_task.main(
        ["--task", "all", "--policy", "expert", "--trials", "1", "--max-chunks", "1", "--image-size", "16"]
        + ["--json", str(out)]
    )
    assert code == 1  # nothing succeeds in one chunk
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
    with pytest.raises(SystemExit, match="for --policy dele"):
        run_task.policy_factory("expert", "door", None, 30)
    with pytest.raises(SystemExit, match="positive"):
        run_task.policy_factory("dele", "door", None, 0)


def test_the_door_defaults_to_the_learned_policy_and_the_other_tasks_to_their_experts():
    door = run_task.policy_factory(None, "door")
    assert door.target == run_task.DELE_POLICY and door.kwargs["checkpoint"] is None  # the committed one
    for task in task_names():
        if task != "door":
            assert run_task.policy_factory(None, task).target == expert_path(task)
    assert run_task.policy_factory("expert", "door").target == expert_path("door")
