"""The dataset's features, and one trial's step records as its frames and labels.

Every executed action step (30 Hz) of a trial is one frame of the LeRobot v3.0
dataset (:func:`frame_features`; :func:`episode_arrays` builds a trial's frames
and labels, :func:`episode_buffer` hands them to the writer):

==============================  =========  ===========  ======================================================
feature                         dtype      shape        what
==============================  =========  ===========  ======================================================
observation.images.head         video      (P, P, 3)    head camera; ``left_wrist``, ``right_wrist`` alike
observation.state               float32    (25,)        q_t (23 joints, the robot's order), then the two
                                                        gripper closures [m]: what the policy's u_a takes
observation.velocity            float32    (23,)        qd_t
observation.ee_pose             float64    (2, 4, 4)    measured world tool poses E_t (left, right)
command.ee_pose                 float64    (2, 4, 4)    the step's commanded world EE targets T_t
                                                        (the expert's clean ones under ``perturb``)
command.gripper                 int64      (2,)         the step's commanded gripper bits g_t (1 = close)
action                          float32    (14,)        frame t's own action: its label's first step
                                                        (the step from E_t to T_t, and g_t)
action_chunk                    float32    (H, 14)      frame t's label chunk (``labels.chunk_labels``),
                                                        every step relative to frame t
action_chunk_is_pad             bool       (H,)         label steps past the episode's end, or on a
                                                        rehearsed miss's path and the step after
                                                        (``rehearse``)
sim_time                        float64    (1,)         the simulation time of the frame [s]
==============================  =========  ===========  ======================================================

plus the index features (``timestamp = frame_index / fps``: the action-step
clock; the retimer may stretch a chunk, so ``sim_time`` can run slower).

``action`` is what a LeRobot policy reads as one step's action; LeRobot's
``delta_timestamps`` over it gives frames t .. t+H-1's own actions, each relative to
its own frame, which is not the chunk a policy emits at t: that is ``action_chunk``.
The episodes table adds ``success`` (full success within the budget), ``seed``,
``end`` (``success``, ``unsafe``, ``budget``, ``max_chunks``, ...),
``highest_stage``, ``completion_time`` (NaN unless successful), ``sim_time``,
``unsafe`` and ``label_violations`` (label components beyond the per-step
bounds, all frames together: where a label crosses one of the expert's
re-planning joins it carries the tracking error there: 6.9 cm at one join
of four door episodes measured; ``labels.EpisodeLabels.violations``) and
``perturbed_chunks`` (chunks executed with a drift, ``perturb``; 0 for a
clean demonstration) and ``masked_chunks`` (chunks on a deliberately missed
first approach, ``rehearse``, masked out of every label). Failed
episodes are kept and flagged; loaders default to the successful ones.

Poses are kept in float64 so labels can be recomputed exactly (another delta
mode, another horizon) from ``observation.ee_pose``, ``command.*`` and the
chassis pose of q_t; the label itself is stored in float32.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from dele_wbc.actions import ARMS, COMPONENTS, ActionSpec

from ..labels import base_poses, chunk_labels
from ..lerobot_v3 import EpisodeBuffer, Feature
from .config import CAMERAS, HORIZON, CollectError

__all__ = ["EPISODE_COLUMNS", "episode_arrays", "episode_buffer", "frame_features"]


def frame_features(image_size: int, horizon: int = HORIZON) -> dict[str, Feature]:
    """The dataset's own features, the same for every task (the table in the module docstring)."""
    from dele_wbc.robot import load_robot

    joints = list(load_robot("astribot_s1").joint_names)
    components = [f"{a}_{c}" for a in ARMS for c in COMPONENTS]
    video = Feature("video", (image_size, image_size, 3))
    return {
        **{f"observation.images.{cam}": video for cam in CAMERAS},
        "observation.state": Feature(
            "float32", (len(joints) + 2,), joints + ["left_gripper_closure", "right_gripper_closure"]
        ),
        "observation.velocity": Feature("float32", (len(joints),), joints),
        "observation.ee_pose": Feature("float64", (2, 4, 4), {"arm": list(ARMS), "row": None, "col": None}),
        "command.ee_pose": Feature("float64", (2, 4, 4), {"arm": list(ARMS), "row": None, "col": None}),
        "command.gripper": Feature("int64", (2,), list(ARMS)),
        "action": Feature("float32", (14,), components),
        "action_chunk": Feature("float32", (horizon, 14), {"step": None, "component": components}),
        "action_chunk_is_pad": Feature("bool", (horizon,)),
        "sim_time": Feature("float64", (1,)),
    }


