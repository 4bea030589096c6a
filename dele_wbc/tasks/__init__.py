"""MuJoCo tasks with the chunk interface, created by name with ``make_env``.

Every task is registered in :mod:`.registry` (with gymnasium too, as ``dele_wbc/<Name>-v0``)
and built on :class:`~.task_env.TaskEnv` from its :class:`~.task.Task` (see ``docs/task_layer.md``).
"""

from __future__ import annotations

from .registry import TASKS, expert_path, gym_id, make_env, register_task, task_names

__all__ = ["TASKS", "expert_path", "gym_id", "make_env", "register_task", "task_names"]
