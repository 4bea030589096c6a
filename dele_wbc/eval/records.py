"""What an evaluation records, and the paper's metrics over it (docs/evaluation.md).

A :class:`TrialRecord` is one trial; an :class:`EvalResult` is one policy on one
task, with the per-task metrics

    Prog. = 100 / N * sum_i s_i / K,        Succ. = 100 / N * sum_i success_i,
    reach(k) = 100 / N * #{i : s_i >= k},   k = 1..K,

``s_i`` the highest stage of trial i and K the task's number of stages, Succ.'s 95 %
Wilson interval (:mod:`.interval`), the mean
completion time over successful trials, and the latency of each chunk (median,
90th percentile and mean over every chunk of every trial). :func:`macro_summary`
averages Prog. and Succ. over tasks with equal weight.

Records hold values, not behaviour: the table and the JSON record are made by
:mod:`.report`, to which the methods of the same names hand over.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .interval import wilson_interval

__all__ = ["END_REASONS", "LATENCY_KEYS", "EvalResult", "TrialRecord", "macro_summary"]

LATENCY_KEYS = ("policy", "controller", "retiming", "physics")
"""Latency components per chunk [ms]; policy is timed by the trial loop, the rest
come from the environment's ``info["latency"]`` as ``"<key>_ms"``."""

END_REASONS = (
    "success",
    "unsafe",
    "terminated",
    "budget",
    "max_chunks",
    "policy_error",
    "malformed_chunk",
    "worker_died",
)
"""How a trial can end. ``"terminated"`` is an environment ending that is neither
success nor unsafe; ``"worker_died"`` a worker process that exited (killed by the
kernel, say) while it ran the trial: its record holds what the caller's process
last heard of the trial, or None for what it never heard (:class:`TrialRecord`)."""


@dataclass(frozen=True)
class TrialRecord:
    """One trial.

    Attributes:
        episode_ix: index of the trial in the evaluation, 0..N-1.
        seed: ``start_seed + episode_ix``.
        highest_stage: highest stage reached in order, 0..K.
        success: full success.
        completion_time: sim time of full success [s], None otherwise.
        unsafe: ended for unsafe execution (a failure).
        unsafe_reason: the environment's reason, None when safe.
        sim_time: simulated time at the end [s].
        n_chunks: number of chunks executed (``env.step`` calls).

            Of a ``worker_died`` trial, ``highest_stage``, ``sim_time`` and
            ``n_chunks`` are the last progress its worker reported (lower bounds:
            it may have run further); ``sim_time`` and ``n_chunks`` are None
            (unknown) when it reported none (on Ray, or a death before its first
            chunk), and ``highest_stage`` is then 0.
        n_faults: chunks the environment held on instead of executing (rejected by
            validation, or a plan that failed: ``info["fault"]``).
        wall_s: wall-clock time of the trial, reset included [s] (the only field
            that depends on how the trial was run).
        truncated: the environment truncated the trial (budget).
        end: how it ended, one of :data:`END_REASONS`.
        error: the reason of a ``policy_error`` / ``malformed_chunk`` /
            ``worker_died`` ending (``"Type: message"``), else None.
        sum_reward, max_reward: sum and maximum of the environment's rewards
            (0 when no chunk ran).
        video_path: the trial's mp4, when videos were written.
    """

    episode_ix: int
    seed: int
    highest_stage: int
    success: bool
    completion_time: float | None
    unsafe: bool
    unsafe_reason: str | None
    sim_time: float | None
    n_chunks: int | None
    wall_s: float
    truncated: bool = False
    end: str = "budget"
    error: str | None = None
    sum_reward: float = 0.0
    max_reward: float = 0.0
    video_path: str | None = None
    n_faults: int = 0