EPISODE_COLUMNS = {
    "success": "bool",
    "seed": "int64",
    "end": "string",
    "highest_stage": "int64",
    "completion_time": "float64",
    "sim_time": "float64",
    "unsafe": "bool",
    "label_violations": "int64",
    "perturbed_chunks": "int64",
    "masked_chunks": "int64",
}
"""The episodes table's extra columns."""


def episode_arrays(
    steps: list[dict], horizon: int = HORIZON, spec: ActionSpec | None = None, cuts: Sequence[int] = ()
) -> dict[str, np.ndarray]:
    """The frames and labels of one trial from the environment's step records (``info["steps"]``).

    Returns:
        ``images_<cam>`` (N, P, P, 3) uint8, ``q``, ``qd`` (N, 23),
        ``gripper`` (N, 2), ``ee_poses``, ``targets`` (N, 2, 4, 4),
        ``gripper_command`` (N, 2), ``sim_time`` (N,), and the labels
        ``action`` (N, H, 14) float64, ``action_is_pad`` (N, H), and
        ``label_violations`` (N,): components of each label beyond the per-step bounds.
        A step record with ``"masked": True`` is masked out of every label, and no label
        runs past the first of ``cuts`` after its frame (``chunk_labels``).

    Raises:
        CollectError: no steps, or steps without images.
    """
    if not steps:
        raise CollectError("the trial recorded no action step")
    obs = [s["observation"] for s in steps]
    if "images" not in obs[0]:
        raise CollectError("the step records have no images: the environment needs an image_size")
    out: dict[str, np.ndarray] = {f"images_{cam}": np.stack([o["images"][cam] for o in obs]) for cam in CAMERAS}
    out["q"] = np.stack([o["q"] for o in obs]).astype(np.float64)
    out["qd"] = np.stack([o["qd"] for o in obs]).astype(np.float64)
    out["gripper"] = np.stack([o["gripper"] for o in obs]).astype(np.float64)
    out["ee_poses"] = np.stack([o["ee_poses"] for o in obs]).astype(np.float64)
    out["targets"] = np.stack([s["target_poses"] for s in steps]).astype(np.float64)
    out["gripper_command"] = np.stack([s["gripper_command"] for s in steps]).astype(np.int64)
    out["sim_time"] = np.asarray([s["time"] for s in steps], dtype=np.float64)
    masked = np.asarray([bool(s.get("masked", False)) for s in steps])
    labels = chunk_labels(
        out["ee_poses"],
        base_poses(out["q"]),
        out["targets"],
        out["gripper_command"],
        horizon=horizon,
        spec=spec,
        masked=masked,
        cuts=cuts,
    )
    out["action"], out["action_is_pad"] = labels.actions, labels.is_pad
    out["label_violations"] = labels.violations
    return out


def episode_buffer(meta: Mapping[str, Any], arrays: Mapping[str, np.ndarray]) -> EpisodeBuffer:
    """A recorded trial as the dataset writer's episode."""
    frames = {
        "observation.state": np.concatenate([arrays["q"], arrays["gripper"]], axis=1),
        "observation.velocity": arrays["qd"],
        "observation.ee_pose": arrays["ee_poses"],
        "command.ee_pose": arrays["targets"],
        "command.gripper": arrays["gripper_command"],
        "action": arrays["action"][:, 0],
        "action_chunk": arrays["action"],
        "action_chunk_is_pad": arrays["action_is_pad"],
        "sim_time": arrays["sim_time"],
    }
    videos = {f"observation.images.{cam}": arrays[f"images_{cam}"] for cam in CAMERAS}
    return EpisodeBuffer(
        task=meta["instruction"], frames=frames, videos=videos, meta={k: meta[k] for k in EPISODE_COLUMNS}
    )
