"""What the run scripts share around an evaluation: the exit statuses, argument
types that reject bad values before any work, output paths checked before the
trials, and outputs written where they can be after them.

Fail before the long work: :func:`writable_problem` and :func:`check_checkpoint`
run before the first trial, and a problem is a usage error (status 2). Lose
nothing after it: :func:`write_record`, :func:`move_videos` and :func:`rerun_writer`
put what cannot go where asked somewhere that works and say where (status 1).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

from dele_wbc.eval import TrialOutcome, usable_cores
from dele_wbc.eval.rerun_log import write_rrd

EXIT_STATUSES = """exit status:
  0    the evaluation ran, whatever its success rate (or --help)
  1    an error while it ran, a record that could not be written where asked
       (it is written elsewhere and the message says where), or a success
       rate below --fail-under
  2    a usage error: a bad option, an unwritable --json, --video or --rerun
       path, --rerun without rerun-sdk, a --checkpoint that does not load;
       nothing has run
  130  interrupted (Ctrl-C): the finished trials' record is written first"""


def positive_int(text: str) -> int:
    """argparse type: an int >= 1."""
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive int, got {value}")
    return value


def seed_int(text: str) -> int:
    """argparse type: an int >= 0 (gymnasium's seeds are non-negative)."""
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"a seed is a non-negative int, got {value}")
    return value


def rate(text: str) -> float:
    """argparse type: a success rate, a fraction in [0, 1]."""
    value = float(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"a success rate is a fraction in [0, 1], got {text}")
    return value


for _type, _name in ((positive_int, "positive int"), (seed_int, "seed"), (rate, "rate")):
    _type.__name__ = _name  # argparse names the type in "invalid <name> value"
del _type, _name


def default_workers(trials: int) -> int:
    """The machine's usable cores (this process's CPU affinity), at most one per trial."""
    return max(1, min(usable_cores(), trials))


def writable_problem(path: Path, option: str) -> str | None:
    """Why ``path`` cannot be written, or None: its folder is created and a file made in it
    (and removed), so what is checked is what writing will need."""
    if path.is_dir():
        return f"{option} {path} is a directory; give a file name"
    blocker = next((p for p in path.parents if p.exists()), None)
    if blocker is not None and not blocker.is_dir():
        return f"{option} {path} cannot be written: {blocker} is a file, not a folder"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.exists():
            with open(path, "ab"):
                pass
        else:
            with tempfile.NamedTemporaryFile(dir=path.parent, prefix=f".{path.name}."):
                pass
    except OSError as exc:
        return f"{option} {path} cannot be written ({exc.strerror or exc})"
    return None


def check_checkpoint(checkpoint: Path | None) -> str | None:
    """Why the DELE checkpoint (None: the committed one) does not load, or None.

    Checked in this process before any worker starts: a missing, empty or
    truncated checkpoint, or one with an unknown config field, is one line.
    """
    from dele.checkpoint import load_checkpoint
    from dele.errors import DelePolicyError
    from dele.runner import DEFAULT_CHECKPOINT

    try:
        load_checkpoint(DEFAULT_CHECKPOINT if checkpoint is None else checkpoint)
    except DelePolicyError as exc:
        return f"--checkpoint: {exc}"
    return None


def write_record(record: dict, path: Path) -> tuple[Path, str | None]:
    """Write ``record`` as JSON to ``path``; where that fails, to a temporary file.

    Returns the file written and, after a fallback, why ``path`` was not.
    """
    text = json.dumps(record, indent=2) + "\n"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        return path, None
    except OSError as exc:
        fd, fallback = tempfile.mkstemp(prefix=f"{path.stem}_", suffix=".json")
        with os.fdopen(fd, "w") as f:
            f.write(text)
        return Path(fallback), f"{path} cannot be written ({exc.strerror or exc})"


def move_videos(video_dir: Path, video: Path, trials: int) -> int:
    """Move trial i's ``eval_episode_{i}.mp4`` to ``video`` (i > 0: ``<stem>_<i>``); the number not moved.

    What cannot be moved stays in ``video_dir``, and one line on stderr says where.
    """
    failed = []
    for i in range(trials):
        src = video_dir / f"eval_episode_{i}.mp4"
        if not src.exists():
            continue
        dst = video if i == 0 else video.with_name(f"{video.stem}_{i}{video.suffix}")
        try:
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.move(str(src), dst)
            print(f"wrote {dst}")
        except OSError as exc:
            failed.append((dst, exc))
    if failed:
        dst, exc = failed[0]
        print(
            f"error: {len(failed)} video(s) could not be written ({dst}: {exc.strerror or exc}); "
            f"they are in {video_dir}",
            file=sys.stderr,
        )
    else:
        shutil.rmtree(video_dir, ignore_errors=True)
    return len(failed)


def is_policy_error(exc: BaseException) -> bool:
    """A ``dele.errors.DelePolicyError`` (the policy package is imported only when it is used)."""
    errors = sys.modules.get("dele.errors")
    return errors is not None and isinstance(exc, errors.DelePolicyError)


def failed(exc: BaseException) -> int:
    """Say ``exc`` in one line on stderr; exit status 1."""
    print(f"error: {type(exc).__name__}: {exc}", file=sys.stderr)
    return 1


def trial_path(path: Path, episode_ix: int) -> Path:
    """Trial i's output: ``path`` for trial 0, ``<stem>_<i><suffix>`` beside it for i > 0."""
    return path if episode_ix == 0 else path.with_name(f"{path.stem}_{episode_ix}{path.suffix}")


def rerun_writer(rrd: Path, args) -> Callable[[TrialOutcome], None]:
    """An ``on_trial`` callback that writes each trial's Rerun recording (its ``recorded``,
    a :class:`~dele_wbc.eval.rerun_log.RerunLog`) to :func:`trial_path` ``(rrd, i)`` as it
    finishes, and drops it from the outcome. One that cannot be written there goes to a
    temporary file, a line on stderr says where, and ``args.problems`` counts it."""

    def on_trial(outcome: TrialOutcome) -> None:
        log, outcome.recorded = outcome.recorded, None
        if log is None:
            return
        dst = trial_path(rrd, log.episode_ix)
        try:
            write_rrd(dst, log)
        except OSError as exc:
            fd, fallback = tempfile.mkstemp(prefix=f"{dst.stem}_", suffix=dst.suffix)
            with os.fdopen(fd, "wb") as f:
                f.write(log.rrd)
            print(
                f"error: --rerun {dst} cannot be written ({exc.strerror or exc}); it is in {fallback}", file=sys.stderr
            )
            args.problems += 1

    return on_trial
