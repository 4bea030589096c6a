"""One trial of the paper's protocol (docs/evaluation.md), and the interfaces it drives.

A trial resets the environment and the policy on its seed, then alternates
``policy.act`` and ``env.step`` until the environment reports the trial
``terminated`` (full success or unsafe execution) or ``truncated`` (the 180 s
budget). It records the highest stage reached in order, success, completion
time, the unsafe flag and the latency of each chunk. An asynchronous environment
(one whose ``info`` carries a ``prefix``, :class:`~dele_wbc.actions.ChunkPrefix`)
has each chunk requested with ``policy.act_with_prefix(obs, info, prefix)`` when the
policy is a :class:`PrefixChunkPolicy`, and is told the policy's wall-clock time
(``env.note_policy_time``, the measured latency mode's input) when it has that method.

Failures of the policy. The environment itself holds the robot on a chunk it
cannot use (a malformed or out-of-bounds chunk) and the trial goes on; the
policy's own exceptions are the policy's failures, not the evaluation's: an
exception from ``policy.reset`` or ``policy.act``, or an :class:`ActionError`
that ``env.step`` raises for the chunk it was given, ends the trial as a failure
with ``end`` = ``"policy_error"`` / ``"malformed_chunk"`` and the message in
``error``, keeping the stage reached so far. Any other exception from the
environment (or from an observer) is a fault of the stack and propagates.
``KeyboardInterrupt`` always propagates.

The stage names come from the environment (its ``stage_names`` attribute, or
``info["stage_names"]``): this module knows no task.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..actions import ActionChunk, ChunkPrefix
from ..errors import ActionError
from .records import LATENCY_KEYS, TrialRecord

__all__ = [
    "ChunkPolicy",
    "EnvFactory",
    "EvalEnv",
    "PrefixChunkPolicy",
    "TrialContext",
    "TrialObserver",
    "TrialRun",
    "describe",
    "run_trial",
]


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


@runtime_checkable
class PrefixChunkPolicy(ChunkPolicy, Protocol):
    """A ``ChunkPolicy`` that can also be told what will still run while it computes
    (asynchronous execution; real-time chunking uses it). A runner calls
    ``act_with_prefix`` when the policy has it and ``act`` otherwise.
    """

    def act_with_prefix(self, obs: dict, info: dict | None, prefix: ChunkPrefix) -> ActionChunk | np.ndarray:
        """The next chunk, anchored at ``obs``; its first ``prefix.delay`` rows are
        replaced by ``prefix.actions[:prefix.delay]`` when it is executed."""


class EvalEnv(Protocol):
    """The environment interface a trial drives (gymnasium-like).

    Optionally ``stage_names`` (names of stages 1..K) and ``close()``.
    """

    def reset(self, *, seed: int) -> tuple[dict, dict]: ...

    def step(self, chunk: Any) -> tuple[dict, float, bool, bool, dict]: ...

    def render_frame(self) -> np.ndarray: ...


EnvFactory = Callable[[int], EvalEnv]
"""``env_factory(seed) -> env``: builds the seeded environment of one trial."""


@dataclass(frozen=True)
class TrialContext:
    """What an observer is told about the trial it watches.

    Attributes:
        episode_ix, seed: the trial (``seed = start_seed + episode_ix``).
        directory: the trial's own output directory (created, empty or as a
            previous run left it), when the rollout has a ``record_dir``; else None.
        policy, env: the objects that run the trial, for observers that need
            more than the observations (an expert's commanded targets, say).
    """

    episode_ix: int
    seed: int
    directory: Path | None
    policy: Any
    env: Any


class TrialObserver(Protocol):
    """Watches one trial at a time in the process that runs it: the hook of
    demonstration collection, which writes one episode per trial.

    ``start`` comes after the resets, ``chunk`` after every ``env.step`` with the
    chunk the policy gave and what came back, ``finish`` with the trial's record
    (also after a policy failure, so a collector can drop that episode). What
    ``finish`` returns (small and picklable: the episode's path, its length)
    travels back to the caller in ``TrialOutcome.recorded``.
    """

    def start(self, trial: TrialContext, obs: dict, info: dict) -> None: ...

    def chunk(self, chunk: Any, obs: dict, reward: float, info: dict) -> None: ...

    def finish(self, record: TrialRecord) -> Any: ...


ChunkCallback = Callable[[int, int, float, int], None]
"""``on_chunk(episode_ix, n_chunks, sim_time, stage)``, after every chunk (progress)."""


@dataclass
class TrialRun:
    """A finished trial: its record and what the evaluation aggregates besides.

    ``num_stages`` and ``stage_names`` are what the environment reported (names
    None when it reports none); ``frames`` are the video frames, when asked for.
    """

    record: TrialRecord
    num_stages: int
    stage_names: tuple[str, ...] | None
    latency: dict[str, list[float]]
    frames: list[np.ndarray] = field(default_factory=list)
    recorded: Any = None


def describe(exc: BaseException) -> str:
    """``"Type: message"``, the form of a record's ``error``."""
    return f"{type(exc).__name__}: {exc}"


def _ending(info: dict, terminated: bool) -> str:
    if info.get("success"):
        return "success"
    if info.get("unsafe"):
        return "unsafe"
    return "terminated" if terminated else "budget"


def _request(policy: ChunkPolicy, obs: dict, info: dict | None, prefix: Any) -> Any:
    """The next chunk: ``act_with_prefix`` when the environment runs asynchronously (its
    ``info["prefix"]``) and the policy has it, else ``act``."""
    if isinstance(prefix, ChunkPrefix) and callable(getattr(policy, "act_with_prefix", None)):
        return policy.act_with_prefix(obs, info, prefix)
    return policy.act(obs, info)


def run_trial(
    policy: ChunkPolicy,
    env: EvalEnv,
    seed: int,
    episode_ix: int,
    *,
    max_chunks: int | None = None,
    video: bool = False,
    observer: TrialObserver | None = None,
    directory: Path | None = None,
    on_chunk: ChunkCallback | None = None,
) -> TrialRun:
    """Run one trial of ``policy`` in ``env`` (built by the caller, who also closes it).

    Args:
        seed: the trial's seed, for ``env.reset`` and ``policy.reset``.
        episode_ix: its index in the evaluation.
        max_chunks: stop after this many chunks (``end = "max_chunks"``); None runs
            to the environment's ending.
        video: collect ``env.render_frame()`` after the reset and after every chunk
            (or, from an environment that records during execution, ``info["frames"]``).
        observer: a :class:`TrialObserver` to tell about the trial.
        directory: the trial's output directory, handed to the observer.
        on_chunk: progress callback after every chunk.

    Raises:
        ValueError: the environment reports no ``num_stages``.
    """
    t0 = time.perf_counter()
    privileged = bool(getattr(policy, "privileged", False))
    latency: dict[str, list[float]] = {key: [] for key in LATENCY_KEYS}
    frames: list[np.ndarray] = []
    obs, info = env.reset(seed=seed)
    info = dict(info or {})
    num_stages = info.get("num_stages")
    stage_names = getattr(env, "stage_names", None) or info.get("stage_names")
    if video:
        frames.append(np.asarray(env.render_frame()))
    end: str | None = None
    error: str | None = None
    terminated = truncated = False
    n_chunks = n_faults = 0
    rewards: list[float] = []
    try:
        policy.reset(seed)
    except Exception as exc:
        end, error = "policy_error", f"reset: {describe(exc)}"
    if observer is not None:
        observer.start(TrialContext(episode_ix, seed, directory, policy, env), obs, info)
    note_policy_time = getattr(env, "note_policy_time", None)  # an asynchronous env's measured latency
    while end is None:
        if max_chunks is not None and n_chunks >= max_chunks:
            end = "max_chunks"
            break
        t = time.perf_counter()
        try:
            chunk = _request(policy, obs, info if privileged else None, info.get("prefix"))
        except Exception as exc:
            end, error = "policy_error", describe(exc)
            break
        policy_ms = 1e3 * (time.perf_counter() - t)
        if note_policy_time is not None:
            note_policy_time(policy_ms)
        try:
            obs, reward, terminated, truncated, info = env.step(chunk)
        except ActionError as exc:
            end, error = "malformed_chunk", describe(exc)
            break
        info = dict(info or {})
        n_chunks += 1
        n_faults += info.get("fault") is not None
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
            recorded_frames = info.get("frames")
            if recorded_frames:
                frames.extend(np.asarray(f) for f in recorded_frames)
            else:
                frames.append(np.asarray(env.render_frame()))
        if observer is not None:
            observer.chunk(chunk, obs, float(reward), info)
        if on_chunk is not None:
            on_chunk(episode_ix, n_chunks, float(info.get("sim_time", 0.0)), int(info.get("stage", 0)))
        if terminated or truncated:
            end = _ending(info, terminated)
    if num_stages is None:
        raise ValueError(f"the environment of seed {seed} reports no 'num_stages' in its info")
    success = bool(info.get("success", False)) and end == "success"
    completion = info.get("completion_time")
    record = TrialRecord(
        episode_ix=episode_ix,
        seed=seed,
        highest_stage=int(info.get("stage", 0)),
        success=success,
        completion_time=float(completion) if success and completion is not None else None,
        unsafe=bool(info.get("unsafe", False)),
        unsafe_reason=info.get("unsafe_reason") if info.get("unsafe") else None,
        sim_time=float(info.get("sim_time", 0.0)),
        n_chunks=n_chunks,
        n_faults=n_faults,
        wall_s=time.perf_counter() - t0,
        truncated=bool(truncated),
        end=end,
        error=error,
        sum_reward=float(sum(rewards)),
        max_reward=float(max(rewards)) if rewards else 0.0,
    )
    recorded = observer.finish(record) if observer is not None else None
    return TrialRun(
        record=record,
        num_stages=int(num_stages),
        stage_names=tuple(str(s) for s in stage_names) if stage_names is not None else None,
        latency=latency,
        frames=frames,
        recorded=recorded,
    )
