"""Demonstrations: ``python -m dele.collect --task door --episodes N --out DIR``.

The command line of :func:`~dele.collect.collection.collect` (see the package
docstring, :mod:`dele.collect`); exit status 2 on a ``DatasetError`` (evaluation
seeds, a used folder, an unknown task), with the reason on stderr.
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from dele_wbc.eval import usable_cores

from ..errors import DatasetError
from .collection import collect
from .config import DEFAULT_START_SEED, HORIZON, TASKS
from .dagger import Dagger
from .perturb import Perturbation
from .rehearse import MissRehearsal

__all__ = ["main"]


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m dele.collect", description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="door", choices=sorted(TASKS))
    parser.add_argument("--episodes", type=int, required=True, help="number of demonstrations (trials)")
    parser.add_argument(
        "--out", type=Path, required=True, help="the dataset folder (new or empty; with --resume, the stopped one)"
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        help="local worker processes (default: the usable cores, at most one per episode; 1 runs here)",
    )
    parser.add_argument(
        "--seed",
        type=int,
        default=DEFAULT_START_SEED,
        help=f"seed of trial 0; trial i uses seed + i (default {DEFAULT_START_SEED})",
    )
    parser.add_argument("--image-size", type=int, default=96, help="side of the square views [px] (default 96)")
    parser.add_argument("--n-exec", type=int, default=None, help="action steps per chunk (default: the task's)")
    parser.add_argument("--max-chunks", type=int, default=None, help="end each trial after this many chunks")
    parser.add_argument("--backend", default="mink", choices=("mink", "placo"))
    parser.add_argument("--horizon", type=int, default=HORIZON, help=f"H of the label chunks (default {HORIZON})")
    parser.add_argument(
        "--perturb",
        type=float,
        default=0.0,
        metavar="P",
        help="DART-style: drift each chunk with probability P, labels stay the expert's clean targets (default 0)",
    )
    parser.add_argument("--perturb-offset", type=float, default=Perturbation.max_offset, help="largest drift [m]")
    parser.add_argument("--perturb-angle", type=float, default=Perturbation.max_angle, help="largest drift [rad]")
    parser.add_argument(
        "--miss",
        type=float,
        default=0.0,
        metavar="P",
        help="recovery demonstrations: miss the first grasp on purpose with probability P per trial (default 0)",
    )
    parser.add_argument(
        "--dagger",
        default=None,
        metavar="CKPT",
        help="DAgger: this DELE checkpoint drives some chunks, the expert labels every state (default: none)",
    )
    parser.add_argument(
        "--dagger-beta",
        type=float,
        default=Dagger.expert_probability,
        help=f"DAgger: chance that a chunk is the expert's (default {Dagger.expert_probability})",
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue the collection that stopped early in --out (the same arguments): the trials it did not "
        "reach run and are appended",
    )
    parser.add_argument("--allow-eval-seeds", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    # a kill (SIGTERM) closes the collection as Ctrl-C does: the episodes so far stay a dataset
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        perturbation = None
        if args.perturb != 0.0:  # a negative or NaN P reaches Perturbation's range check
            perturbation = Perturbation(args.perturb, args.perturb_offset, args.perturb_angle)
        rehearsal = MissRehearsal(args.miss) if args.miss != 0.0 else None
        dagger = Dagger(args.dagger, args.dagger_beta) if args.dagger is not None else None
        result = collect(
            args.task,
            args.episodes,
            args.out,
            workers=args.workers if args.workers is not None else max(1, min(usable_cores(), args.episodes)),
            start_seed=args.seed,
            image_size=args.image_size,
            n_exec=args.n_exec,
            max_chunks=args.max_chunks,
            backend=args.backend,
            horizon=args.horizon,
            allow_eval_seeds=args.allow_eval_seeds,
            perturbation=perturbation,
            rehearsal=rehearsal,
            dagger=dagger,
            resume=args.resume,
        )
    except DatasetError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    finally:
        signal.signal(signal.SIGTERM, previous)
    print(result.summary())
    return 0
