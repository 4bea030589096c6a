"""Recovery demonstrations: the expert misses its first grasp on purpose and grasps again.

A learned policy's commonest door failure is a missed grasp: the fingers close
beside the lever, or the open fingers land on it, and the policy, never shown
a miss, does not come back to the grip and try again. Clean demonstrations contain no miss,
and drifting the expert's chunks (``perturb``) does not make one either: the
expert corrects a drift before it grasps.

:class:`RehearsingExpert` wraps the door expert. With probability
``MissRehearsal.probability`` a trial's first approach aims at the grip
shifted by an offset (the expert's ``first_grasp_offset``), drawn per trial,
one of::

    shallow:  (-d, 0, 0)    the fingers close on air in front of the grip
    high:     ( 0, 0, +d)   the open fingers land on the lever from above
    low:      ( 0, 0, -d)   ... from below,         d ~ U[min_offset, max_offset]

The expert detects the miss from the privileged grip pose (an approach that
stalls, a grasp or grip farther than its ``grasp_tolerance``), opens, backs off
to the pre-grasp pose and grasps again, and the trial goes on as a clean one (93
of 100 door trials at probability 1 then opened the door; the 7 that did not were
low misses).

The deliberately wrong path is not a label. ``last_masked`` says that the last
chunk was on it (the expert's ``rehearsing``); the recorder marks its steps,
and every label that contains one of them has that step in ``action_chunk_is_pad``,
so the loss never asks for the miss, only for the recovery from where it left
the robot.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from dele_wbc.actions import ActionChunk

from ..config import check_real
from .config import CollectError

__all__ = ["MissRehearsal", "RehearsingExpert"]

DIRECTIONS = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
"""Unit shifts of the first approach: shallow, high, low (world frame; x into the door)."""


@dataclass(frozen=True)
class MissRehearsal:
    """How often and how far the first approach misses (the module docstring).

    Attributes:
        probability: chance that a trial's first grasp is a rehearsed miss, in [0, 1].
        min_offset, max_offset: range of the shift's length d [m], 0 < min <= max <= 0.1.

    Raises:
        CollectError: a field outside its range.
    """

    probability: float = 0.5
    min_offset: float = 0.03
    max_offset: float = 0.06

    def __post_init__(self) -> None:
        for name, low, high in (("probability", 0.0, 1.0), ("min_offset", 1e-3, 0.1), ("max_offset", 1e-3, 0.1)):
            value = check_real("MissRehearsal", name, getattr(self, name), low, high, error=CollectError)
            object.__setattr__(self, name, value)
        if self.min_offset > self.max_offset:
            raise CollectError(f"MissRehearsal: min_offset {self.min_offset} > max_offset {self.max_offset}")

    def offset(self, rng: np.random.Generator) -> tuple[float, float, float]:
        """One trial's shift of the first approach: zero, or a direction of ``DIRECTIONS`` times d."""
        if rng.uniform() >= self.probability:
            return (0.0, 0.0, 0.0)
        direction = DIRECTIONS[rng.integers(len(DIRECTIONS))]
        return tuple(float(v) for v in direction * rng.uniform(self.min_offset, self.max_offset))


class RehearsingExpert:
    """A privileged ``ChunkPolicy``: the door expert, its first grasp missed on purpose in some trials.

    Built in each worker by name: ``Factory("dele.collect.rehearse:RehearsingExpert",
    {"expert": "dele_wbc.experts:DoorExpert", "probability": 0.5, ...})``. The
    draws are seeded per trial (``reset(seed)``), so a collection is reproducible.

    Attributes:
        offset: this trial's shift of the first approach (zero: a clean trial).
        last_masked: the last chunk was on the deliberately wrong path.
        masked: such chunks in this trial.

    Raises:
        CollectError: the expert has no ``first_grasp_offset`` to rehearse with.
    """

    privileged = True

    def __init__(self, expert: str, **rehearsal: Any) -> None:
        from dele_wbc.eval import Factory

        self.expert = Factory(expert).build()
        config = getattr(self.expert, "config", None)
        if not hasattr(config, "first_grasp_offset") or not hasattr(self.expert, "rehearsing"):
            raise CollectError(f"{expert} cannot rehearse a missed grasp (no config.first_grasp_offset)")
        self.rehearsal = MissRehearsal(**rehearsal)
        self.name = f"{getattr(self.expert, 'name', type(self.expert).__name__)}+miss"
        self.offset = (0.0, 0.0, 0.0)
        self.last_masked, self.masked = False, 0

    def reset(self, seed: int) -> None:
        # a stream of its own: the expert's and the environment's seed draws stay as they were
        self.offset = self.rehearsal.offset(np.random.default_rng([int(seed), 0x5EED]))
        self.expert.config = replace(self.expert.config, first_grasp_offset=self.offset)
        self.expert.reset(seed)
        self.last_masked, self.masked = False, 0

    def act(self, obs: dict, info: dict | None) -> ActionChunk:
        chunk = self.expert.act(obs, info)
        self.last_masked = bool(self.expert.rehearsing)
        self.masked += self.last_masked
        return chunk
