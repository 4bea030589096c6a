"""Training: ``python -m dele.train --data DIR --out CKPT``.

``DIR`` holds a feature cache (``data.FeatureCache.save``: the frozen
encoders' features of every frame, the action chunk labels with their
padding mask, q_t, episode and task indices; see ``data`` for what the
LeRobot loader of the collect step must provide). Several folders
(``--data A B``) are trained on together (``data.concatenate_caches``). ``--synthetic`` first
writes a small synthetic cache there (smoke runs).

What a run does:

- normalisation statistics from the training frames (actions over unpadded
  steps with the gripper bits left out, q_t, vision features per channel);
  frames of failed episodes are left out unless ``--all-episodes``;
- the flow-matching loss ``L = L_a + lambda L_o`` (``flow.flow_matching_loss``);
- AdamW (weight decay on matrices only), linear warm-up then cosine decay
  (``TrainConfig``), global gradient-norm clipping, EMA weights (the
  checkpoint's deployed weights);
- a checkpoint every ``save_every`` steps and at the end (``checkpoint``),
  with the resume files; ``--resume`` continues from ``CKPT`` to ``--steps``
  and gives the same weights as an uninterrupted run (the batch order and the
  tau / epsilon draws are functions of the seed and the step);
- Ctrl-C lets the step in flight finish, saves the checkpoint with its resume
  files and stops (a second Ctrl-C stops at once, saving nothing);
- an ``--out`` that already holds a checkpoint is refused unless ``--resume``
  continues it or ``--overwrite`` replaces it;
- a progress bar with both losses, and ``CKPT/loss.png``, the loss curve.

On the CPU torch runs one thread unless ``--threads`` says otherwise (beside
a MuJoCo loop, more threads contend with it; ``benchmarks/bench_policy.py``
measures the step time). ``--device cuda`` trains the same code on a GPU.

The command line and its exit statuses: :mod:`dele.train_cli`.
"""

from __future__ import annotations

import math
import signal
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from .checkpoint import (
    TRAIN_STATE_FILE,
    load_checkpoint,
    load_train_state,
    save_checkpoint,
)
from .config import DeleConfig, TrainConfig
from .data import ChunkDataset, FeatureCache, compute_stats
from .errors import CheckpointError
from .flow import flow_matching_loss
from .model import DeleModel
from .normalize import PolicyStats

LOSS_PLOT = "loss.png"
"""The loss curve written into the checkpoint folder."""


def lr_factor(step: int, tcfg: TrainConfig) -> float:
    """Learning-rate multiplier at ``step`` (0-based): warm-up then cosine (``TrainConfig``)."""
    if tcfg.warmup_steps and step < tcfg.warmup_steps:
        return (step + 1) / tcfg.warmup_steps
    span = max(tcfg.steps - tcfg.warmup_steps, 1)
    p = min(max(step - tcfg.warmup_steps, 0) / span, 1.0)
    r = tcfg.min_lr_ratio
    return r + (1.0 - r) * 0.5 * (1.0 + math.cos(math.pi * p))


def ema_decay(step: int, tcfg: TrainConfig) -> float:
    """``min(ema_decay, (1 + step) / (10 + step))``."""
    return min(tcfg.ema_decay, (1.0 + step) / (10.0 + step))


def batch_rows(step: int, batch_size: int, n: int, seed: int) -> np.ndarray:
    """Dataset rows of ``step``'s batch: consecutive slices of per-epoch permutations (seeded)."""
    pos = np.arange(step * batch_size, (step + 1) * batch_size)
    epochs, offsets = pos // n, pos % n
    rows = np.empty(batch_size, dtype=np.int64)
    for epoch in np.unique(epochs):
        perm = np.random.default_rng([seed, int(epoch)]).permutation(n)
        sel = epochs == epoch
        rows[sel] = perm[offsets[sel]]
    return rows


def collate(items: list[dict[str, torch.Tensor]], device: torch.device) -> dict[str, torch.Tensor]:
    return {k: torch.stack([it[k] for it in items]).to(device) for k in items[0]}


