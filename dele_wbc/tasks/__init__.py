"""MuJoCo tasks with the chunk interface, created by name with ``make_env``."""

from __future__ import annotations

from ..errors import UnknownTaskError

TASKS = ("door",)


def make_env(task: str, seed: int | None = None, **kwargs):
    """Create a task environment by name (gymnasium API; ``step`` takes an action chunk).

    Raises:
        UnknownTaskError: ``task`` is not one of ``TASKS``.
        ConfigError: an override is unknown or outside its documented range.
    """
    if task == "door":
        from .door.env import DoorEnv

        return DoorEnv(seed=seed, **kwargs)
    raise UnknownTaskError(f"unknown task {task!r}; available tasks: {list(TASKS)}")
