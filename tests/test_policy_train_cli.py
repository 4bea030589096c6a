"""``python -m dele.train`` (``dele.train_cli``): options, the refused ``--out``, Ctrl-C, exit statuses."""

from __future__ import annotations

import pytest
from dele.checkpoint import load_checkpoint, load_train_state
from dele.train_cli import main


@pytest.mark.slow
def test_command_line_on_synthetic_data(tmp_path, capsys):
    rc = main(
        [
            "--data",
            str(tmp_path / "data"),
            "--out",
            str(tmp_path / "ck"),
            "--synthetic",
            "--steps",
            "2",
            "--batch-size",
            "2",
            "--warmup",
            "1",
            "--no-progress",
            "--lambda-o",
            "0",
            "--ema-decay",
            "0.999",
        ]
    )
    assert rc == 0
    out = capsys.readouterr().out
    assert "trained 2 steps" in out and "L_o" in out
    ckpt = load_checkpoint(tmp_path / "ck")
    assert ckpt.config.lambda_o == 0.0 and ckpt.summary["train_config"]["ema_decay"] == 0.999
    assert main(["--data", str(tmp_path / "empty"), "--out", str(tmp_path / "ck2")]) == 2
    assert "no feature cache" in capsys.readouterr().err
    args = ["--data", str(tmp_path / "data"), "--out", str(tmp_path / "ck3"), "--steps", "1", "--batch-size", "2"]
    sets = ["--set", "hidden=64", "--set", "euler_steps=12", "--set", "noise_layers=1"]
    assert main([*args, "--warmup", "1", "--no-progress", *sets]) == 0
    wide = load_checkpoint(tmp_path / "ck3")
    assert (wide.config.hidden, wide.config.euler_steps, wide.config.noise_layers) == (64, 12, 1)
    assert any(name.startswith("noise_layers.0.") for name in wide.weights)
    assert main([*args, "--set", "width=3"]) == 2
    assert "no fields ['width']" in capsys.readouterr().err


def _synthetic_args(tmp_path, out="ck", steps="2"):
    return [
        "--data",
        str(tmp_path / "data"),
        "--out",
        str(tmp_path / out),
        "--synthetic",
        "--steps",
        steps,
        "--batch-size",
        "2",
        "--warmup",
        "1",
        "--no-progress",
        "--set",
        "hidden=64",
    ]


@pytest.mark.slow  # four training runs of the command line
def test_an_existing_checkpoint_is_refused_unless_resumed_or_overwritten(tmp_path, capsys):
    assert main(_synthetic_args(tmp_path)) == 0
    before = (tmp_path / "ck" / "model.safetensors").read_bytes()
    capsys.readouterr()
    assert main(_synthetic_args(tmp_path, steps="1")) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "already holds a checkpoint" in err[0] and "--overwrite" in err[0]
    assert (tmp_path / "ck" / "model.safetensors").read_bytes() == before, "left as it was"
    assert main([*_synthetic_args(tmp_path, steps="3"), "--resume"]) == 0
    assert load_train_state(tmp_path / "ck")[2]["step"] == 3
    assert main([*_synthetic_args(tmp_path, steps="1"), "--overwrite"]) == 0
    assert load_train_state(tmp_path / "ck")[2]["step"] == 1
    (tmp_path / "a_file").write_text("x")
    assert main(_synthetic_args(tmp_path, out="a_file")) == 2 and "is a file" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        main([*_synthetic_args(tmp_path), "--resume", "--overwrite"])
    assert info.value.code == 2


def test_ctrl_c_on_the_command_line_says_where_the_checkpoint_is(tmp_path, capsys, ctrl_c_at):
    ctrl_c_at(2)
    assert main(_synthetic_args(tmp_path, steps="5")) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"interrupted at step 2 of 5: checkpoint saved in {tmp_path / 'ck'} with its resume files "
        "(continue with --resume)"
    ]
    assert load_train_state(tmp_path / "ck")[2]["step"] == 2


def test_help_documents_the_exit_statuses(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    statuses = capsys.readouterr().out.split("exit status:")[1]
    assert info.value.code == 0 and all(f"\n  {s} " in statuses for s in ("0", "1", "2", "130"))