def _param_groups(model: DeleModel, weight_decay: float) -> list[dict[str, Any]]:
    decay, rest = [], []
    for name, p in model.named_parameters():
        (decay if p.ndim >= 2 and not name.endswith("_pos") else rest).append(p)
    return [{"params": decay, "weight_decay": weight_decay}, {"params": rest, "weight_decay": 0.0}]


def plot_losses(history: list[dict[str, float]], path: Path) -> Path:
    """Write the loss curve (L, L_a, L_o against step, log scale) as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5), dpi=100)
    steps = [h["step"] for h in history]
    for key, label in (("loss", "L"), ("loss_a", "L_a"), ("loss_o", "L_o")):
        ax.plot(steps, [h[key] for h in history], label=label)
    ax.set_yscale("log")
    ax.set_xlabel("step")
    ax.set_ylabel("loss")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


@dataclass
class TrainResult:
    """What ``train`` did.

    Attributes:
        out: the checkpoint folder.
        steps: total optimiser steps (including those before a resume).
        history: loss points ``{"step", "loss", "loss_a", "loss_o", "lr"}``.
        seconds: wall time of this call's steps.
        step_seconds: median wall time of one step in this call.
        interrupted: Ctrl-C stopped it after ``steps`` (the checkpoint is saved, resumable).
    """

    out: Path
    steps: int
    history: list[dict[str, float]] = field(default_factory=list)
    seconds: float = 0.0
    step_seconds: float = 0.0
    interrupted: bool = False


@contextmanager
def _ctrl_c_after_the_step() -> Iterator[dict[str, bool]]:
    """While training: Ctrl-C sets ``flag["stop"]`` instead of raising, so the step in
    flight completes and model, optimizer and EMA are saved consistent; a second
    Ctrl-C raises at once. Where Ctrl-C does not raise (SIGINT ignored, another
    handler, not the main thread) nothing changes."""
    flag = {"stop": False}

    def handler(signum: int, frame: Any) -> None:
        if flag["stop"]:
            raise KeyboardInterrupt
        flag["stop"] = True

    try:
        installed = signal.getsignal(signal.SIGINT) is signal.default_int_handler
        if installed:
            signal.signal(signal.SIGINT, handler)
    except ValueError:  # not the main thread
        installed = False
    try:
        yield flag
    finally:
        if installed:
            signal.signal(signal.SIGINT, signal.default_int_handler)


def train(
    cache: FeatureCache,
    out: str | Path,
    cfg: DeleConfig | None = None,
    tcfg: TrainConfig | None = None,
    device: str = "cpu",
    resume: bool = False,
    success_only: bool = True,
    progress: bool = True,
    data_source: str = "",
    stop_after: int | None = None,
) -> TrainResult:
    """Train a ``DeleModel`` on a feature cache and write the checkpoint ``out``.

    Args:
        cache: the training data.
        out: checkpoint folder (created).
        cfg, tcfg: model and training configs (defaults: ``DeleConfig()``,
            ``TrainConfig()``); with ``resume`` the model config must equal the
            checkpoint's.
        device: ``"cpu"`` or ``"cuda"``.
        resume: continue from the resume files in ``out``.
        success_only: train on frames of successful episodes only.
        progress: show the progress bar.
        stop_after: end this call after that many total steps (checkpoint
            written, resumable); the schedule still runs to ``tcfg.steps``.

    Raises:
        DatasetError: the cache does not fit the config.
        CheckpointError: ``resume`` without a resumable checkpoint, or with another model config.
    """
    out = Path(out)
    cfg = cfg or DeleConfig()
    tcfg = tcfg or TrainConfig()
    dev = torch.device(device)
    if dev.type == "cpu":
        torch.set_num_threads(tcfg.threads)
    torch.manual_seed(tcfg.seed)
    model = DeleModel(cfg)
    history: list[dict[str, float]] = []
    start = 0
    if resume:
        ckpt = load_checkpoint(out)
        if ckpt.config != cfg:
            raise CheckpointError(out, "resume: the checkpoint's model config differs from the requested one")
        raw, opt_state, state = load_train_state(out)
        model.load_state_dict(raw, strict=True)
        stats: PolicyStats = ckpt.stats
        ema = {k: v.clone().to(dev) for k, v in ckpt.weights.items()}
        start, history = int(state["step"]), list(state.get("history", []))
    else:
        rows = np.flatnonzero(cache.success) if success_only else np.arange(len(cache))
        cache.validate(cfg)
        stats = compute_stats(cache, cfg, frames=rows if rows.size else None)
        ema = None
    dataset = ChunkDataset(cache, stats, cfg, success_only=success_only)
    model.to(dev).train()
    if ema is None:
        ema = {k: v.detach().clone() for k, v in model.state_dict().items()}
    optimizer = torch.optim.AdamW(_param_groups(model, tcfg.weight_decay), lr=tcfg.lr, betas=tcfg.betas)
    if resume:
        optimizer.load_state_dict(opt_state)
    generator = torch.Generator()
    summary_base = {"train_config": tcfg.to_dict(), "frames": len(dataset), "data": data_source, "device": str(dev)}

    def save(step: int) -> None:
        save_checkpoint(
            out,
            model,
            stats,
            weights=ema,
            train_weights=model.state_dict(),
            optimizer_state=optimizer.state_dict(),
            train_state={"step": step, "history": history},
            summary={**summary_base, "step": step, "last": history[-1] if history else {}},
        )
        if history:
            plot_losses(history, out / LOSS_PLOT)

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=tcfg.steps, initial=start, desc="train", unit="step", file=sys.stderr, dynamic_ncols=True)
    times: list[float] = []
    t_run = time.perf_counter()
    end = tcfg.steps if stop_after is None else min(tcfg.steps, max(int(stop_after), start))
    interrupted = False
    with _ctrl_c_after_the_step() as ctrl_c:
        for step in range(start, end):
            t0 = time.perf_counter()
            rows = batch_rows(step, tcfg.batch_size, len(dataset), tcfg.seed)
            batch = collate([dataset[int(i)] for i in rows], dev)
            generator.manual_seed(tcfg.seed * 1_000_003 + step)
            lr = tcfg.lr * lr_factor(step, tcfg)
            for group in optimizer.param_groups:
                group["lr"] = lr
            loss, logs = flow_matching_loss(model, batch, generator=generator)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            if tcfg.grad_clip > 0:
                logs["grad_norm"] = float(torch.nn.utils.clip_grad_norm_(model.parameters(), tcfg.grad_clip))
            optimizer.step()
            with torch.no_grad():
                d = ema_decay(step, tcfg)
                for k, v in model.state_dict().items():
                    ema[k].lerp_(v, 1.0 - d)
            times.append(time.perf_counter() - t0)
            done = step + 1
            if done % tcfg.log_every == 0 or done == end or step == start:
                history.append(
                    {"step": done, "loss": logs["loss"], "loss_a": logs["loss_a"], "loss_o": logs["loss_o"], "lr": lr}
                )
            if bar is not None:
                bar.update(1)
                bar.set_postfix(L_a=f"{logs['loss_a']:.4f}", L_o=f"{logs['loss_o']:.4f}", lr=f"{lr:.1e}")
            if tcfg.save_every and done % tcfg.save_every == 0 and done < end:
                save(done)
            if ctrl_c["stop"] and done < end:
                interrupted, end = True, done
                if history[-1]["step"] != done:
                    history.append(
                        {
                            "step": done,
                            "loss": logs["loss"],
                            "loss_a": logs["loss_a"],
                            "loss_o": logs["loss_o"],
                            "lr": lr,
                        }
                    )
                break
        if bar is not None:
            bar.close()
        seconds = time.perf_counter() - t_run
        if start < end or not (out / TRAIN_STATE_FILE).is_file():
            save(end)  # still under the handler: a Ctrl-C now does not tear the checkpoint
    return TrainResult(out, end, history, seconds, float(np.median(times)) if times else 0.0, interrupted)


if __name__ == "__main__":
    from .train_cli import main

    sys.exit(main())
