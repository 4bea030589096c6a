"""Picklable specifications of a rollout: what to run, not the objects that run it.

A worker process or a Ray node cannot receive a live environment (MuJoCo
models, EGL renderers) or a closure; it receives a description and builds its
own. A :class:`RolloutSpec` names

- the environment: an :class:`EnvSpec` (a task of ``dele_wbc.tasks`` by name, its
  parameter overrides, and the environment options: ``n_exec``, controller
  backend, camera images, video frame rate), or any picklable
  ``env_factory(seed) -> env`` (a module-level function,
  ``functools.partial(make_env, "door", n_exec=15)``);
- the policy: a :class:`Factory` (an importable callable and its arguments: the
  expert's class, a learned policy's loader with its checkpoint path), or a
  picklable policy object, which each worker receives a copy of;
- the trials: ``n_trials`` on seeds ``start_seed + i``, ``max_chunks``, videos;
- optionally an observer (a :class:`Factory` of a
  :class:`~.protocol.TrialObserver`, the hook of demonstration collection) and a
  ``record_dir`` where each trial gets its own directory.

Serially, nothing needs pickling (a lambda works as it always did); with workers
or Ray, :func:`check_picklable` says which part cannot travel and what to pass
instead, before any process starts. The standard ``pickle`` decides for every
executor (Ray's cloudpickle could send a lambda, local workers could not), so a
spec that runs one way runs every way.
"""

from __future__ import annotations

import importlib
import pickle
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ConfigError, UnknownTaskError

__all__ = ["EnvSpec", "Factory", "RolloutSpec", "check_picklable", "episode_dir"]


def _positive_int(name: str, value: Any, *, optional: bool = False) -> None:
    if optional and value is None:
        return
    if isinstance(value, bool) or not hasattr(value, "__index__") or value < 1:
        raise ConfigError(f"{name} must be {'None or ' if optional else ''}a positive int, got {value!r}")


@dataclass(frozen=True)
class Factory:
    """An importable callable and its keyword arguments, called in each worker.

    Attributes:
        target: ``"package.module:name"`` (resolved where it is called, so the
            caller need not import it), or the callable itself when it pickles by
            reference (a module-level class or function, not a lambda or a
            closure).
        kwargs: keyword arguments: plain, picklable values (a checkpoint path,
            not a loaded model).

    Raises:
        ConfigError: ``target`` is neither a ``"module:name"`` string nor callable.
    """

    target: str | Callable[..., Any]
    kwargs: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if isinstance(self.target, str):
            module, _, name = self.target.partition(":")
            if not module or not name:
                raise ConfigError(f"a factory path is 'package.module:name', got {self.target!r}")
        elif not callable(self.target):
            raise ConfigError(f"a factory target is a 'module:name' string or a callable, got {self.target!r}")
        if not isinstance(self.kwargs, Mapping):
            raise ConfigError(f"factory kwargs must be a mapping, got {type(self.kwargs).__name__}")

    @property
    def label(self) -> str:
        """``"module:name"`` of the target."""
        if isinstance(self.target, str):
            return self.target
        return f"{getattr(self.target, '__module__', '?')}:{getattr(self.target, '__qualname__', self.target)}"

    def resolve(self) -> Callable[..., Any]:
        """The callable (imports its module for a string target).

        Raises:
            ConfigError: the module or the name does not exist.
        """
        if not isinstance(self.target, str):
            return self.target
        module_name, _, name = self.target.partition(":")
        try:
            obj: Any = importlib.import_module(module_name)
        except ImportError as exc:
            raise ConfigError(f"cannot import the factory module of {self.target!r}: {exc}") from exc
        for part in name.split("."):
            if not hasattr(obj, part):
                raise ConfigError(f"module {module_name!r} has no {name!r} (factory {self.target!r})")
            obj = getattr(obj, part)
        return obj

    def build(self) -> Any:
        """``target(**kwargs)``."""
        return self.resolve()(**dict(self.kwargs))


@dataclass(frozen=True)
class EnvSpec:
    """A task of ``dele_wbc.tasks`` by name, with its overrides and environment options.

    Each worker builds the environment once (``make_env(task, **options)``) and
    resets it on every trial's seed. Options left at None take the environment's
    default.

    Attributes:
        task: the task's name (``dele_wbc.tasks.TASKS``).
        overrides: the task's parameter overrides (``DoorConfig`` fields for the door).
        n_exec: action steps executed per chunk before the policy is asked again.
        backend: the whole-body controller's backend (``"mink"``, ``"placo"``).
        images: render the policy's cameras (False: no ``obs["images"]``, faster
            for an expert that does not look).
        image_size: camera resolution (height, width), positive ints, when ``images``.
        video_fps: the environment records video frames at this rate during execution.
        execution: an :class:`~dele_wbc.realtime.AsyncExecution` to run the chunks
            asynchronously (None: synchronously).

    Raises:
        UnknownTaskError: an unknown task.
        ConfigError: an option of the wrong kind.
    """

    task: str
    overrides: Mapping[str, Any] = field(default_factory=dict)
    n_exec: int | None = None
    backend: str | None = None
    images: bool = True
    image_size: tuple[int, int] | None = None
    video_fps: float | None = None
    execution: Any = None

    def __post_init__(self) -> None:
        from ..realtime import AsyncExecution
        from ..tasks import TASKS

        if self.task not in TASKS:
            raise UnknownTaskError(f"unknown task {self.task!r}; available tasks: {list(TASKS)}")
        if not isinstance(self.overrides, Mapping):
            raise ConfigError(f"overrides must be a mapping, got {type(self.overrides).__name__}")
        _positive_int("n_exec", self.n_exec, optional=True)
        if self.execution is not None and not isinstance(self.execution, AsyncExecution):
            raise ConfigError(f"execution must be an AsyncExecution or None, got {type(self.execution).__name__}")
        if self.image_size is not None:
            try:
                size = tuple(self.image_size)
            except TypeError:  # a bare int
                size = ()
            if len(size) != 2 or any(isinstance(x, bool) or not hasattr(x, "__index__") or x < 1 for x in size):
                raise ConfigError(f"image_size must be (height, width), positive ints, got {self.image_size!r}")
            object.__setattr__(self, "image_size", tuple(int(x) for x in size))

    def options(self) -> dict[str, Any]:
        """The keyword arguments of ``make_env`` (overrides included)."""
        out: dict[str, Any] = dict(self.overrides)
        if self.n_exec is not None:
            out["n_exec"] = self.n_exec
        if self.backend is not None:
            out["backend"] = self.backend
        if not self.images:
            out["image_size"] = None
        elif self.image_size is not None:
            out["image_size"] = self.image_size
        if self.video_fps is not None:
            out["video_fps"] = self.video_fps
        if self.execution is not None:
            out["execution"] = self.execution
        return out

    def build(self) -> Any:
        """The environment (unseeded: each trial resets it on its seed)."""
        from ..tasks import make_env

        return make_env(self.task, **self.options())


