"""The spaces of every task environment: the chunk's real bounds and the observation's keys.

The action space is the (H, 14) box a chunk must lie in (:func:`action_bounds`); the
observation space declares every key ``TaskEnv`` observes (:func:`observation_space`),
images and the instruction included, so gymnasium's ``check_env`` holds.
"""

from __future__ import annotations

import string
from collections.abc import Mapping

import gymnasium as gym
import numpy as np

from ..actions import ACTION_DIM, ARM_DIM, GRIPPER, ROTATION, TRANSLATION, ActionSpec, DeltaMode
from ..robot import RobotModel

__all__ = ["CAMERA_KEYS", "INSTRUCTION_CHARSET", "INSTRUCTION_MAX_LENGTH", "action_bounds", "observation_space"]

CAMERA_KEYS = ("head", "left_wrist", "right_wrist")
"""The policy's cameras, by role (``RobotModel.camera(role)``), in observation order."""

INSTRUCTION_CHARSET = string.ascii_letters + string.digits + string.punctuation + " "
INSTRUCTION_MAX_LENGTH = 256


def action_bounds(spec: ActionSpec, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """(H, 14) lower and upper bounds of a chunk under ``spec``.

    Per step and arm: translation ``+-max_translation``, Euler ``+-max_rotation``,
    gripper ``[0, 1]``. In ``CHUNK_RELATIVE`` mode step k is an offset from the
    chunk start, so its bound is ``(k + 1)`` steps' (rotations at most pi).
    """
    steps = np.arange(1, horizon + 1, dtype=float)[:, None]
    if spec.delta_mode is not DeltaMode.CHUNK_RELATIVE:
        steps = np.ones_like(steps)
    high = np.empty((horizon, 2, ARM_DIM))
    with np.errstate(invalid="ignore"):
        high[..., TRANSLATION] = (steps * spec.max_translation)[..., None]
    high[..., ROTATION] = np.minimum(steps * spec.max_rotation, np.pi)[..., None]
    high[..., GRIPPER] = 1.0
    low = -high
    low[..., GRIPPER] = 0.0
    return low.reshape(horizon, ACTION_DIM), high.reshape(horizon, ACTION_DIM)


def observation_space(
    robot: RobotModel, image_size: tuple[int, int] | None, extra_spaces: Mapping[str, gym.Space]
) -> gym.spaces.Dict:
    """State, instruction, the three views at ``image_size`` (none when None) and the task's extras."""
    nq = robot.nq
    stroke = robot.gripper_stroke
    spaces: dict[str, gym.Space] = {
        "q": gym.spaces.Box(-np.inf, np.inf, shape=(nq,), dtype=np.float64),
        "qd": gym.spaces.Box(-np.inf, np.inf, shape=(nq,), dtype=np.float64),
        "ee_poses": gym.spaces.Box(-np.inf, np.inf, shape=(2, 4, 4), dtype=np.float64),
        # the fingers' travel, with 5 mm for the soft travel stops
        "gripper": gym.spaces.Box(-0.005, stroke + 0.005, shape=(2,), dtype=np.float64),
        "instruction": gym.spaces.Text(INSTRUCTION_MAX_LENGTH, min_length=0, charset=INSTRUCTION_CHARSET),
    }
    if image_size is not None:
        image = gym.spaces.Box(0, 255, shape=(*image_size, 3), dtype=np.uint8)
        spaces["images"] = gym.spaces.Dict({key: image for key in CAMERA_KEYS})
    spaces.update(extra_spaces)
    return gym.spaces.Dict(spaces)
