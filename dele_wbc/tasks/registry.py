"""The task registry: ``make_env(name)`` finds every task here.

A task registers once, by name, with a factory of its environment and
(optionally) the import path of its scripted expert::

    register_task("door", "dele_wbc.tasks.door.env:DoorEnv", expert="dele_wbc.experts.door:DoorExpert")

A factory is a callable ``(seed=None, **kwargs) -> env`` or a lazy
``"module:attr"`` path, imported at the first ``make_env``, so that importing
``dele_wbc.tasks`` builds no scene and imports no task module. Adding a task is
one line at the end of this module.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from ..errors import ConfigError, UnknownTaskError

__all__ = ["TASKS", "TaskEntry", "expert_path", "make_env", "register_task", "resolve", "task_names"]


@dataclass(frozen=True)
class TaskEntry:
    """One registered task: its environment factory and its expert's import path."""

    name: str
    factory: Callable[..., Any] | str
    expert: str | None = None


_REGISTRY: dict[str, TaskEntry] = {}


def resolve(path: str) -> Any:
    """The object a ``"module:attr"`` path names (``attr`` may be dotted)."""
    module, _, attr = path.partition(":")
    if not module or not attr:
        raise ConfigError(f"an import path reads 'module:attr', got {path!r}")
    obj = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


def register_task(name: str, factory: Callable[..., Any] | str, *, expert: str | None = None) -> None:
    """Register the task ``name``.

    Args:
        name: the name ``make_env`` takes.
        factory: ``(seed=None, **kwargs) -> env``, or its ``"module:attr"`` path.
        expert: ``"module:attr"`` path of the task's scripted expert class (built with
            no arguments), for ``examples/run_task.py`` and the task sweep test.

    Raises:
        ConfigError: the name is taken, or an argument of the wrong kind.
    """
    if not isinstance(name, str) or not name:
        raise ConfigError(f"a task name is a non-empty string, got {name!r}")
    if name in _REGISTRY:
        raise ConfigError(f"task {name!r} is already registered")
    if not (callable(factory) or (isinstance(factory, str) and ":" in factory)):
        raise ConfigError(f"task {name!r}: factory must be callable or 'module:attr', got {factory!r}")
    if expert is not None and not (isinstance(expert, str) and ":" in expert):
        raise ConfigError(f"task {name!r}: expert must be a 'module:attr' path or None, got {expert!r}")
    _REGISTRY[name] = TaskEntry(name, factory, expert)


def task_names() -> tuple[str, ...]:
    """The registered tasks, in registration order."""
    return tuple(_REGISTRY)


def _entry(name: str) -> TaskEntry:
    if name not in _REGISTRY:
        raise UnknownTaskError(f"unknown task {name!r}; available tasks: {list(_REGISTRY)}")
    return _REGISTRY[name]


def expert_path(name: str) -> str | None:
    """The ``"module:attr"`` path of task ``name``'s scripted expert, None if it has none.

    Raises:
        UnknownTaskError: ``name`` is not registered.
    """
    return _entry(name).expert


def make_env(name: str, seed: int | None = None, **kwargs: Any):
    """Create a task environment by name (gymnasium API; ``step`` takes an action chunk).

    Raises:
        UnknownTaskError: ``name`` is not registered (``task_names()``).
        ConfigError: an override is unknown or outside its documented range.
    """
    factory = _entry(name).factory
    if isinstance(factory, str):
        factory = resolve(factory)
    return factory(seed=seed, **kwargs)


class _TaskNames(Sequence[str]):
    """A live, read-only view of the registered names (``"door" in TASKS``, ``list(TASKS)``)."""

    def __getitem__(self, i):
        return task_names()[i]

    def __len__(self) -> int:
        return len(_REGISTRY)

    def __iter__(self) -> Iterator[str]:
        return iter(task_names())

    def __contains__(self, name: object) -> bool:
        return name in _REGISTRY

    def __repr__(self) -> str:
        return repr(task_names())


TASKS: Sequence[str] = _TaskNames()
"""The registered task names (a live view: tasks registered later appear in it)."""


register_task("door", "dele_wbc.tasks.door.env:DoorEnv", expert="dele_wbc.experts.door:DoorExpert")
register_task(
    "microwave", "dele_wbc.tasks.microwave.env:MicrowaveEnv", expert="dele_wbc.experts.microwave:MicrowaveExpert"
)
register_task("pepsi", "dele_wbc.tasks.pepsi.env:PepsiEnv", expert="dele_wbc.experts.pepsi:PepsiExpert")
