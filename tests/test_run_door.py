"""``examples/run_door.py``: the options of the executors, end to end on short trials."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
import run_door  # noqa: E402


@pytest.mark.slow
def test_two_workers_write_the_record(tmp_path, capsys):
    out = tmp_path / "door.json"
    code = run_door.main(
        ["--policy", "expert", "--trials", "2", "--workers", "2", "--max-chunks", "2", "--image-size", "16"]
        + ["--json", str(out)]
    )
    assert code == 0, "the evaluation ran, though no trial can succeed in 2 chunks"
    record = json.loads(out.read_text())
    assert [e["seed"] for e in record["per_episode"]] == [0, 1]
    assert all(e["end"] == "max_chunks" and e["n_chunks"] == 2 for e in record["per_episode"])
    assert record["stage_names"][0] == "handle contact"
    assert "Wall time" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--workers", "0"], "argument --workers: must be a positive int"),
        (["--ray", "127.0.0.1:1"], "Ray address '127.0.0.1:1' does not answer"),
    ],
)
def test_bad_executor_options_are_usage_errors(argv, message, capsys):
    with pytest.raises(SystemExit) as info:
        run_door.main(["--trials", "1", "--max-chunks", "1", *argv])
    assert info.value.code == 2 and message in capsys.readouterr().err


# Ctrl-C raises KeyboardInterrupt, as in a terminal, even where the test runner was started in
# the background of a shell, which leaves SIGINT ignored in every child
INTERRUPTIBLE = (
    "import runpy, signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
    "sys.argv = sys.argv[1:]; sys.path.insert(0, sys.argv[0].rpartition('/')[0]); "
    "runpy.run_path(sys.argv[0], run_name='__main__')"
)


@pytest.mark.slow
def test_ctrl_c_writes_the_finished_trials_and_exits_130(tmp_path):
    out = tmp_path / "door.json"
    script = Path(__file__).resolve().parents[1] / "examples" / "run_door.py"
    argv = ["--policy", "expert", "--trials", "20", "--workers", "2", "--max-chunks", "2", "--image-size", "16"]
    proc = subprocess.Popen(
        [sys.executable, "-c", INTERRUPTIBLE, str(script), *argv, "--json", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, like a terminal's job
    )
    lines = []
    deadline = time.monotonic() + 300
    while not any("trial 1/20" in x for x in lines):  # the progress line of the first finished trial
        line = proc.stderr.readline()
        assert line and time.monotonic() < deadline, "".join(lines) + proc.stderr.read()
        lines.append(line)
    os.killpg(proc.pid, signal.SIGINT)
    stdout, rest = proc.communicate(timeout=60)
    err = "".join(lines) + rest
    assert proc.returncode == 130 and "Traceback" not in err, err[-3000:]
    record = json.loads(out.read_text())
    finished = record["n_trials"]
    assert record["interrupted"] is True and 1 <= finished < 20
    assert err.strip().splitlines()[-1] == f"interrupted: {finished} of 20 trials finished; its record is in {out}"
    assert "Prog." in stdout
