"""What runs trials, in whichever process the executor chose.

A :class:`Worker` holds one rollout's environment, policy and observer, builds
each on first use and reuses them across the trials it is given: an environment
from an :class:`~.spec.EnvSpec` (or a :class:`~.spec.Factory` of one) is built
once and reset on each trial's seed; an ``env_factory(seed)`` is called for each
trial and its environment closed after it. The serial executor, every local
worker process and every Ray task run trials through the same :meth:`Worker.run`,
so a trial cannot depend on which of them ran it.

What comes back is a :class:`TrialOutcome` (the record, the latency samples, the
stage names, the encoded video, the observer's summary), or, for a fault of the
stack, a :class:`RemoteFault` that the caller's process raises again.
"""

from __future__ import annotations

import pickle
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from .protocol import ChunkCallback, TrialRun, run_trial
from .records import LATENCY_KEYS, TrialRecord
from .spec import EnvSpec, Factory, RolloutSpec, episode_dir
from .video import encode_mp4, trial_fps

__all__ = ["WORKER_ENV", "RemoteFault", "TrialOutcome", "Worker", "died", "ray_trial"]

WORKER_ENV = {
    "OPENBLAS_NUM_THREADS": "1",
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "NUMBA_NUM_THREADS": "1",
    "LP_NUM_THREADS": "1",
}
"""Environment of worker processes: one thread each for BLAS, OpenMP, numba and
Mesa's llvmpipe renderer. The QPs (23 dof), splines and 96 px images are too small
to gain from threads, and N workers on N cores would only contend."""


@dataclass
class TrialOutcome:
    """A finished trial as it travels back to the caller's process.

    Attributes:
        record: the trial's record (``video_path`` set once the caller wrote the video).
        num_stages: K as the environment reported it (None for a dead worker's trial).
        stage_names: the environment's stage names, if it reports them.
        latency: per-chunk samples [ms] per :data:`~.records.LATENCY_KEYS`.
        video: the mp4's bytes, when videos were asked for and frames came.
        recorded: what the observer's ``finish`` returned.
        policy_name, privileged: the policy's label and kind, as built in the worker.
    """

    record: TrialRecord
    num_stages: int | None
    stage_names: tuple[str, ...] | None = None
    latency: dict[str, list[float]] = field(default_factory=lambda: {k: [] for k in LATENCY_KEYS})
    video: bytes | None = None
    recorded: Any = None
    policy_name: str | None = None
    privileged: bool = False


class RemoteTraceback(Exception):
    """The traceback of an exception raised in another process (its ``__cause__``)."""

    def __str__(self) -> str:
        return "\n" + str(self.args[0])


@dataclass
class RemoteFault:
    """An exception of the stack raised while a worker ran a trial (or built its objects).

    Attributes:
        episode_ix: the trial, None when it happened before any trial.
        exception: the pickled exception, None when it does not pickle.
        description: ``"Type: message"``.
        traceback: the formatted traceback in the worker.
    """

    episode_ix: int | None
    exception: bytes | None
    description: str
    traceback: str

    @classmethod
    def capture(cls, exc: BaseException, episode_ix: int | None) -> RemoteFault:
        try:
            data = pickle.dumps(exc)
            pickle.loads(data)
        except Exception:
            data = None
        text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
        return cls(episode_ix, data, f"{type(exc).__name__}: {exc}", text)

    def exception_here(self) -> BaseException:
        """The exception, rebuilt in this process, with the worker's traceback as its cause."""
        where = "a worker" if self.episode_ix is None else f"the worker of trial {self.episode_ix}"
        exc: BaseException = (
            pickle.loads(self.exception)
            if self.exception is not None
            else RuntimeError(f"{self.description} (raised in {where}; it does not pickle)")
        )
        exc.__cause__ = RemoteTraceback(f"raised in {where}:\n{self.traceback}")
        return exc


def died(
    spec: RolloutSpec,
    episode_ix: int,
    reason: str,
    wall_s: float = 0.0,
    heard: tuple[int, float, int] | None = None,
) -> TrialOutcome:
    """The outcome of a trial whose worker process died: a failure with ``reason``.

    What the trial reached died with the worker; the record keeps what this
    process last heard of it, ``heard = (n_chunks, sim_time, stage)`` from its
    progress messages (lower bounds: the trial may have run further). Without any
    (a Ray task, or a death before the first message) ``n_chunks`` and
    ``sim_time`` are None (unknown) and ``highest_stage`` 0.
    """
    n_chunks, sim_time, stage = heard if heard is not None else (None, None, 0)
    record = TrialRecord(
        episode_ix=episode_ix,
        seed=spec.seed(episode_ix),
        highest_stage=int(stage),
        success=False,
        completion_time=None,
        unsafe=False,
        unsafe_reason=None,
        sim_time=sim_time,
        n_chunks=n_chunks,
        wall_s=wall_s,
        end="worker_died",
        error=reason,
    )
    return TrialOutcome(record=record, num_stages=None)


