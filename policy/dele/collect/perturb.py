"""DART-style demonstrations: the expert's chunks executed with a drift, labelled with its clean intent.

A policy trained on clean demonstrations only ever saw states on the expert's
path; once its own small errors take it off that path it has no example of
coming back, and the errors compound. DART (Laskey et al., 2017) collects
demonstrations under injected noise instead: the robot executes a perturbed
chunk, so it visits the off-path states a learner visits, while the labels stay
what the expert wanted, including its correction from there.

:class:`PerturbedExpert` wraps the expert. Each chunk is perturbed with
probability ``Perturbation.probability``: for each arm an offset ``o`` (a
direction uniform on the sphere, length uniform in ``[0, max_offset]``) and a
small rotation ``w`` (Euler components uniform in ``[-max_angle, max_angle]``)
are spread over the first ``steps`` action steps, in the incremental delta
mode::

    dp'_k = dp_k + o / steps,    euler'_k = euler_k + w / steps     (k < steps)

so the executed targets drift from the expert's by up to ``o`` and the
expert's next chunk, planned from the measured state, brings the hand back.
The gripper bits are never changed.

The executed (perturbed) targets are not the labels. ``PerturbedExpert`` keeps
each chunk's clean original in ``last_clean``; the recorder
(:class:`~dele.collect.recorder.EpisodeRecorder`) turns the executed world
targets of a perturbed chunk back into the clean ones (:func:`clean_targets`),
so every label is what the expert commanded from the state it was in.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from dele_wbc.actions import ActionChunk, ActionSpec, ChunkAnchor, DeltaMode
from dele_wbc.controller import chassis_pose
from dele_wbc.errors import ActionError

from ..config import check_real
from .config import CollectError

__all__ = ["Perturbation", "PerturbedExpert", "clean_targets", "perturb_chunk"]


@dataclass(frozen=True)
class Perturbation:
    """How the executed chunks drift from the expert's (the module docstring's noise).

    Attributes:
        probability: chance that a chunk is perturbed, in [0, 1].
        max_offset: largest translation drift per arm over ``steps`` [m], in [0, 0.2].
        max_angle: largest drift of each Euler component over ``steps`` [rad], in [0, 0.5].
        steps: action steps the drift is spread over (the executed part of a
            chunk: the collection's ``n_exec``), >= 1.

    Raises:
        CollectError: a field outside its range.
    """

    probability: float = 0.3
    max_offset: float = 0.03
    max_angle: float = 0.1
    steps: int = 15

    def __post_init__(self) -> None:
        for name, high in (("probability", 1.0), ("max_offset", 0.2), ("max_angle", 0.5)):
            value = check_real("Perturbation", name, getattr(self, name), 0, high, error=CollectError)
            object.__setattr__(self, name, value)
        if isinstance(self.steps, bool) or not isinstance(self.steps, int) or self.steps < 1:
            raise CollectError(f"Perturbation.steps must be an int >= 1, got {self.steps!r}")

    def drift(self, rng: np.random.Generator) -> np.ndarray:
        """One chunk's total drift per arm, (2, 6): ``[o (3), w (3)]``."""
        direction = rng.normal(size=(2, 3))
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        offset = direction * rng.uniform(0.0, self.max_offset, size=(2, 1))
        angle = rng.uniform(-self.max_angle, self.max_angle, size=(2, 3))
        return np.concatenate([offset, angle], axis=1)


def perturb_chunk(chunk: ActionChunk, drift: np.ndarray, steps: int) -> ActionChunk:
    """``chunk`` with ``drift`` (2, 6) spread over its first ``steps`` steps (incremental mode only).

    Raises:
        CollectError: the chunk is not in the incremental delta mode.
        ActionError: the perturbed chunk breaks the spec's per-step bounds.
    """
    if chunk.spec.delta_mode is not DeltaMode.INCREMENTAL:
        raise CollectError(f"perturbation needs incremental chunks, got {chunk.spec.delta_mode.value}")
    deltas = np.array(chunk.deltas)
    n = min(steps, chunk.horizon)
    deltas[:n] += drift / steps
    out = ActionChunk(deltas=deltas, gripper=chunk.gripper, spec=chunk.spec)
    problems = out.violations()
    if problems:
        raise ActionError(problems[0])
    return out


class PerturbedExpert:
    """A privileged ``ChunkPolicy``: the wrapped expert, its chunks perturbed (module docstring).

    Built in each worker by name: ``Factory("dele.collect.perturb:PerturbedExpert",
    {"expert": "dele_wbc.experts:DoorExpert", "probability": 0.3, ...})``. The
    noise is seeded per trial (``reset(seed)``), so a collection is reproducible.

    Attributes:
        last_clean: the expert's own chunk behind the last perturbed chunk
            returned, or None when the last chunk was returned unchanged.
        perturbed: chunks perturbed in this trial.
    """

    privileged = True

    def __init__(self, expert: str, **perturbation: Any) -> None:
        from dele_wbc.eval import Factory

        self.expert = Factory(expert).build()
        self.perturbation = Perturbation(**perturbation)
        self.name = f"{getattr(self.expert, 'name', type(self.expert).__name__)}+dart"
        self._rng = np.random.default_rng(0)
        self.last_clean: ActionChunk | None = None
        self.perturbed = 0

    def reset(self, seed: int) -> None:
        self.expert.reset(seed)
        # a stream of its own: the expert's seed draws stay as they were
        self._rng = np.random.default_rng([int(seed), 0xDA27])
        self.last_clean, self.perturbed = None, 0

    def act(self, obs: dict, info: dict | None) -> ActionChunk:
        chunk = self.expert.act(obs, info)
        if not isinstance(chunk, ActionChunk):
            chunk = ActionChunk.from_array(chunk, ActionSpec())
        self.last_clean = None
        p = self.perturbation
        if self._rng.uniform() >= p.probability:
            return chunk
        try:
            out = perturb_chunk(chunk, p.drift(self._rng), p.steps)
        except ActionError:
            return chunk  # a drift past the per-step bound: this chunk runs clean
        self.last_clean = chunk
        self.perturbed += 1
        return out


def clean_targets(executed: np.ndarray, chunk: ActionChunk, clean: ActionChunk, obs: dict) -> np.ndarray:
    """The clean world targets behind executed targets of the perturbed ``chunk``.

    In the incremental mode the difference between two chunks' targets does not
    depend on the anchor's EE poses, only on the chassis pose: positions differ
    by ``B_R (sum dp - sum dp')`` and orientations by ``R_k R'_k^T``. Both
    corrections are computed from the chunk-start observation ``obs`` (its
    ``ee_poses`` and ``q``) and applied to each executed target::

        p_k = p'_k + (p_k - p'_k)_anchor,   R_k = (R_k R'_k^T)_anchor R'_k

    Args:
        executed: (n, 2, 4, 4) world targets the environment recorded for the
            chunk's first n steps.
        chunk, clean: the executed chunk and the expert's original.
        obs: the observation the chunk was computed from.

    Returns:
        (n, 2, 4, 4) world targets.
    """
    anchor = ChunkAnchor(ee_poses=np.asarray(obs["ee_poses"]), base_pose=chassis_pose(np.asarray(obs["q"])[:3]))
    n = len(executed)
    noisy, wanted = chunk.to_targets(anchor)[:n], clean.to_targets(anchor)[:n]
    out = np.array(executed, dtype=float)
    out[..., :3, 3] += wanted[..., :3, 3] - noisy[..., :3, 3]
    correction = wanted[..., :3, :3] @ np.swapaxes(noisy[..., :3, :3], -1, -2)
    out[..., :3, :3] = correction @ out[..., :3, :3]
    return out
