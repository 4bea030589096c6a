"""The command line of training: ``python -m dele.train --data DIR [DIR ...] --out CKPT``.

What a run does is :mod:`dele.train`'s docstring; this module turns the options into a
``DeleConfig`` and a ``TrainConfig``, refuses an ``--out`` it must not write (a file,
or a checkpoint that neither ``--resume`` continues nor ``--overwrite`` replaces),
runs :func:`dele.train.train` and reports how it ended. Exit statuses:
:data:`EXIT_STATUSES` (``--help`` prints them).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

from . import train as training
from .checkpoint import CONFIG_FILE, OPTIMIZER_FILE, TRAIN_STATE_FILE, TRAIN_WEIGHTS_FILE, WEIGHTS_FILE
from .config import CONFIGS, TrainConfig, add_overrides_argument, named_config, parse_overrides
from .data import FeatureCache, concatenate_caches
from .errors import DelePolicyError
from .synthetic import synthetic_cache

EXIT_STATUSES = """exit status:
  0    trained to --steps
  1    an error while training (with its traceback)
  2    a usage error: a bad option, data or checkpoint, an --out that holds a
       checkpoint without --resume or --overwrite; nothing trained
  130  interrupted (Ctrl-C): the checkpoint was saved with its resume files first"""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m dele.train",
        description=training.__doc__.split("\n\n")[0],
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
        result = training.train(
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
        f"checkpoint {result.out}, loss curve {result.out / training.LOSS_PLOT}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
