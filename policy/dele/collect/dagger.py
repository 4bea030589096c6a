"""DAgger demonstrations: a trained policy drives, the expert labels the states it reaches.

Clean demonstrations only visit the expert's own path. A learned policy's small
errors take it off that path, into states no demonstration shows, and the
errors compound; drifting the expert (``perturb``) or rehearsing its misses
(``rehearse``) guesses at those states. DAgger (Ross et al., 2011) visits them:
the learner runs, and every state it reaches is labelled with what the expert
would have commanded there.

:class:`DaggerExpert` wraps the expert and a learner checkpoint. At every
re-plan the expert plans from the observation and the privileged state (so its
phases advance on the state the robot is in, whoever drove it there); then,
with probability ``Dagger.expert_probability`` (DAgger's beta) its chunk runs,
otherwise the learner's chunk runs::

    executed_k = expert_k          with probability beta
               = learner(obs_k)    otherwise (its label stays expert_k)

The expert's turns keep each trial near the task's path (its phase machine
advances on reaching its own goals, such as the pre-grasp pose) while the
learner's turns take it where the learner goes. A learner chunk that fails
validation is not run: the expert's runs in its place (``learner_faults``).

As with a drift (``perturb``), the executed chunk is not the label:
``last_clean`` holds the expert's chunk behind a learner's, and the recorder
turns the executed targets and gripper bits into the expert's (``clean_targets``).
Since the class says ``cut_labels``, the recorder also cuts the labels at
the end of every chunk the learner drove (``dele.labels.chunk_labels``, cuts):
frame s + o of such a chunk (n steps, planned at s) asks for the expert's steps
o .. n-1 from where the robot is, an earlier frame's label ends there too, and
the rest is padded. Past the cut the robot went where the learner took it, and
the next chunk is planned from there.

Why the cut (measured, README and ``docs/decisions.md``): labelled with the
expert's whole chunk instead (steps o .. H-1), the policy learned to stop (2 of
40 on validation), since the expert re-plans every n steps towards goals a
little ahead and one of its chunks reaches its goal and holds. Stitched on to
the next chunk's targets, a label asks for a jump back to wherever the learner
left the robot. With the cut labels the policy opened 15 of 40, still far below
the 32 of the clean data alone: a tool to experiment with, not a recipe that
helps yet. (That collection still gave an expert frame's label the learner's
gripper bits where it reached into a learner chunk; they are the expert's now.)
Failed trials are labelled by the expert as well, so a DAgger collection is
trained on whole (``dele.lerobot_v3 features --all-episodes``, ``dele.train
--all-episodes``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from dele_wbc.actions import ActionChunk, ActionSpec

from ..config import check_real
from .config import CollectError

__all__ = ["Dagger", "DaggerExpert"]


@dataclass(frozen=True)
class Dagger:
    """Who drives a DAgger collection (the module docstring).

    Attributes:
        checkpoint: the learner, a DELE checkpoint folder.
        expert_probability: beta, the chance that a chunk is the expert's, in [0, 1].
        steps: the learner's Euler steps per chunk (None: its checkpoint's).

    Raises:
        CollectError: a field outside its range.
    """

    checkpoint: str
    expert_probability: float = 0.5
    steps: int | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.checkpoint, str) or not self.checkpoint:
            raise CollectError(f"Dagger.checkpoint must be a checkpoint folder, got {self.checkpoint!r}")
        value = check_real("Dagger", "expert_probability", self.expert_probability, 0, 1, error=CollectError)
        object.__setattr__(self, "expert_probability", value)
        steps = self.steps
        if steps is not None and (isinstance(steps, bool) or not isinstance(steps, int) or steps < 1):
            raise CollectError(f"Dagger.steps must be None or an int >= 1, got {self.steps!r}")


class DaggerExpert:
    """A privileged ``ChunkPolicy``: the learner or the expert drives, the expert labels (module docstring).

    Built in each worker by name: ``Factory("dele.collect.dagger:DaggerExpert",
    {"expert": "dele_wbc.experts:DoorExpert", "checkpoint": ..., "expert_probability": 0.5})``.
    The choice of driver is seeded per trial (``reset(seed)``), and so is the learner's sampler.

    Attributes:
        last_clean: the expert's chunk behind the last chunk returned when the
            learner's ran, or None when the expert's own ran.
        driven: chunks the learner drove in this trial.
        learner_faults: learner chunks that failed validation (the expert's ran instead).
    """

    privileged = True
    cut_labels = True  # the recorder cuts the labels at the end of each chunk the learner drove

    def __init__(self, expert: str, **dagger: Any) -> None:
        from dele_wbc.eval import Factory

        self.dagger = Dagger(**dagger)
        self.expert = Factory(expert).build()
        self.learner = Factory(
            "dele.runner:DeleChunkPolicy", {"checkpoint": self.dagger.checkpoint, "steps": self.dagger.steps}
        ).build()
        self.name = f"{getattr(self.expert, 'name', type(self.expert).__name__)}+dagger"
        self._rng = np.random.default_rng(0)
        self.last_clean: ActionChunk | None = None
        self.driven = self.learner_faults = 0

    def reset(self, seed: int) -> None:
        self.expert.reset(seed)
        self.learner.reset(seed)
        # a stream of its own: the expert's and the learner's draws stay as they were
        self._rng = np.random.default_rng([int(seed), 0xDA66])
        self.last_clean, self.driven, self.learner_faults = None, 0, 0

    def act(self, obs: dict, info: dict | None) -> ActionChunk:
        # the expert plans every chunk, so its phases follow the state whoever drives
        expert = self.expert.act(obs, info)
        if not isinstance(expert, ActionChunk):
            expert = ActionChunk.from_array(expert, ActionSpec())
        self.last_clean = None
        if self._rng.uniform() < self.dagger.expert_probability:
            return expert
        learner = self.learner.act(obs, None)  # the learner sees the observation only
        if not isinstance(learner, ActionChunk):
            self.learner_faults += 1
            return expert
        self.last_clean = expert
        self.driven += 1
        return learner