class Worker:
    """Runs the trials of one rollout, building its objects once (see the module docstring)."""

    def __init__(self, spec: RolloutSpec) -> None:
        self.spec = spec
        self._policy: Any = None
        self._observer: Any = None
        self._env: Any = None

    def policy(self) -> Any:
        if self._policy is None:
            p = self.spec.policy
            self._policy = p.build() if isinstance(p, Factory) else p
        return self._policy

    def _observer_obj(self) -> Any:
        if self._observer is None and self.spec.observer is not None:
            self._observer = self.spec.observer.build()
        return self._observer

    def run(self, episode_ix: int, on_chunk: ChunkCallback | None = None) -> TrialOutcome:
        """Run trial ``episode_ix`` (seed ``start_seed + episode_ix``); exceptions of the stack propagate."""
        spec = self.spec
        seed = spec.seed(episode_ix)
        policy = self.policy()
        observer = self._observer_obj()
        directory = None
        if spec.record_dir is not None:
            directory = episode_dir(spec.record_dir, episode_ix)
            directory.mkdir(parents=True, exist_ok=True)
        if isinstance(spec.env, (EnvSpec, Factory)):
            if self._env is None:
                self._env = spec.env.build()
            env, owned = self._env, False
        else:
            env, owned = spec.env(seed), True
        try:
            run: TrialRun = run_trial(
                policy,
                env,
                seed,
                episode_ix,
                max_chunks=spec.max_chunks,
                video=spec.video,
                observer=observer,
                directory=directory,
                on_chunk=on_chunk,
            )
        finally:
            if owned:
                _close(env)
        video = None
        if spec.video and run.frames:
            video = encode_mp4(run.frames, trial_fps(len(run.frames), run.record.sim_time, spec.video_fps))
        return TrialOutcome(
            record=run.record,
            num_stages=run.num_stages,
            stage_names=run.stage_names,
            latency=run.latency,
            video=video,
            recorded=run.recorded,
            policy_name=str(getattr(policy, "name", type(policy).__name__)),
            privileged=bool(getattr(policy, "privileged", False)),
        )

    def close(self) -> None:
        """Close the environment it built."""
        if self._env is not None:
            _close(self._env)
            self._env = None


def _close(env: Any) -> None:
    close = getattr(env, "close", None)
    if callable(close):
        close()


def throttled(send: Callable[[tuple], None], period_s: float = 0.2) -> ChunkCallback:
    """A chunk callback that forwards at most one update per ``period_s``, and at once a
    trial's first chunk and every change of stage (the parent's last word on a trial
    whose worker dies)."""
    last: list = [0.0, None, None]  # time, trial, stage of the last update sent

    def on_chunk(episode_ix: int, n_chunks: int, sim_time: float, stage: int) -> None:
        now = time.monotonic()
        if now - last[0] >= period_s or (episode_ix, stage) != (last[1], last[2]):
            last[:] = [now, episode_ix, stage]
            send(("chunk", episode_ix, n_chunks, sim_time, stage))

    return on_chunk


# -- Ray: one task per trial; the worker process keeps the last rollout's objects. --

_ray_worker: tuple[str, Worker] | None = None


def ray_trial(key: str, spec: RolloutSpec, episode_ix: int) -> TrialOutcome | RemoteFault:
    """The body of a Ray task: trial ``episode_ix`` of ``spec`` (``key`` identifies the rollout).

    A Ray worker process runs many tasks; it keeps the :class:`Worker` of the
    last rollout and builds a new one (closing the old) when ``key`` changes.
    Exceptions of the stack come back as a :class:`RemoteFault`, the same way
    as from a local worker process.
    """
    global _ray_worker
    try:
        if _ray_worker is None or _ray_worker[0] != key:
            if _ray_worker is not None:
                _ray_worker[1].close()
            _ray_worker = (key, Worker(spec))
        return _ray_worker[1].run(episode_ix)
    except Exception as exc:
        return RemoteFault.capture(exc, episode_ix)