@dataclass(frozen=True)
class EvalResult:
    """The result of an evaluation of one policy on one task.

    Attributes:
        task, policy: labels.
        privileged: whether the policy received privileged info.
        num_stages: K.
        stage_names: names of stages 1..K.
        start_seed: seed of trial 0.
        trials: one record per trial, in seed order.
        latency_ms: per-chunk samples [ms] for each of :data:`LATENCY_KEYS`, trials
            in seed order (a component the environment did not report has none).
        eval_s: wall-clock time of the whole evaluation [s].
    """

    task: str
    policy: str
    privileged: bool
    num_stages: int
    stage_names: tuple[str, ...]
    start_seed: int
    trials: tuple[TrialRecord, ...]
    latency_ms: Mapping[str, np.ndarray] = field(default_factory=dict)
    eval_s: float = 0.0

    @property
    def n_trials(self) -> int:
        return len(self.trials)

    @property
    def progress(self) -> float:
        """Prog. [%]: mean over trials of highest_stage / K."""
        return 100.0 * float(np.mean([t.highest_stage / self.num_stages for t in self.trials]))

    @property
    def success_rate(self) -> float:
        """Succ. [%]."""
        return 100.0 * float(np.mean([t.success for t in self.trials]))

    @property
    def n_success(self) -> int:
        return sum(t.success for t in self.trials)

    @property
    def success_interval(self) -> tuple[float, float]:
        """The 95 % Wilson interval of Succ. [%] (:func:`.interval.wilson_interval`)."""
        low, high = wilson_interval(self.n_success, max(self.n_trials, 1))
        return 100.0 * low, 100.0 * high

    @property
    def n_unsafe(self) -> int:
        return sum(t.unsafe for t in self.trials)

    @property
    def stage_reach(self) -> tuple[float, ...]:
        """P(s >= k) [%] for k = 1..K."""
        stages = np.array([t.highest_stage for t in self.trials])
        return tuple(100.0 * float(np.mean(stages >= k)) for k in range(1, self.num_stages + 1))

    @property
    def completion_time_mean(self) -> float | None:
        """Mean completion time over successful trials [s], None without a success."""
        times = [t.completion_time for t in self.trials if t.success and t.completion_time is not None]
        return float(np.mean(times)) if times else None

    def latency_stats(self) -> dict[str, dict[str, float | int | None]]:
        """Median, 90th percentile (linear interpolation) and mean [ms] per component."""
        out: dict[str, dict[str, float | int | None]] = {}
        for key in LATENCY_KEYS:
            x = np.asarray(self.latency_ms.get(key, ()), dtype=float)
            if x.size:
                out[key] = {
                    "median": float(np.median(x)),
                    "p90": float(np.percentile(x, 90)),
                    "mean": float(np.mean(x)),
                    "n": int(x.size),
                }
            else:
                out[key] = {"median": None, "p90": None, "mean": None, "n": 0}
        return out

    def stage_label(self, stage: int) -> str:
        """``"k name"``, or ``"0 none"`` for no progress."""
        return f"{stage} {self.stage_names[stage - 1]}" if stage > 0 else "0 none"

    def table(self) -> str:
        """A human-readable report (:func:`.report.table`)."""
        from .report import table

        return table(self)

    def to_json(self) -> dict[str, Any]:
        """The JSON-ready record (:func:`.report.to_json`)."""
        from .report import to_json

        return to_json(self)

    def write_json(self, path: str | os.PathLike) -> Path:
        """Write :meth:`to_json` to ``path`` (e.g. ``eval_info.json``); returns the path."""
        from .report import write_json

        return write_json(self, path)


def macro_summary(results: Sequence[EvalResult]) -> dict[str, Any]:
    """The paper's aggregate columns over tasks [%].

    ``macro_progress``: the mean of the tasks' Prog., each task with equal weight
    whatever its K; ``overall_success``: all successes over all trials (the paper's
    "Overall"); ``macro_success``: the mean of the tasks' Succ. (equal to
    ``overall_success`` when every task has as many trials); ``*_ci95``: the 95 %
    Wilson intervals of the overall and of each task's Succ. [%].
    """
    if not results:
        raise ValueError("macro_summary needs at least one EvalResult")
    n_success, n_trials = sum(r.n_success for r in results), sum(r.n_trials for r in results)
    return {
        "tasks": [r.task for r in results],
        "progress": {r.task: r.progress for r in results},
        "pc_success": {r.task: r.success_rate for r in results},
        "macro_progress": float(np.mean([r.progress for r in results])),
        "macro_success": float(np.mean([r.success_rate for r in results])),
        "overall_success": 100.0 * n_success / max(1, n_trials),
        "overall_success_ci95": [100.0 * x for x in wilson_interval(n_success, max(1, n_trials))],
        "pc_success_ci95": {r.task: list(r.success_interval) for r in results},
        "n_success": n_success,
        "n_trials": n_trials,
    }
