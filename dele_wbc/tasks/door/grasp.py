"""The stable-grasp test (moved to :mod:`dele_wbc.tasks.grasp`, shared by every task)."""

from ..grasp import PadLoad, held_between_pads

__all__ = ["PadLoad", "held_between_pads"]
