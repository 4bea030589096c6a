"""The runner: one seam, three executors, and :func:`evaluate` on top.

:func:`run_rollouts` runs the trials of a :class:`~.spec.RolloutSpec`

- serially in this process (``workers=1``, the default; nothing needs pickling),
- on ``workers=N`` local processes (:mod:`.pool`), or
- as Ray tasks (``ray=True``, ``"auto"`` or an address; :mod:`.cluster`),

each trial through the same :class:`~.worker.Worker`. Trial i runs on seed
``start_seed + i`` whatever the executor and the number of workers; outcomes
arrive in the order trials finish (the progress bar and ``on_trial`` see them
then, and videos are written then) and are returned merged in seed order. So
the record of an evaluation is the same however it was run, apart from
wall-clock timings (:func:`~.report.without_timings`).

Faults stay local: a policy that raises ends its trial (``policy_error``), a
worker process that dies ends its trial (``worker_died``), and the other trials
go on. A fault of the stack (the environment, an observer) stops the run and is
raised here with the worker's traceback.

Ctrl-C stops every worker and raises :class:`~dele_wbc.errors.RolloutInterrupted`
(a ``KeyboardInterrupt``) holding the outcomes of the trials that had finished,
in seed order; :func:`evaluate` adds their :class:`~.records.EvalResult`, so a
caller can report and write what ran.

Collection of demonstrations uses the same seam: an observer (a
:class:`~.protocol.TrialObserver` built in each worker from a
:class:`~.spec.Factory`) sees every trial where it runs and writes its episode
into the trial's own directory under ``record_dir``; ``on_trial`` sees each
finished trial's outcome (with what the observer returned) in this process.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import replace
from types import MappingProxyType
from typing import Any

import numpy as np

from ..errors import ConfigError, RolloutError, RolloutInterrupted
from .cluster import PROBE_TIMEOUT_S, check_ray_arg, run_on_ray
from .pool import run_pool
from .progress import ProgressBar
from .records import LATENCY_KEYS, EvalResult
from .spec import Factory, RolloutSpec, check_picklable
from .video import require_ffmpeg, video_path
from .worker import TrialOutcome, Worker

__all__ = ["check_workers", "evaluate", "run_rollouts"]


def check_workers(workers: Any) -> int:
    """``workers`` as a positive int.

    Raises:
        ConfigError: 0, negative, or not an int (a bool, a float, a string).
    """
    if isinstance(workers, bool) or not hasattr(workers, "__index__") or int(workers) < 1:
        raise ConfigError(f"workers must be a positive int (1 runs serially), got {workers!r}")
    return int(workers)


def run_rollouts(
    spec: RolloutSpec,
    *,
    workers: int = 1,
    ray: bool | str | None = None,
    progress: ProgressBar | None = None,
    on_trial: Callable[[TrialOutcome], None] | None = None,
    video_dir: str | os.PathLike | None = None,
    ray_timeout_s: float = PROBE_TIMEOUT_S,
) -> list[TrialOutcome]:
    """Run every trial of ``spec``; the outcomes in seed order.

    Args:
        workers: 1 runs the trials in this process; N > 1 on N local worker
            processes (at most one per trial).
        ray: None/False: not on Ray; True: this process's Ray instance, or a local
            one started (and shut down) here; ``"auto"`` or ``"host:port"``: join
            that cluster. Not together with ``workers`` > 1.
        progress: a progress bar fed with every worker's trials.
        on_trial: called here with each finished trial's outcome (any order).
        video_dir: write each trial's video there as it finishes
            (``eval_episode_{i}.mp4``), and set the record's ``video_path``.
        ray_timeout_s: bound on each step of probing a cluster address.

    Raises:
        ConfigError: bad ``workers``/``ray``, a spec that cannot be sent to workers,
            a Ray address that does not answer.
        ImportError: ``ray`` asked for and not installed.
        RolloutInterrupted: Ctrl-C; every worker stopped, the finished outcomes attached.
    """
    workers = check_workers(workers)
    ray_arg = check_ray_arg(ray)
    if ray_arg is not None and workers != 1:
        raise ConfigError(f"choose workers={workers} or ray={ray!r}, not both (Ray places tasks on its own CPUs)")
    outcomes: dict[int, TrialOutcome] = {}

    def finished(outcome: TrialOutcome) -> None:
        if video_dir is not None and outcome.video is not None:
            path = video_path(video_dir, outcome.record.episode_ix)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(outcome.video)
            outcome.video = None  # written; do not keep every trial's video in memory
            outcome.record = replace(outcome.record, video_path=str(path))
        outcomes[outcome.record.episode_ix] = outcome
        if progress is not None:
            progress.trial_done(outcome.record)
        if on_trial is not None:
            on_trial(outcome)

    on_chunk = progress.chunk if progress is not None else None
    indices = list(range(spec.n_trials))
    try:
        if ray_arg is not None:
            run_on_ray(spec, check_picklable(spec), indices, ray_arg, finished, ray_timeout_s)
        elif workers > 1:
            run_pool(spec, check_picklable(spec), indices, min(workers, len(indices)), finished, on_chunk)
        else:
            worker = Worker(spec)
            try:
                for ix in indices:
                    finished(worker.run(ix, on_chunk=on_chunk))
            finally:
                worker.close()
    except KeyboardInterrupt as exc:
        if isinstance(exc, RolloutInterrupted):
            raise
        finished_in_order = [outcomes[ix] for ix in indices if ix in outcomes]
        raise RolloutInterrupted(finished_in_order, len(indices)).with_traceback(exc.__traceback__) from None
    finally:
        if progress is not None:
            progress.close()
    return [outcomes[ix] for ix in indices]


def _policy_label(policy: Any) -> str:
    """The policy's ``name``; of a Factory, its target's (resolving it here fails fast on a bad path)."""
    if isinstance(policy, Factory):
        target = policy.resolve()
        name = getattr(target, "name", None)
        return name if isinstance(name, str) else policy.label.rpartition(":")[2]
    return str(getattr(policy, "name", type(policy).__name__))


def evaluate(
    policy: Any,
    env: Any,
    n_trials: int = 20,
    start_seed: int = 0,
    task: str | None = None,
    video_dir: str | os.PathLike | None = None,
    progress: bool = True,
    max_chunks: int | None = None,
    video_fps: float | None = None,
    *,
    workers: int = 1,
    ray: bool | str | None = None,
    observer: Factory | None = None,
    record_dir: str | os.PathLike | None = None,
    on_trial: Callable[[TrialOutcome], None] | None = None,
) -> EvalResult:
    """Evaluate ``policy`` with the paper's protocol: ``n_trials`` trials on seeds ``start_seed + i``.

    Args:
        policy: a :class:`~.protocol.ChunkPolicy`, or a :class:`~.spec.Factory`
            that builds one in each worker.
        env: an :class:`~.spec.EnvSpec` (built once per worker, reset on each seed),
            or ``env_factory(seed)`` (built for each trial, closed after it; e.g.
            ``functools.partial(make_env, "door", n_exec=15)``; serially a lambda works too).
        n_trials: number of trials (the paper: 20).
        start_seed: seed of trial 0.
        task: task label; None takes the EnvSpec's task name.
        video_dir: when set, each trial's frames (``env.render_frame()`` after the
            reset and after every chunk, or the environment's own ``info["frames"]``)
            become ``video_dir / f"eval_episode_{i}.mp4"`` (LeRobot's layout with
            ``<out>/videos``), written here whichever process ran the trial.
        progress: draw one progress bar on stderr for all trials.
        max_chunks: stop a trial after this many chunks (``end = "max_chunks"``, for
            smoke tests); None runs to the environment's ending.
        video_fps: frame rate of the videos; None plays them in sim time.
        workers, ray: the executor (:func:`run_rollouts`).
        observer, record_dir: the collection hook (:class:`~.spec.RolloutSpec`).
        on_trial: called with each finished trial's outcome (any order).

    Raises:
        ConfigError (a ValueError): a bad argument; see :func:`run_rollouts`.
        ValueError: environments that disagree on K.
        RolloutError: a worker that could not start, no trial that reported K.
        ImportError: videos asked for without ``imageio-ffmpeg``; Ray without ``ray``.
        RolloutInterrupted: Ctrl-C; its ``result`` is the finished trials' EvalResult
            (None when none had finished).
    """
    spec = RolloutSpec(
        policy=policy,
        env=env,
        n_trials=n_trials,
        start_seed=start_seed,
        max_chunks=max_chunks,
        video=video_dir is not None,
        video_fps=video_fps,
        observer=observer,
        record_dir=None if record_dir is None else str(record_dir),
    )
    if video_dir is not None:
        require_ffmpeg()  # fail before the first trial, not after it
    label = _policy_label(policy)
    bar = ProgressBar(spec.n_trials, label) if progress else None
    t_start = time.perf_counter()
    try:
        outcomes = run_rollouts(spec, workers=workers, ray=ray, progress=bar, on_trial=on_trial, video_dir=video_dir)
    except RolloutInterrupted as exc:
        if any(o.num_stages is not None for o in exc.outcomes):
            exc.result = _result(exc.outcomes, spec, task, label, policy, time.perf_counter() - t_start)
        raise
    return _result(outcomes, spec, task, label, policy, time.perf_counter() - t_start)


def _result(
    outcomes: list[TrialOutcome], spec: RolloutSpec, task: str | None, label: str, policy: Any, eval_s: float
) -> EvalResult:
    """The :class:`EvalResult` of ``outcomes`` (seed order): K, stage names and the policy's label
    as the workers reported them."""
    num_stages, stage_names = None, None
    for o in outcomes:
        if o.num_stages is None:
            continue
        if num_stages is None:
            num_stages = o.num_stages
        elif o.num_stages != num_stages:
            raise ValueError(
                f"the environment of seed {o.record.seed} reports {o.num_stages} stages, earlier trials {num_stages}"
            )
        if stage_names is None and o.stage_names is not None and len(o.stage_names) == num_stages:
            stage_names = o.stage_names
    if num_stages is None:
        reasons = sorted({o.record.error or o.record.end for o in outcomes})
        raise RolloutError(f"no trial reported the number of stages (every worker died: {reasons})")
    reported = next((o for o in outcomes if o.policy_name is not None), None)
    latency = {key: np.asarray([x for o in outcomes for x in o.latency[key]], dtype=float) for key in LATENCY_KEYS}
    return EvalResult(
        task=task or spec.task or "task",
        policy=reported.policy_name if reported is not None else label,
        privileged=reported.privileged if reported is not None else bool(getattr(policy, "privileged", False)),
        num_stages=num_stages,
        stage_names=stage_names or tuple(f"stage {k}" for k in range(1, num_stages + 1)),
        start_seed=spec.start_seed,
        trials=tuple(o.record for o in outcomes),
        latency_ms=MappingProxyType(latency),
        eval_s=eval_s,
    )