@dataclass(frozen=True)
class RolloutSpec:
    """Everything a worker needs to run trials ``i`` of a rollout, given only ``i``.

    Attributes:
        policy: a :class:`Factory` building the policy, or a policy object.
        env: an :class:`EnvSpec` or a :class:`Factory` of an environment (built
            once per worker, reset on each trial's seed), or ``env_factory(seed) ->
            env`` (built for each trial and closed after it).
        n_trials: number of trials; trial i runs on seed ``start_seed + i``.
        start_seed: seed of trial 0, non-negative.
        max_chunks: stop each trial after this many chunks (smoke tests); None
            runs to the environment's ending.
        video: collect video frames of each trial (encoded to mp4 where it ran).
        video_fps: frame rate of the videos; None plays them in sim time.
        observer: a :class:`Factory` of a :class:`~.protocol.TrialObserver`, built
            once per worker (demonstration collection).
        record_dir: each trial gets ``episode_dir(record_dir, i)``, created before
            it starts and handed to the observer. On a cluster it must be a path
            every node can write (a shared file system).

    Raises:
        ConfigError: a bad count, seed or frame rate.
    """

    policy: Any
    env: Any
    n_trials: int = 20
    start_seed: int = 0
    max_chunks: int | None = None
    video: bool = False
    video_fps: float | None = None
    observer: Factory | None = None
    record_dir: str | None = None

    def __post_init__(self) -> None:
        _positive_int("n_trials", self.n_trials)
        _positive_int("max_chunks", self.max_chunks, optional=True)
        if isinstance(self.start_seed, bool) or not hasattr(self.start_seed, "__index__") or self.start_seed < 0:
            raise ConfigError(f"start_seed must be a non-negative int (gymnasium's seeds are), got {self.start_seed!r}")
        if self.video_fps is not None and not (float(self.video_fps) > 0 and float(self.video_fps) < float("inf")):
            raise ConfigError(f"video_fps must be positive, got {self.video_fps!r}")
        if self.observer is not None and not isinstance(self.observer, Factory):
            raise ConfigError(f"observer must be a Factory, got {type(self.observer).__name__}")
        if not (isinstance(self.env, (EnvSpec, Factory)) or callable(self.env)):
            raise ConfigError(f"env must be an EnvSpec, a Factory or an env_factory(seed), got {self.env!r}")
        object.__setattr__(self, "n_trials", int(self.n_trials))
        object.__setattr__(self, "start_seed", int(self.start_seed))
        if self.record_dir is not None:
            object.__setattr__(self, "record_dir", str(self.record_dir))

    def seed(self, episode_ix: int) -> int:
        """Trial i's seed, ``start_seed + i``, whatever runs it."""
        return self.start_seed + episode_ix

    @property
    def task(self) -> str | None:
        """The task's name when the environment is an :class:`EnvSpec`."""
        return self.env.task if isinstance(self.env, EnvSpec) else None


def episode_dir(record_dir: str | Path, episode_ix: int) -> Path:
    """Trial i's own directory under ``record_dir``: ``episode_{i:06d}``."""
    return Path(record_dir) / f"episode_{episode_ix:06d}"


def check_picklable(spec: RolloutSpec) -> bytes:
    """The pickled spec, or a ConfigError naming the part that cannot be sent and what to pass instead."""
    hints = {
        "policy": "pass a Factory('package.module:name', {...}) that builds the policy in each worker "
        "(from a checkpoint path, not a loaded model), or a module-level policy class's instance",
        "env": "pass an EnvSpec(task, n_exec=..., ...) or a module-level function / "
        "functools.partial(make_env, task, ...) instead of a lambda or a closure",
        "observer": "pass a Factory whose target is a module-level class or a 'package.module:name' path",
    }
    for part, hint in hints.items():
        value = getattr(spec, part)
        try:
            pickle.dumps(value)
        except Exception as exc:
            raise ConfigError(
                f"the {part} {value!r} cannot be sent to worker processes ({type(exc).__name__}: {exc}); {hint}"
            ) from exc
    return pickle.dumps(spec)
