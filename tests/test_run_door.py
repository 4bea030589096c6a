"""``examples/run_door.py``: the options of the executors, end to end on short trials."""

from __future__ import annotations

import json
import sys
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
    assert code == 1  # no trial can succeed in 2 chunks
    record = json.loads(out.read_text())
    assert [e["seed"] for e in record["per_episode"]] == [0, 1]
    assert all(e["end"] == "max_chunks" and e["n_chunks"] == 2 for e in record["per_episode"])
    assert record["stage_names"][0] == "handle contact"
    assert "Wall time" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--workers", "0"], "workers must be a positive int"),
        (["--ray", "127.0.0.1:1"], "Ray address '127.0.0.1:1' does not answer"),
    ],
)
def test_bad_executor_options_are_usage_errors(argv, message, capsys):
    with pytest.raises(SystemExit) as info:
        run_door.main(["--trials", "1", "--max-chunks", "1", *argv])
    assert info.value.code == 2 and message in capsys.readouterr().err
