"""Tests of dele.collect.cli: the command line, its help and its exit status on a refused collection."""

from __future__ import annotations

import subprocess
import sys

import pytest
from dele.collect.cli import main

from dele_wbc.eval import usable_cores


def test_refused_seeds_exit_with_status_2_and_the_reason(tmp_path, capsys):
    assert main(["--episodes", "2", "--out", str(tmp_path / "z"), "--seed", "18"]) == 2
    assert "include the evaluation's seeds [18, 19]" in capsys.readouterr().err
    assert not (tmp_path / "z").exists()


def test_help_names_the_module_command(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--help"])
    assert stop.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: python -m dele.collect")
    assert "Demonstrations: ``python -m dele.collect --task door --episodes N --out DIR``." in out
    assert "--allow-eval-seeds" not in out  # never offered


@pytest.mark.slow
def test_python_dash_m_runs_the_command_line():
    done = subprocess.run([sys.executable, "-m", "dele.collect", "--help"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "--episodes EPISODES" in done.stdout and "--image-size IMAGE_SIZE" in done.stdout


def test_a_perturbation_out_of_range_exits_with_status_2_and_the_field(tmp_path, capsys):
    assert main(["--episodes", "1", "--out", str(tmp_path / "z"), "--perturb", "1.5"]) == 2
    assert "got 1.5" in capsys.readouterr().err
    assert main(["--episodes", "1", "--out", str(tmp_path / "z"), "--perturb", "-0.2"]) == 2
    assert "Perturbation.probability must be in [0, 1.0], got -0.2" in capsys.readouterr().err
    assert not (tmp_path / "z").exists()


def test_a_miss_rate_out_of_range_or_with_a_perturbation_exits_with_status_2(tmp_path, capsys):
    assert main(["--episodes", "1", "--out", str(tmp_path / "z"), "--miss", "1.5"]) == 2
    assert "MissRehearsal.probability must be in [0.0, 1.0], got 1.5" in capsys.readouterr().err
    assert main(["--episodes", "1", "--out", str(tmp_path / "z"), "--miss", "0.5", "--perturb", "0.3"]) == 2
    assert "give one of them" in capsys.readouterr().err
    assert not (tmp_path / "z").exists()


def test_a_dagger_beta_out_of_range_or_with_a_rehearsal_exits_with_status_2(tmp_path, capsys):
    out = ["--episodes", "1", "--out", str(tmp_path / "z"), "--dagger", "ckpt"]
    assert main([*out, "--dagger-beta", "1.5"]) == 2
    assert "Dagger.expert_probability must be in [0, 1], got 1.5" in capsys.readouterr().err
    assert main([*out, "--miss", "0.5"]) == 2
    assert "give one of them" in capsys.readouterr().err
    assert not (tmp_path / "z").exists()


@pytest.mark.parametrize(("argv", "expected"), [([], "cores"), (["--workers", "1"], 1), (["--workers", "3"], 3)])
def test_workers_default_to_the_usable_cores_at_most_one_per_episode(tmp_path, monkeypatch, argv, expected):
    import dele.collect.cli as cli

    seen = {}

    def fake_collect(task, episodes, out, **kwargs):
        seen.update(kwargs)
        raise cli.DatasetError("stop here")

    monkeypatch.setattr(cli, "collect", fake_collect)
    assert main(["--episodes", "1000", "--out", str(tmp_path / "d"), *argv]) == 2
    assert seen["workers"] == (usable_cores() if expected == "cores" else expected)
    assert main(["--episodes", "1", "--out", str(tmp_path / "d")]) == 2
    assert seen["workers"] == 1, "by default at most one worker per episode"


def test_a_kill_stops_the_collection_as_ctrl_c_does_and_resume_is_passed_on(tmp_path, monkeypatch):
    import os
    import signal

    import dele.collect.cli as cli

    seen = {}

    def killed_collect(task, episodes, out, **kwargs):
        seen.update(kwargs)
        os.kill(os.getpid(), signal.SIGTERM)  # what a session's end sends
        raise AssertionError("the signal did not interrupt the collection")

    monkeypatch.setattr(cli, "collect", killed_collect)
    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(KeyboardInterrupt, match="signal"):
        main(["--episodes", "2", "--out", str(tmp_path / "d"), "--resume"])
    assert seen["resume"] is True
    assert signal.getsignal(signal.SIGTERM) is before, "the handler is the caller's again"
