"""The report of an evaluation: a table for people, a JSON record for tools.

The JSON record follows LeRobot's ``eval_info.json`` (``per_episode`` with
episode_ix, sum_reward, max_reward, success, seed; ``aggregated`` with
avg_sum_reward, avg_max_reward, pc_success, eval_s, eval_ep_s; ``video_paths``)
and adds the stage fields and ``pc_success_ci95``, the 95 % Wilson interval of
``pc_success``. Percentages (``pc_success``, its interval, ``progress``,
``stage_reach``) are in percent.

Everything in the record is a function of the seeds, the environment and the
policy, except the wall-clock timings listed in :data:`TIMING_FIELDS`;
:func:`without_timings` removes them, so records made serially, by worker
processes or on a Ray cluster compare equal.
"""

from __future__ import annotations

import copy
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from .records import EvalResult

__all__ = ["TIMING_FIELDS", "table", "to_json", "without_timings", "write_json"]

TIMING_FIELDS = {
    "per_episode": ("wall_s",),
    "aggregated": ("eval_s", "eval_ep_s", "latency_ms"),
}
"""The fields of the JSON record that measure wall-clock time, per section."""


def table(result: EvalResult) -> str:
    """One row per trial (seed, highest stage, success, times, ending), then the task summary."""
    r = result
    width = max(len(r.stage_label(k)) for k in range(r.num_stages + 1))
    lines = [
        f"{r.task}: {r.policy}{' (privileged)' if r.privileged else ''}, "
        f"{r.n_trials} trials, seeds {r.trials[0].seed}..{r.trials[-1].seed}",
        f"{'ep':>3} {'seed':>6}  {'highest stage':<{width}}  {'succ':<4} "
        f"{'time [s]':>8} {'sim [s]':>8} {'chunks':>6} {'faults':>6}  end",
    ]
    for t in r.trials:
        done = f"{t.completion_time:8.2f}" if t.completion_time is not None else f"{'-':>8}"
        end = t.end
        if t.unsafe_reason:
            end += f": {t.unsafe_reason}"
        elif t.error:
            end += f": {t.error}"
        sim = f"{t.sim_time:8.2f}" if t.sim_time is not None else f"{'?':>8}"
        chunks = t.n_chunks if t.n_chunks is not None else "?"
        lines.append(
            f"{t.episode_ix:>3} {t.seed:>6}  {r.stage_label(t.highest_stage):<{width}}  "
            f"{'yes' if t.success else 'no':<4} {done} {sim} {chunks:>6} {t.n_faults:>6}  {end}"
        )
    ct = r.completion_time_mean
    low, high = r.success_interval
    lines += [
        "",
        f"Prog. {r.progress:5.1f} %   Succ. {r.success_rate:5.1f} % "
        f"({r.n_success}/{r.n_trials}; 95 % interval {low:.1f}-{high:.1f} %)   unsafe {r.n_unsafe}/{r.n_trials}   "
        f"faults {sum(t.n_faults for t in r.trials)} of {sum(t.n_chunks or 0 for t in r.trials)} chunks",
        "Stage reach P(s >= k):",
        *(f"  {r.stage_label(k):<{width}}  {p:5.1f} %" for k, p in enumerate(r.stage_reach, start=1)),
        "Completion time (successes): " + (f"mean {ct:.2f} s over {r.n_success}" if ct is not None else "-"),
        f"Latency per chunk [ms]  {'median':>8} {'p90':>8} {'n':>6}",
    ]
    for key, s in r.latency_stats().items():
        if s["n"]:
            lines.append(f"  {key:<21} {s['median']:8.2f} {s['p90']:8.2f} {s['n']:>6}")
        else:
            lines.append(f"  {key:<21} {'-':>8} {'-':>8} {0:>6}")
    lines.append(f"Eval time {r.eval_s:.1f} s ({r.eval_s / max(r.n_trials, 1):.1f} s per trial)")
    return "\n".join(lines)


def to_json(result: EvalResult) -> dict[str, Any]:
    """A JSON-ready record with LeRobot's ``eval_info.json`` fields where they apply."""
    r = result
    k = r.num_stages
    per_episode = [
        {
            "episode_ix": t.episode_ix,
            "sum_reward": float(t.sum_reward),
            "max_reward": float(t.max_reward),
            "success": bool(t.success),
            "seed": int(t.seed),
            "highest_stage": int(t.highest_stage),
            "highest_stage_name": r.stage_label(t.highest_stage).split(" ", 1)[1],
            "progress": 100.0 * t.highest_stage / k,
            "completion_time": None if t.completion_time is None else float(t.completion_time),
            "unsafe": bool(t.unsafe),
            "unsafe_reason": t.unsafe_reason,
            "truncated": bool(t.truncated),
            "end": t.end,
            "error": t.error,
            "sim_time": None if t.sim_time is None else float(t.sim_time),
            "n_chunks": None if t.n_chunks is None else int(t.n_chunks),
            "n_faults": int(t.n_faults),
            "wall_s": float(t.wall_s),
        }
        for t in r.trials
    ]
    n = max(r.n_trials, 1)
    aggregated = {
        "avg_sum_reward": float(np.mean([t.sum_reward for t in r.trials])),
        "avg_max_reward": float(np.mean([t.max_reward for t in r.trials])),
        "pc_success": r.success_rate,
        "pc_success_ci95": list(r.success_interval),
        "eval_s": float(r.eval_s),
        "eval_ep_s": float(r.eval_s) / n,
        "progress": r.progress,
        "stage_reach": list(r.stage_reach),
        "n_success": r.n_success,
        "n_unsafe": r.n_unsafe,
        "completion_time_mean": r.completion_time_mean,
        "latency_ms": r.latency_stats(),
    }
    return {
        "task": r.task,
        "policy": r.policy,
        "privileged": bool(r.privileged),
        "n_trials": r.n_trials,
        "start_seed": int(r.start_seed),
        "num_stages": k,
        "stage_names": list(r.stage_names),
        "per_episode": per_episode,
        "aggregated": aggregated,
        "video_paths": [t.video_path for t in r.trials if t.video_path is not None],
    }


def write_json(result: EvalResult, path: str | os.PathLike) -> Path:
    """Write :func:`to_json` to ``path`` (e.g. ``eval_info.json``); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(to_json(result), indent=2) + "\n")
    return path


def without_timings(record: dict[str, Any]) -> dict[str, Any]:
    """A copy of a JSON record without the fields of :data:`TIMING_FIELDS`.

    Two evaluations of the same policy, environment and seeds give equal copies,
    however they were run (serially, by worker processes, on Ray).
    """
    out = copy.deepcopy(record)
    for key in TIMING_FIELDS["per_episode"]:
        for episode in out.get("per_episode", ()):
            episode.pop(key, None)
    for key in TIMING_FIELDS["aggregated"]:
        out.get("aggregated", {}).pop(key, None)
    return out
