"""Tests of dele.train: schedule, batch order, a short run, resume, the command line."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from dele.checkpoint import load_checkpoint, load_train_state
from dele.config import TrainConfig
from dele.errors import CheckpointError
from dele.synthetic import synthetic_cache
from dele.train import LOSS_PLOT, batch_rows, lr_factor, train
from policy_helpers import tiny_config


def test_warmup_then_cosine():
    t = TrainConfig(steps=110, warmup_steps=10, min_lr_ratio=0.1)
    assert lr_factor(0, t) == pytest.approx(0.1) and lr_factor(9, t) == pytest.approx(1.0)
    assert lr_factor(10, t) == pytest.approx(1.0)
    assert lr_factor(60, t) == pytest.approx(0.1 + 0.9 * 0.5 * (1 + math.cos(math.pi * 0.5)))
    assert lr_factor(110, t) == pytest.approx(0.1)
    values = [lr_factor(s, t) for s in range(10, 111)]
    assert all(a >= b for a, b in zip(values, values[1:], strict=False))


def test_batch_rows_cover_each_epoch_and_repeat():
    rows = np.concatenate([batch_rows(s, 4, 10, seed=3) for s in range(5)])  # 20 = two epochs
    assert sorted(rows[:10]) == list(range(10)) and sorted(rows[10:]) == list(range(10))
    assert np.array_equal(batch_rows(2, 4, 10, seed=3), batch_rows(2, 4, 10, seed=3))
    assert not np.array_equal(batch_rows(0, 4, 10, seed=3), batch_rows(0, 4, 10, seed=4))


@pytest.fixture(scope="module")
def small():
    cfg = tiny_config()
    return cfg, synthetic_cache(cfg, episodes=2, frames=16, failed=(1,))


def test_short_run_writes_checkpoint_and_curve(small, tmp_path):
    cfg, cache = small
    tcfg = TrainConfig(steps=6, batch_size=4, warmup_steps=2, log_every=2, save_every=0)
    result = train(cache, tmp_path / "ck", cfg, tcfg, progress=False)
    assert result.steps == 6 and [h["step"] for h in result.history] == [1, 2, 4, 6]
    assert all(np.isfinite(h["loss_a"]) and np.isfinite(h["loss_o"]) for h in result.history)
    ckpt = load_checkpoint(tmp_path / "ck")
    assert ckpt.config == cfg and ckpt.summary["frames"] == 16  # the failed episode is left out
    assert (tmp_path / "ck" / LOSS_PLOT).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    raw, _, state = load_train_state(tmp_path / "ck")
    assert state["step"] == 6
    assert any(not torch.equal(raw[k], ckpt.weights[k]) for k in raw)  # deployed = EMA, not the raw weights


def test_resume_equals_an_uninterrupted_run(small, tmp_path):
    cfg, cache = small
    tcfg = TrainConfig(steps=6, batch_size=4, warmup_steps=2, save_every=0)
    full = train(cache, tmp_path / "full", cfg, tcfg, progress=False)
    cut = train(cache, tmp_path / "cut", cfg, tcfg, progress=False, stop_after=3)
    assert cut.steps == 3 and load_train_state(tmp_path / "cut")[2]["step"] == 3
    resumed = train(cache, tmp_path / "cut", cfg, tcfg, resume=True, progress=False)
    assert resumed.steps == 6 and [h["step"] for h in resumed.history] == [1, 3, 4, 6]
    a, b = load_checkpoint(tmp_path / "full").weights, load_checkpoint(tmp_path / "cut").weights
    assert all(torch.equal(a[k], b[k]) for k in a)  # EMA weights bit-identical
    ra, rb = load_train_state(tmp_path / "full")[0], load_train_state(tmp_path / "cut")[0]
    assert all(torch.equal(ra[k], rb[k]) for k in ra)
    assert full.history[-1]["loss"] == resumed.history[-1]["loss"]
    with pytest.raises(CheckpointError, match="config differs"):
        train(cache, tmp_path / "cut", tiny_config(lambda_o=0.0), tcfg, resume=True, progress=False)
    with pytest.raises(CheckpointError, match="no such checkpoint"):
        train(cache, tmp_path / "none", cfg, tcfg, resume=True, progress=False)


def test_ctrl_c_finishes_the_step_saves_a_resumable_checkpoint_and_stops(small, tmp_path, ctrl_c_at):
    import signal

    cfg, cache = small
    tcfg = TrainConfig(steps=6, batch_size=4, warmup_steps=2, save_every=0)
    full = train(cache, tmp_path / "full", cfg, tcfg, progress=False)
    ctrl_c_at(3)
    cut = train(cache, tmp_path / "cut", cfg, tcfg, progress=False)
    assert cut.interrupted and cut.steps == 3 and load_train_state(tmp_path / "cut")[2]["step"] == 3
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler, "the handler is put back"
    resumed = train(cache, tmp_path / "cut", cfg, tcfg, resume=True, progress=False)
    assert not resumed.interrupted and resumed.steps == 6
    a, b = load_checkpoint(tmp_path / "full").weights, load_checkpoint(tmp_path / "cut").weights
    assert all(torch.equal(a[k], b[k]) for k in a), "what was saved at Ctrl-C resumes to the same weights"
    assert full.history[-1]["loss"] == resumed.history[-1]["loss"]


def test_a_second_ctrl_c_stops_at_once(small, tmp_path, ctrl_c_at):
    cfg, cache = small
    ctrl_c_at(2, times=2)
    with pytest.raises(KeyboardInterrupt):
        train(cache, tmp_path / "ck", cfg, TrainConfig(steps=6, batch_size=4, save_every=0), progress=False)
