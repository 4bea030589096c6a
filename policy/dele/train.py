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

Exit statuses: :data:`EXIT_STATUSES` (``--help`` prints them).
"""

from __future__ import annotations

import argparse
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
    CONFIG_FILE,
    OPTIMIZER_FILE,
    TRAIN_STATE_FILE,
    TRAIN_WEIGHTS_FILE,
    WEIGHTS_FILE,
    load_checkpoint,
    load_train_state,
    save_checkpoint,
)
from .config import CONFIGS, DeleConfig, TrainConfig, add_overrides_argument, named_config, parse_overrides
from .data import ChunkDataset, FeatureCache, compute_stats, concatenate_caches
from .errors import CheckpointError, DelePolicyError
from .flow import flow_matching_loss
from .model import DeleModel
from .normalize import PolicyStats
from .synthetic import synthetic_cache

EXIT_STATUSES = """exit status:
  0    trained to --steps
  1    an error while training (with its traceback)
  2    a usage error: a bad option, data or checkpoint, an --out that holds a
       checkpoint without --resume or --overwrite; nothing trained
  130  interrupted (Ctrl-C): the checkpoint was saved with its resume files first"""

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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m dele.train",
        description=__doc__.split("\n\n")[0],
        epilog=EXIT_STATUSES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--data",
        required=True,
        type=Path,
        nargs="+",
        help="folder(s) with a feature cache (features.safetensors); several are trained on together",
    )
    parser.add_argument("--out", required=True, type=Path, help="checkpoint folder to write")
    parser.add_argument("--config", default="small", choices=sorted(CONFIGS), help="named model config")
    add_overrides_argument(parser, "--set hidden=192 --set euler_steps=12")
    parser.add_argument("--steps", type=int, default=TrainConfig.steps)
    parser.add_argument("--batch-size", type=int, default=TrainConfig.batch_size)
    parser.add_argument("--lr", type=float, default=TrainConfig.lr)
    parser.add_argument("--warmup", type=int, default=TrainConfig.warmup_steps)
    parser.add_argument("--lambda-o", type=float, default=None, help="weight of L_o (default: the config's)")
    parser.add_argument("--seed", type=int, default=TrainConfig.seed)
    parser.add_argument("--ema-decay", type=float, default=TrainConfig.ema_decay, help="EMA decay (deployed weights)")
    parser.add_argument("--save-every", type=int, default=TrainConfig.save_every)
    parser.add_argument("--device", default="cpu", choices=("cpu", "cuda"))
    parser.add_argument("--threads", type=int, default=TrainConfig.threads, help="torch threads on the CPU")
    existing = parser.add_mutually_exclusive_group()
    existing.add_argument("--resume", action="store_true", help="continue from the checkpoint in --out")
    existing.add_argument(
        "--overwrite", action="store_true", help="replace the checkpoint in --out (without it, one there is refused)"
    )
    parser.add_argument("--all-episodes", action="store_true", help="train on failed episodes too")
    parser.add_argument("--synthetic", action="store_true", help="write a small synthetic cache to --data first")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    try:
        return _run(args)
    except KeyboardInterrupt:  # before the first step or at a second Ctrl-C
        print("interrupted; no checkpoint written by this run", file=sys.stderr)
        return 130


CHECKPOINT_FILES = (CONFIG_FILE, WEIGHTS_FILE, TRAIN_WEIGHTS_FILE, OPTIMIZER_FILE, TRAIN_STATE_FILE)
"""A folder holding any of these holds a checkpoint (or part of one)."""


def out_problem(out: Path, resume: bool, overwrite: bool) -> str | None:
    """Why training cannot write ``out``, or None: a file, or a checkpoint that
    neither ``resume`` continues nor ``overwrite`` replaces."""
    if out.exists() and not out.is_dir():
        return f"--out {out} is a file; a checkpoint is a folder"
    held = [name for name in CHECKPOINT_FILES if (out / name).exists()]
    if held and not (resume or overwrite):
        return (
            f"--out {out} already holds a checkpoint ({', '.join(held)}): --resume continues it, "
            "--overwrite replaces it"
        )
    return None


def _run(args: argparse.Namespace) -> int:
    try:
        overrides = parse_overrides(args.set)
        if args.lambda_o is not None:
            overrides["lambda_o"] = args.lambda_o
        cfg = named_config(args.config, **overrides)
        tcfg = TrainConfig(
            steps=args.steps,
            batch_size=args.batch_size,
            lr=args.lr,
            warmup_steps=args.warmup,
            seed=args.seed,
            ema_decay=args.ema_decay,
            save_every=args.save_every,
            threads=args.threads,
        )
        if args.device == "cuda" and not torch.cuda.is_available():
            raise DelePolicyError("--device cuda: torch sees no CUDA device")
        problem = out_problem(args.out, args.resume, args.overwrite)
        if problem:
            raise DelePolicyError(problem)
        if args.synthetic:
            for folder in args.data:
                synthetic_cache(cfg, episodes=4, frames=64, seed=args.seed).save(folder)
        cache = concatenate_caches([FeatureCache.load(folder) for folder in args.data])
        result = train(
            cache,
            args.out,
            cfg,
            tcfg,
            device=args.device,
            resume=args.resume,
            success_only=not args.all_episodes,
            progress=not args.no_progress,
            data_source=" ".join(str(folder) for folder in args.data),
        )
    except DelePolicyError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if result.interrupted:
        print(
            f"interrupted at step {result.steps} of {tcfg.steps}: checkpoint saved in {result.out} with its "
            "resume files (continue with --resume)",
            file=sys.stderr,
        )
        return 130
    last = result.history[-1] if result.history else {}
    print(
        f"trained {result.steps} steps ({result.seconds:.1f} s here, median {result.step_seconds:.3f} s/step); "
        f"L_a {last.get('loss_a', float('nan')):.4f} L_o {last.get('loss_o', float('nan')):.4f}; "
        f"checkpoint {result.out}, loss curve {result.out / LOSS_PLOT}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
