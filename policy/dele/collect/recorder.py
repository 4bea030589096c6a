"""``EpisodeRecorder``: the trial observer that records each trial as one episode on disk.

Each trial's recorder (a ``dele_wbc.eval.TrialObserver``, built in the worker
that runs the trial) computes the trial's frames and labels where the trial ran
(:func:`~dele.collect.frames.episode_arrays`) and writes them, with the trial's
outcome, to the trial's own directory (``EPISODE_FILE``, ``EPISODE_META``);
:func:`read_episode` reads them back in the collecting process.

Under a :class:`~dele.collect.perturb.PerturbedExpert` the recorder labels with
the expert's clean targets: for each perturbed chunk (the policy's
``last_clean`` is set) the executed targets are turned back into the clean
ones (:func:`~dele.collect.perturb.clean_targets`) before they become labels.
The same holds under a :class:`~dele.collect.dagger.DaggerExpert` for the chunks
the learner drove, their gripper bits turned back into the expert's too, and,
since it says ``cut_labels``, no label runs past the end of such a chunk
(a cut, ``dele.labels.chunk_labels``). Under a
:class:`~dele.collect.rehearse.RehearsingExpert` the steps of a chunk on the
deliberately missed path (the policy's ``last_masked``) are marked ``masked``,
and no label asks for them.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from dele_wbc.actions import ActionChunk, ActionSpec

from .config import HORIZON, CollectError
from .frames import episode_arrays
from .perturb import clean_targets

__all__ = ["EPISODE_FILE", "EPISODE_META", "EpisodeRecorder", "read_episode"]

EPISODE_FILE = "episode.npz"
"""A recorded trial's arrays in its temporary directory."""
EPISODE_META = "episode.json"


class EpisodeRecorder:
    """A ``dele_wbc.eval.TrialObserver`` that records each trial as one episode.

    Built in each worker (``Factory("dele.collect.recorder:EpisodeRecorder", {...})``).
    It collects ``info["steps"]`` after every chunk and, when the trial ends,
    writes the episode's arrays (``episode_arrays``, labels included) and the
    trial's outcome to ``EPISODE_FILE`` / ``EPISODE_META`` in the trial's
    directory. ``finish`` returns ``{"directory", "length"}`` (length 0 when
    the trial recorded nothing). The expert's own chunks and their first
    frames are kept too (``expert_chunks``, ``chunk_starts``): a check of
    the labels, not part of the dataset (the clean ones, when perturbed).

    Args:
        horizon: H of the labels.
        delta_mode: the labels' ``ActionSpec.delta_mode``.
    """

    def __init__(self, horizon: int = HORIZON, delta_mode: str = "incremental") -> None:
        self.horizon = int(horizon)
        self.spec = ActionSpec(delta_mode=delta_mode)
        self._trial = None
        self._steps: list[dict] = []
        self._chunks: list[np.ndarray] = []
        self._starts: list[int] = []
        self._instruction = ""
        self._obs: dict = {}
        self._cuts: list[int] = []
        self._perturbed = self._masked = 0

    def start(self, trial, obs: dict, info: dict) -> None:
        if trial.directory is None:
            raise CollectError("EpisodeRecorder needs the rollout's record_dir (each trial writes its episode there)")
        self._trial, self._steps, self._chunks, self._starts = trial, [], [], []
        self._instruction = str(obs.get("instruction", ""))
        self._obs, self._perturbed, self._masked = obs, 0, 0
        self._cuts = []

    def chunk(self, chunk: Any, obs: dict, reward: float, info: dict) -> None:
        steps = info.get("steps")
        if steps is None:
            raise CollectError("the environment does not record its steps: build it with record_steps=True")
        policy = getattr(self._trial, "policy", None)
        clean = getattr(policy, "last_clean", None)
        # a chunk that faulted was not executed (the robot held): its recorded targets are the hold's
        if clean is not None and steps and info.get("fault") is None:
            executed = np.stack([s["target_poses"] for s in steps])
            wanted = clean_targets(executed, chunk, clean, self._obs)
            bits = np.asarray(clean.gripper)[: len(steps)]  # the same as executed, unless the learner drove
            steps = [
                {**s, "target_poses": w, "gripper_command": b} for s, w, b in zip(steps, wanted, bits, strict=True)
            ]
            self._perturbed += 1
            if getattr(policy, "cut_labels", False):
                # the expert's chunk is a label for the steps it ran and no further (``DaggerExpert``)
                self._cuts.append(len(self._steps) + len(steps))
            chunk = clean
        if getattr(policy, "last_masked", False):
            steps = [{**s, "masked": True} for s in steps]
            self._masked += 1
        a = chunk.to_array() if isinstance(chunk, ActionChunk) else np.asarray(chunk, dtype=float)
        self._starts.append(len(self._steps))
        self._chunks.append(a)
        self._steps.extend(steps)
        self._obs = obs

    def finish(self, record) -> dict[str, Any]:
        directory = Path(self._trial.directory)
        meta = {
            "seed": int(record.seed),
            "episode_ix": int(record.episode_ix),
            "success": bool(record.success),
            "end": str(record.end),
            "highest_stage": int(record.highest_stage),
            "completion_time": float("nan") if record.completion_time is None else float(record.completion_time),
            "sim_time": float(record.sim_time),
            "unsafe": bool(record.unsafe),
            "error": record.error,
            "n_chunks": int(record.n_chunks),
            "wall_s": float(record.wall_s),
            "instruction": self._instruction,
            "length": len(self._steps),
            "label_violations": 0,
            "perturbed_chunks": self._perturbed,
            "masked_chunks": self._masked,
        }
        if self._steps:
            arrays = episode_arrays(self._steps, self.horizon, self.spec, cuts=self._cuts)
            meta["label_violations"] = int(arrays["label_violations"].sum())
            arrays["expert_chunks"] = (
                np.stack(self._chunks) if len({c.shape for c in self._chunks}) == 1 else np.zeros((0, self.horizon, 14))
            )
            arrays["chunk_starts"] = np.asarray(self._starts, dtype=np.int64)
            np.savez(directory / EPISODE_FILE, **arrays)
        (directory / EPISODE_META).write_text(json.dumps(meta))
        self._steps, self._chunks, self._cuts = [], [], []
        return {"directory": str(directory), "length": meta["length"]}


def read_episode(directory: str | Path) -> tuple[dict[str, Any], dict[str, np.ndarray] | None]:
    """What an ``EpisodeRecorder`` wrote: ``(meta, arrays)`` (arrays None for an empty trial).

    Raises:
        CollectError: the files are missing or unreadable.
    """
    directory = Path(directory)
    try:
        meta = json.loads((directory / EPISODE_META).read_text())
        if meta["length"] == 0:
            return meta, None
        with np.load(directory / EPISODE_FILE) as data:
            return meta, {k: data[k] for k in data.files}
    except (OSError, ValueError, KeyError) as exc:
        raise CollectError(f"{directory}: the recorded episode is unreadable ({type(exc).__name__}: {exc})") from exc
