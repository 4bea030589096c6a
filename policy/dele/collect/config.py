"""What a collection is set to: rates, seeds, views, the collectable tasks; and its error.

The seeds are the one rule with teeth: the evaluation's seeds (``EVAL_SEEDS``)
are never collected on (:func:`check_seeds`), so no demonstration shares an
initial state with a scored trial.
"""

from __future__ import annotations

from typing import Any

from dele_wbc.eval.seeds import COLLECTION, reserved

from ..errors import DatasetError

__all__ = ["CAMERAS", "DEFAULT_START_SEED", "EVAL_SEEDS", "FPS", "HORIZON", "TASKS", "CollectError", "check_seeds"]

FPS = 30
"""Frames per second: the action rate (``ControllerConfig.action_rate``)."""
HORIZON = 60
"""H, steps per label chunk (the design's chunk)."""
DEFAULT_START_SEED = COLLECTION.start
"""Collection seeds start here, the first of the collection set."""
EVAL_SEEDS = reserved()
"""Seeds the evaluation names (``dele_wbc.eval.seeds``: validation, final and the earlier
sets; ``docs/evaluation.md``, Seed sets): never collected on."""
CAMERAS = ("head", "left_wrist", "right_wrist")
"""The policy's views, in the model's view order (``DeleConfig.views``)."""


def _collectable() -> dict[str, dict[str, Any]]:
    from dele_wbc.tasks import expert_path, task_names

    return {t: {"expert": expert_path(t), "n_exec": 15, "robot_type": "astribot_s1"} for t in task_names()}


TASKS: dict[str, dict[str, Any]] = _collectable()
"""Collectable tasks, every registered one: the expert that demonstrates each (the
registry's), its re-planning period, the robot."""


class CollectError(DatasetError):
    """Collection cannot run as asked (seeds, output folder, environment)."""


def check_seeds(start_seed: int, episodes: int, allow_eval_seeds: bool) -> None:
    """Refuse seeds ``start_seed .. start_seed + episodes - 1`` that include the evaluation's, unless allowed."""
    clash = sorted(EVAL_SEEDS & set(range(start_seed, start_seed + episodes)))
    if clash and not allow_eval_seeds:
        raise CollectError(
            f"seeds {start_seed} .. {start_seed + episodes - 1} include the evaluation's seeds "
            f"{clash[:5]}{' ...' if len(clash) > 5 else ''}; collect elsewhere (default start "
            f"{DEFAULT_START_SEED})"
        )
