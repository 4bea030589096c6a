"""``examples/run_support.py``: argument types, output checks before the trials, fallbacks after them."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
import run_support  # noqa: E402


@pytest.mark.parametrize(
    "kind, text, message",
    [
        (run_support.positive_int, "0", "must be a positive int, got 0"),
        (run_support.positive_int, "-3", "must be a positive int, got -3"),
        (run_support.seed_int, "-5", "a seed is a non-negative int, got -5"),
        (run_support.rate, "2", "a success rate is a fraction in [0, 1], got 2"),
        (run_support.rate, "-0.1", "a success rate is a fraction in [0, 1]"),
        (run_support.rate, "nan", "a success rate is a fraction in [0, 1]"),
    ],
)
def test_argument_types_reject_bad_values(kind, text, message):
    with pytest.raises(argparse.ArgumentTypeError) as info:
        kind(text)
    assert message in str(info.value)


def test_argument_types_accept_their_range():
    assert run_support.positive_int("1") == 1 and run_support.seed_int("0") == 0
    assert run_support.rate("0") == 0.0 and run_support.rate("1") == 1.0 and run_support.rate("0.9") == 0.9


def test_default_workers_are_the_usable_cores_at_most_one_per_trial():
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    assert run_support.default_workers(10**6) == cores
    assert run_support.default_workers(1) == 1


def test_writable_problem(tmp_path):
    a_file = tmp_path / "file"
    a_file.write_text("x")
    assert run_support.writable_problem(tmp_path / "new" / "deeper" / "r.json", "--json") is None
    assert (tmp_path / "new" / "deeper").is_dir() and not list((tmp_path / "new" / "deeper").iterdir())
    assert "is a directory" in run_support.writable_problem(tmp_path, "--json")
    problem = run_support.writable_problem(a_file / "sub" / "r.json", "--video")
    assert problem == f"--video {a_file / 'sub' / 'r.json'} cannot be written: {a_file} is a file, not a folder"
    assert run_support.writable_problem(a_file, "--json") is None and a_file.read_text() == "x", "left as it was"


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only folder: no permission to lack")
def test_writable_problem_without_permission(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    assert "Permission denied" in run_support.writable_problem(locked / "r.json", "--json")


def test_a_record_that_cannot_go_where_asked_goes_to_a_temporary_file(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    written, problem = run_support.write_record({"n_trials": 3}, blocker / "r.json")
    try:
        assert problem is not None and str(blocker / "r.json") in problem
        assert written.name.startswith("r_") and json.loads(written.read_text()) == {"n_trials": 3}
    finally:
        written.unlink()
    written, problem = run_support.write_record({"n_trials": 3}, tmp_path / "ok" / "r.json")
    assert problem is None and written == tmp_path / "ok" / "r.json" and written.read_text().endswith("}\n")


def test_videos_that_cannot_be_moved_stay_where_a_line_says(tmp_path, capsys):
    staging = tmp_path / "staging"
    staging.mkdir()
    for i in (0, 2):
        (staging / f"eval_episode_{i}.mp4").write_bytes(b"mp4 %d" % i)
    assert run_support.move_videos(staging, tmp_path / "out" / "door.mp4", 3) == 0
    assert (tmp_path / "out" / "door.mp4").read_bytes() == b"mp4 0"
    assert (tmp_path / "out" / "door_2.mp4").read_bytes() == b"mp4 2" and not staging.exists()
    staging.mkdir()
    (staging / "eval_episode_0.mp4").write_bytes(b"mp4 0")
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert run_support.move_videos(staging, blocker / "door.mp4", 1) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"they are in {staging}" in err
    assert (staging / "eval_episode_0.mp4").read_bytes() == b"mp4 0", "not lost"


def test_a_checkpoint_that_does_not_load_is_named(tmp_path):
    assert run_support.check_checkpoint(None) is None, "the committed checkpoint loads"
    assert (
        run_support.check_checkpoint(tmp_path / "none")
        == f"--checkpoint: {tmp_path / 'none'}: no such checkpoint folder"
    )


def test_trial_paths_follow_the_videos_convention():
    assert run_support.trial_path(Path("out/door.rrd"), 0) == Path("out/door.rrd")
    assert run_support.trial_path(Path("out/door.rrd"), 3) == Path("out/door_3.rrd")


def test_each_recording_is_written_as_its_trial_finishes_or_kept_where_a_line_says(tmp_path, capsys):
    from dele_wbc.eval import TrialOutcome, TrialRecord
    from dele_wbc.eval.rerun_log import RerunLog

    def outcome(i):
        record = TrialRecord(i, i, 0, False, None, False, None, 1.0, 1, 0.1, end="max_chunks")
        return TrialOutcome(record=record, num_stages=4, recorded=RerunLog(episode_ix=i, seed=i, rrd=b"rrd %d" % i))

    args = argparse.Namespace(problems=0)
    write = run_support.rerun_writer(tmp_path / "out" / "door.rrd", args)
    done = [outcome(1), outcome(0)]
    for o in done:
        write(o)
    assert (tmp_path / "out" / "door.rrd").read_bytes() == b"rrd 0"
    assert (tmp_path / "out" / "door_1.rrd").read_bytes() == b"rrd 1"
    assert all(o.recorded is None for o in done) and args.problems == 0, "written, then dropped"
    blocker = tmp_path / "file"
    blocker.write_text("x")
    run_support.rerun_writer(blocker / "door.rrd", args)(outcome(0))
    err = capsys.readouterr().err.strip()
    assert args.problems == 1 and len(err.splitlines()) == 1 and "cannot be written" in err
    fallback = Path(err.rpartition("it is in ")[2])
    assert fallback.read_bytes() == b"rrd 0", "not lost"
    fallback.unlink()
