"""MuJoCo tasks with the chunk interface, created by name with ``make_env``.

Every task is registered in :mod:`.registry` and built on :class:`~.task_env.TaskEnv`
(see ``docs/task_layer.md``).
"""

from __future__ import annotations

from .registry import TASKS, expert_path, make_env, register_task, task_names

__all__ = ["TASKS", "expert_path", "make_env", "register_task", "task_names"]
