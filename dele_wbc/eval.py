"""Evaluate a chunk policy with the paper's protocol (DESIGN section 10).

For a task, ``n_trials`` trials (20 by default) on seeds ``start_seed + i``.
Each trial builds the seeded environment, resets it and the policy, then
alternates ``policy.act`` and ``env.step`` until the environment reports the
trial ``terminated`` (full success or unsafe execution) or ``truncated`` (the
180 s budget). Per trial it records the highest stage reached in order, success,
completion time and the unsafe flag; per task

    Prog. = 100 / N * sum_i s_i / K,        Succ. = 100 / N * sum_i success_i,
    reach(k) = 100 / N * #{i : s_i >= k},   k = 1..K,

with ``s_i`` the highest stage of trial i and K the task's number of stages,
the mean completion time over successful trials, and the latency of each
chunk (policy, controller, retiming, physics; median and 90th percentile over
every chunk of every trial). :func:`macro_summary` averages Prog. and Succ.
over tasks with equal weight.

Failures of the policy. The environment itself holds the robot on a chunk it
cannot use (a malformed or out-of-bounds chunk) and the trial goes on; the
policy's own exceptions are the policy's failures, not the evaluation's: an
exception from ``policy.reset`` or ``policy.act``, or an :class:`ActionError`
that ``env.step`` raises for the chunk it was given, ends that trial as a
failure with ``end`` = ``"policy_error"`` / ``"malformed_chunk"`` and the message
in ``error``, keeping the stage reached so far, and the evaluation continues.
Any other exception from the environment is a fault of the stack and
propagates. ``KeyboardInterrupt`` always propagates.

The JSON record follows LeRobot's ``eval_info.json`` (``per_episode`` with
episode_ix, sum_reward, max_reward, success, seed; ``aggregated`` with
avg_sum_reward, avg_max_reward, pc_success, eval_s, eval_ep_s; ``video_paths``)
and adds the stage fields. Percentages (``pc_success``, ``progress``,
``stage_reach``) are in percent.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any, Protocol, TextIO, runtime_checkable

import numpy as np

from .actions import ActionChunk
from .errors import ActionError

__all__ = [
    "END_REASONS",
    "LATENCY_KEYS",
    "ChunkPolicy",
    "EnvFactory",
    "EvalEnv",
    "EvalResult",
    "TrialRecord",
    "evaluate",
    "macro_summary",
    "write_mp4",
]

LATENCY_KEYS = ("policy", "controller", "retiming", "physics")
"""Latency components per chunk [ms]; policy is timed here, the rest come from
the environment's ``info["latency"]`` as ``"<key>_ms"``."""

END_REASONS = (
    "success",
    "unsafe",
    "terminated",
    "budget",
    "max_chunks",
    "policy_error",
    "malformed_chunk",
)
"""How a trial can end; ``"terminated"`` is an environment ending that is
neither success nor unsafe."""


@runtime_checkable
class ChunkPolicy(Protocol):
    """A policy that emits action chunks.

    Attributes:
        name: label for tables and records.
        privileged: True for a scripted expert, which receives the environment's
            privileged ``info`` (door state, stages, ...); a learned policy gets ``None``.
    """

    name: str
    privileged: bool

    def reset(self, seed: int) -> None:
        """Start a trial on ``seed``."""

    def act(self, obs: dict, info: dict | None) -> ActionChunk | np.ndarray:
        """The next chunk: an :class:`ActionChunk` or an (H, 14) array."""


class EvalEnv(Protocol):
    """The environment interface :func:`evaluate` drives (gymnasium-like)."""

    def reset(self, *, seed: int) -> tuple[dict, dict]: ...

    def step(self, chunk: Any) -> tuple[dict, float, bool, bool, dict]: ...

    def render_frame(self) -> np.ndarray: ...


EnvFactory = Callable[[int], EvalEnv]
"""``env_factory(seed) -> env``: builds the seeded environment of one trial."""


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
        wall_s: wall-clock time of the trial, build and reset included [s].
        truncated: the environment truncated the trial (budget).
        end: how it ended, one of :data:`END_REASONS`.
        error: the policy's exception (``"Type: message"``) for
            ``policy_error`` / ``malformed_chunk``, else None.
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
    sim_time: float
    n_chunks: int
    wall_s: float
    truncated: bool = False
    end: str = "budget"
    error: str | None = None
    sum_reward: float = 0.0
    max_reward: float = 0.0
    video_path: str | None = None


