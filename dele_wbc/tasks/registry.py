"""The task registry: ``make_env(name)`` finds every task here, and so does gymnasium.

A task registers once, by name, with a factory of its environment and
(optionally) the import path of its scripted expert::

    register_task("door", "dele_wbc.tasks.door.env:DoorEnv", expert="dele_wbc.experts.door:DoorExpert")

A factory is a callable ``(seed=None, **kwargs) -> env`` or a lazy
``"module:attr"`` path, imported at the first ``make_env``, so that importing
``dele_wbc.tasks`` builds no scene and imports no task module. Adding a task is
one line at the end of this module.

Every task is also registered with gymnasium, as ``dele_wbc/<Name>-v0`` (the
name in CamelCase: :func:`gym_id`), with the same factory as its entry point,
so that after ``import dele_wbc`` ::

    env = gymnasium.make("dele_wbc/Door-v0", handle_height=0.9, n_exec=15)

builds the task with its overrides as keyword arguments, the way ``make_env``
does. gymnasium wraps it in its passive checker and order enforcing; ``step``
takes an action chunk through them, and ``env.unwrapped`` is the task
environment (its stages, config and privileged state). Registering adds entries
to gymnasium's registry and does nothing else.
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium

from ..errors import ConfigError, UnknownTaskError

__all__ = [
    "GYM_NAMESPACE",
    "TASKS",
    "TaskEntry",
    "expert_path",
    "gym_id",
    "make_env",
    "register_task",
    "resolve",
    "task_names",
]

GYM_NAMESPACE = "dele_wbc"
"""The namespace of the tasks' gymnasium ids (``dele_wbc/Door-v0``)."""

_NAME = re.compile(r"[a-z][a-z0-9]*(?:_[a-z0-9]+)*")
_ENTRY_POINT = re.compile(r"[\w.]+:\w+")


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


def gym_id(name: str) -> str:
    """The gymnasium id of task ``name``: ``"add_ice"`` -> ``"dele_wbc/AddIce-v0"``."""
    return f"{GYM_NAMESPACE}/{''.join(part.capitalize() for part in name.split('_'))}-v0"


def register_task(name: str, factory: Callable[..., Any] | str, *, expert: str | None = None) -> None:
    """Register the task ``name``, with ``make_env`` and as gymnasium's :func:`gym_id` ``(name)``.

    Args:
        name: the name ``make_env`` takes: lower-case letters and digits, words joined by ``_``.
        factory: ``(seed=None, **kwargs) -> env``, or its ``"module:attr"`` path (``attr``
            one name, as gymnasium's entry points read).
        expert: ``"module:attr"`` path of the task's scripted expert class (built with
            no arguments), for ``examples/run_task.py`` and the task sweep test.

    Raises:
        ConfigError: the name or its gymnasium id is taken, or an argument of the wrong kind.
    """
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ConfigError(
            f"a task name is lower-case letters and digits, words joined by '_' (\"add_ice\"), got {name!r}"
        )
    if name in _REGISTRY:
        raise ConfigError(f"task {name!r} is already registered")
    if not (callable(factory) or (isinstance(factory, str) and _ENTRY_POINT.fullmatch(factory))):
        raise ConfigError(f"task {name!r}: factory must be callable or 'module:attr', got {factory!r}")
    if expert is not None and not (isinstance(expert, str) and ":" in expert):
        raise ConfigError(f"task {name!r}: expert must be a 'module:attr' path or None, got {expert!r}")
    if gym_id(name) in gymnasium.registry:
        raise ConfigError(f"task {name!r}: gymnasium already has an environment {gym_id(name)!r}")
    gymnasium.register(id=gym_id(name), entry_point=factory)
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
register_task("ice", "dele_wbc.tasks.ice.env:IceEnv", expert="dele_wbc.experts.ice:IceExpert")