@dataclass(frozen=True)
class EvalResult:
    """The result of :func:`evaluate` for one policy on one task.

    Attributes:
        task, policy: labels.
        privileged: whether the policy received privileged info.
        num_stages: K.
        stage_names: names of stages 1..K.
        start_seed: seed of trial 0.
        trials: one record per trial, in order.
        latency_ms: per-chunk samples [ms] for each of :data:`LATENCY_KEYS`
            (a component the environment did not report has no samples).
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
        times = [
            t.completion_time for t in self.trials if t.success and t.completion_time is not None
        ]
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
        """A human-readable report: one row per trial, then the task summary."""
        width = max(len(self.stage_label(k)) for k in range(self.num_stages + 1))
        lines = [
            f"{self.task}: {self.policy}{' (privileged)' if self.privileged else ''}, "
            f"{self.n_trials} trials, seeds {self.start_seed}.."
            f"{self.start_seed + self.n_trials - 1}",
            f"{'ep':>3} {'seed':>6}  {'highest stage':<{width}}  {'succ':<4} "
            f"{'time [s]':>8} {'sim [s]':>8} {'chunks':>6}  end",
        ]
        for t in self.trials:
            done = f"{t.completion_time:8.2f}" if t.completion_time is not None else f"{'-':>8}"
            end = t.end
            if t.unsafe_reason:
                end += f": {t.unsafe_reason}"
            elif t.error:
                end += f": {t.error}"
            lines.append(
                f"{t.episode_ix:>3} {t.seed:>6}  {self.stage_label(t.highest_stage):<{width}}  "
                f"{'yes' if t.success else 'no':<4} {done} {t.sim_time:8.2f} {t.n_chunks:>6}  {end}"
            )
        ct = self.completion_time_mean
        lines += [
            "",
            f"Prog. {self.progress:5.1f} %   Succ. {self.success_rate:5.1f} % "
            f"({self.n_success}/{self.n_trials})   unsafe {self.n_unsafe}/{self.n_trials}",
            "Stage reach P(s >= k):",
            *(
                f"  {self.stage_label(k):<{width}}  {r:5.1f} %"
                for k, r in enumerate(self.stage_reach, start=1)
            ),
            "Completion time (successes): "
            + (f"mean {ct:.2f} s over {self.n_success}" if ct is not None else "-"),
            f"Latency per chunk [ms]  {'median':>8} {'p90':>8} {'n':>6}",
        ]
        for key, s in self.latency_stats().items():
            if s["n"]:
                lines.append(f"  {key:<21} {s['median']:8.2f} {s['p90']:8.2f} {s['n']:>6}")
            else:
                lines.append(f"  {key:<21} {'-':>8} {'-':>8} {0:>6}")
        lines.append(
            f"Eval time {self.eval_s:.1f} s ({self.eval_s / max(self.n_trials, 1):.1f} s per trial)"
        )
        return "\n".join(lines)

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready record with LeRobot's ``eval_info.json`` fields where they apply."""
        k = self.num_stages
        per_episode = [
            {
                "episode_ix": t.episode_ix,
                "sum_reward": float(t.sum_reward),
                "max_reward": float(t.max_reward),
                "success": bool(t.success),
                "seed": int(t.seed),
                "highest_stage": int(t.highest_stage),
                "highest_stage_name": self.stage_label(t.highest_stage).split(" ", 1)[1],
                "progress": 100.0 * t.highest_stage / k,
                "completion_time": _opt_float(t.completion_time),
                "unsafe": bool(t.unsafe),
                "unsafe_reason": t.unsafe_reason,
                "truncated": bool(t.truncated),
                "end": t.end,
                "error": t.error,
                "sim_time": float(t.sim_time),
                "n_chunks": int(t.n_chunks),
                "wall_s": float(t.wall_s),
            }
            for t in self.trials
        ]
        n = max(self.n_trials, 1)
        aggregated = {
            "avg_sum_reward": float(np.mean([t.sum_reward for t in self.trials])),
            "avg_max_reward": float(np.mean([t.max_reward for t in self.trials])),
            "pc_success": self.success_rate,
            "eval_s": float(self.eval_s),
            "eval_ep_s": float(self.eval_s) / n,
            "progress": self.progress,
            "stage_reach": list(self.stage_reach),
            "n_success": self.n_success,
            "n_unsafe": self.n_unsafe,
            "completion_time_mean": self.completion_time_mean,
            "latency_ms": self.latency_stats(),
        }
        return {
            "task": self.task,
            "policy": self.policy,
            "privileged": bool(self.privileged),
            "n_trials": self.n_trials,
            "start_seed": int(self.start_seed),
            "num_stages": k,
            "stage_names": list(self.stage_names),
            "per_episode": per_episode,
            "aggregated": aggregated,
            "video_paths": [t.video_path for t in self.trials if t.video_path is not None],
        }

    def write_json(self, path: str | os.PathLike) -> Path:
        """Write :meth:`to_json` to ``path`` (e.g. ``eval_info.json``); returns the path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_json(), indent=2) + "\n")
        return path


def macro_summary(results: Sequence[EvalResult]) -> dict[str, Any]:
    """Macro progress and overall success over tasks, each task with equal weight [%]."""
    if not results:
        raise ValueError("macro_summary needs at least one EvalResult")
    return {
        "tasks": [r.task for r in results],
        "progress": {r.task: r.progress for r in results},
        "pc_success": {r.task: r.success_rate for r in results},
        "macro_progress": float(np.mean([r.progress for r in results])),
        "macro_success": float(np.mean([r.success_rate for r in results])),
        "n_trials": sum(r.n_trials for r in results),
    }


def evaluate(
    policy: ChunkPolicy,
    env_factory: EnvFactory,
    n_trials: int = 20,
    start_seed: int = 0,
    task: str = "door",
    video_dir: str | os.PathLike | None = None,
    progress: bool = True,
    max_chunks: int | None = None,
    video_fps: float | None = None,
) -> EvalResult:
    """Run ``n_trials`` trials of ``policy`` on seeds ``start_seed + i``.

    Args:
        policy: the policy (:class:`ChunkPolicy`).
        env_factory: ``env_factory(seed)`` builds trial i's environment
            (e.g. ``lambda seed: make_env("door", seed=seed)``); it is closed
            after the trial when it has a ``close`` method.
        n_trials: number of trials (the paper: 20).
        start_seed: seed of trial 0.
        task: task label; selects the stage names when the environment's
            info has no ``"stage_names"``.
        video_dir: when set, ``env.render_frame()`` is collected after the reset
            and after every chunk (or, when the environment records during
            execution, the frames of ``info["frames"]``), and trial i is written to
            ``video_dir / f"eval_episode_{i}.mp4"`` (pass ``<out>/videos`` for
            LeRobot's layout).
        progress: draw a progress bar on stderr.
        max_chunks: stop a trial after this many chunks (``end = "max_chunks"``,
            for smoke tests); None runs to the environment's ending.
        video_fps: frame rate of the videos; None plays them in sim time
            (frames / sim seconds, at least 1).

    Raises:
        ValueError: a bad argument, or environments that disagree on K.
        ImportError: videos were asked for and ``imageio-ffmpeg`` is missing.
    """
    if isinstance(n_trials, bool) or not isinstance(n_trials, (int, np.integer)) or n_trials < 1:
        raise ValueError(f"n_trials must be a positive int, got {n_trials!r}")
    if max_chunks is not None and (
        isinstance(max_chunks, bool)
        or not isinstance(max_chunks, (int, np.integer))
        or max_chunks < 1
    ):
        raise ValueError(f"max_chunks must be None or a positive int, got {max_chunks!r}")
    if video_fps is not None and not (math.isfinite(video_fps) and video_fps > 0):
        raise ValueError(f"video_fps must be positive, got {video_fps!r}")
    if video_dir is not None:
        _ffmpeg()  # fail before the first trial, not after it
    name = str(getattr(policy, "name", type(policy).__name__))
    privileged = bool(getattr(policy, "privileged", False))

    bar = _ProgressBar(int(n_trials), name) if progress else None
    t_start = time.perf_counter()
    trials: list[TrialRecord] = []
    latency: dict[str, list[float]] = {key: [] for key in LATENCY_KEYS}
    num_stages: int | None = None
    stage_names: tuple[str, ...] | None = None
    for i in range(int(n_trials)):
        seed = int(start_seed) + i
        run = _run_trial(
            policy, privileged, env_factory, seed, max_chunks, video_dir is not None, bar, i
        )
        if num_stages is None:
            num_stages = run.num_stages
        elif run.num_stages != num_stages:
            raise ValueError(
                f"the environment of seed {seed} reports {run.num_stages} stages, "
                f"earlier trials {num_stages}"
            )
        if stage_names is None and run.stage_names is not None:
            stage_names = run.stage_names
        for key in LATENCY_KEYS:
            latency[key].extend(run.latency[key])
        record = run.record
        if video_dir is not None and run.frames:
            path = Path(video_dir) / f"eval_episode_{i}.mp4"
            fps = video_fps or max(1.0, (len(run.frames) - 1) / max(record.sim_time, 1e-9))
            write_mp4(path, run.frames, fps)
            record = replace(record, video_path=str(path))
        trials.append(record)
        if bar is not None:
            bar.trial_done(trials)
    if bar is not None:
        bar.close()
    assert num_stages is not None
    return EvalResult(
        task=task,
        policy=name,
        privileged=privileged,
        num_stages=num_stages,
        stage_names=_stage_names(task, num_stages, stage_names),
        start_seed=int(start_seed),
        trials=tuple(trials),
        latency_ms=MappingProxyType(
            {key: np.asarray(v, dtype=float) for key, v in latency.items()}
        ),
        eval_s=time.perf_counter() - t_start,
    )


def write_mp4(path: str | os.PathLike, frames: Sequence[np.ndarray], fps: float) -> Path:
    """Write RGB frames (each uint8 H x W x 3, all the same size) to an H.264 mp4.

    Odd frame sizes are padded by one edge row or column (yuv420p needs even
    sizes). Uses the ffmpeg binary that ships in the ``imageio-ffmpeg`` wheel.

    Raises:
        ValueError: no frames, a frame that is not uint8 H x W x 3, sizes that
            differ, or a non-positive fps.
        ImportError: ``imageio-ffmpeg`` is not installed.
    """
    if len(frames) == 0:
        raise ValueError("write_mp4 needs at least one frame")
    if not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be positive, got {fps!r}")
    first = np.asarray(frames[0])
    if first.dtype != np.uint8 or first.ndim != 3 or first.shape[2] != 3:
        raise ValueError(f"frames must be uint8 H x W x 3, frame 0 is {first.dtype} {first.shape}")
    h, w = first.shape[:2]
    pad = ((0, h % 2), (0, w % 2), (0, 0))
    ffmpeg = _ffmpeg()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = ffmpeg.write_frames(
        str(path),
        (w + w % 2, h + h % 2),
        fps=float(fps),
        codec="libx264",
        pix_fmt_in="rgb24",
        pix_fmt_out="yuv420p",
        macro_block_size=2,
        quality=7,
        ffmpeg_log_level="error",
    )
    writer.send(None)
    try:
        for k, frame in enumerate(frames):
            frame = np.asarray(frame)
            if frame.shape != first.shape or frame.dtype != np.uint8:
                raise ValueError(
                    f"frame {k} is {frame.dtype} {frame.shape}, frame 0 is uint8 {first.shape}"
                )
            if h % 2 or w % 2:
                frame = np.pad(frame, pad, mode="edge")
            writer.send(np.ascontiguousarray(frame))
    finally:
        writer.close()
    return path


# -- Internals. --


@dataclass
class _Run:
    record: TrialRecord
    num_stages: int
    stage_names: tuple[str, ...] | None
    latency: dict[str, list[float]]
    frames: list[np.ndarray]


def _run_trial(
    policy: ChunkPolicy,
    privileged: bool,
    env_factory: EnvFactory,
    seed: int,
    max_chunks: int | None,
    video: bool,
    bar: _ProgressBar | None,
    episode_ix: int,
) -> _Run:
    t0 = time.perf_counter()
    latency: dict[str, list[float]] = {key: [] for key in LATENCY_KEYS}
    frames: list[np.ndarray] = []
    env = env_factory(seed)
    try:
        obs, info = env.reset(seed=seed)
        info = dict(info or {})
        num_stages = info.get("num_stages")
        stage_names = info.get("stage_names")
        if video:
            frames.append(np.asarray(env.render_frame()))
        end: str | None = None
        error: str | None = None
        terminated = truncated = False
        n_chunks = 0
        rewards: list[float] = []
        try:
            policy.reset(seed)
        except Exception as exc:
            end, error = "policy_error", f"reset: {_describe(exc)}"
        while end is None:
            if max_chunks is not None and n_chunks >= max_chunks:
                end = "max_chunks"
                break
            t = time.perf_counter()
            try:
                chunk = policy.act(obs, info if privileged else None)
            except Exception as exc:
                end, error = "policy_error", _describe(exc)
                break
            policy_ms = 1e3 * (time.perf_counter() - t)
            try:
                obs, reward, terminated, truncated, info = env.step(chunk)
            except ActionError as exc:
                end, error = "malformed_chunk", _describe(exc)
                break
            info = dict(info or {})
            n_chunks += 1
            rewards.append(float(reward))
            latency["policy"].append(policy_ms)
            reported = info.get("latency") or {}
            for key in LATENCY_KEYS[1:]:
                value = reported.get(f"{key}_ms")
                if value is not None:
                    latency[key].append(float(value))
            if num_stages is None:
                num_stages = info.get("num_stages")
            if stage_names is None:
                stage_names = info.get("stage_names")
            if video:
                # an environment that records during execution hands its frames over
                recorded = info.get("frames")
                if recorded:
                    frames.extend(np.asarray(f) for f in recorded)
                else:
                    frames.append(np.asarray(env.render_frame()))
            if bar is not None:
                bar.chunk(
                    episode_ix,
                    n_chunks,
                    float(info.get("sim_time", 0.0)),
                    int(info.get("stage", 0)),
                )
            if terminated or truncated:
                if info.get("success"):
                    end = "success"
                elif info.get("unsafe"):
                    end = "unsafe"
                elif terminated:
                    end = "terminated"
                else:
                    end = "budget"
    finally:
        close = getattr(env, "close", None)
        if callable(close):
            close()
    if num_stages is None:
        raise ValueError(f"the environment of seed {seed} reports no 'num_stages' in its info")
    success = bool(info.get("success", False)) and end == "success"
    completion = info.get("completion_time")
    record = TrialRecord(
        episode_ix=episode_ix,
        seed=seed,
        highest_stage=int(info.get("stage", 0)),
        success=success,
        completion_time=_opt_float(completion) if success else None,
        unsafe=bool(info.get("unsafe", False)),
        unsafe_reason=info.get("unsafe_reason") if info.get("unsafe") else None,
        sim_time=float(info.get("sim_time", 0.0)),
        n_chunks=n_chunks,
        wall_s=time.perf_counter() - t0,
        truncated=bool(truncated),
        end=end,
        error=error,
        sum_reward=float(sum(rewards)),
        max_reward=float(max(rewards)) if rewards else 0.0,
    )
    return _Run(
        record=record,
        num_stages=int(num_stages),
        stage_names=tuple(stage_names) if stage_names is not None else None,
        latency=latency,
        frames=frames,
    )


def _stage_names(task: str, k: int, reported: tuple[str, ...] | None) -> tuple[str, ...]:
    if reported is not None and len(reported) == k:
        return tuple(str(s) for s in reported)
    if task == "door":
        from .tasks.door.monitor import STAGE_NAMES

        if len(STAGE_NAMES) == k:
            return STAGE_NAMES
    return tuple(f"stage {i}" for i in range(1, k + 1))


def _describe(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


def _opt_float(x: Any) -> float | None:
    return None if x is None else float(x)


def _ffmpeg() -> Any:
    try:
        import imageio_ffmpeg
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "writing mp4 videos needs imageio-ffmpeg (pip install imageio-ffmpeg), "
            "which ships its own ffmpeg binary"
        ) from exc
    return imageio_ffmpeg


class _ProgressBar:
    """A one-line progress display on stderr: trial i/N, chunk, sim time, running success."""

    def __init__(self, total: int, label: str, stream: TextIO | None = None) -> None:
        self.total = total
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.done = 0
        self.successes = 0
        self._width = 0

    def _status(self) -> str:
        rate = f" ({100.0 * self.successes / self.done:.0f} %)" if self.done else ""
        return f"success {self.successes}/{self.done}{rate}"

    def _draw(self, text: str) -> None:
        pad = max(self._width - len(text), 0)
        self._width = len(text)
        self.stream.write("\r" + text + " " * pad)
        self.stream.flush()

    def chunk(self, i: int, n_chunks: int, sim_time: float, stage: int) -> None:
        if self.tty:
            self._draw(
                f"{self.label}: trial {i + 1}/{self.total}  chunk {n_chunks}  "
                f"sim {sim_time:6.1f} s  stage {stage}  {self._status()}"
            )

    def trial_done(self, trials: Sequence[TrialRecord]) -> None:
        t = trials[-1]
        self.done = len(trials)
        self.successes = sum(r.success for r in trials)
        text = (
            f"{self.label}: trial {self.done}/{self.total}  seed {t.seed}  "
            f"stage {t.highest_stage}  {t.end}  {self._status()}"
        )
        if self.tty:
            self._draw(text)
        else:
            self.stream.write(text + "\n")
            self.stream.flush()

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
