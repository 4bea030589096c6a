"""A trained policy from raw observations: three views, q_t, the instruction -> one (H, 14) chunk.

``DelePolicy.from_checkpoint`` loads the weights, the normalisation
statistics and the frozen encoders the checkpoint names. ``predict`` then

1. encodes the instruction (once per distinct instruction: cached),
2. encodes the views (``VIEWS`` order) with the frozen vision encoder,
3. normalises q_t and the vision features with the checkpoint's statistics,
4. integrates the action velocity with Euler steps (condition K/V cached per
   chunk, the steps' time conditioning once per policy: ``StepSchedule``),
   With a ``prefix`` (real-time chunking, ``rtc``) the steps are guided
   towards the prefix, normalised as the labels are,
5. decodes: continuous dimensions unnormalised (clamped to the data's range
   when the config says so), gripper bits thresholded to exactly 0 or 1.

The result is a float64 (H, 14) array that
``dele_wbc.actions.ActionChunk.from_array`` accepts in strict mode.
``observation_state`` is the one definition of q_t as the policy sees it
(the collect step records the same).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from dele_wbc.actions import ChunkPrefix

from .checkpoint import load_checkpoint
from .config import DeleConfig
from .encoders import TextEncoder, VisionEncoder
from .errors import EncoderError
from .flow import sample_actions
from .model import DeleModel, StepSchedule
from .normalize import PolicyStats, decode_actions
from .rtc import RtcConfig, prefix_guidance

VIEWS = ("head", "left_wrist", "right_wrist")
"""Camera views in the order of the vision tokens (the door task's ``obs["images"]`` keys)."""


def observation_state(obs: Mapping[str, Any]) -> np.ndarray:
    """q_t as the policy reads it: ``obs["q"]`` (the robot's joints) then ``obs["gripper"]`` (2 openings)."""
    return np.concatenate(
        [np.asarray(obs["q"], dtype=np.float64).ravel(), np.asarray(obs["gripper"], dtype=np.float64).ravel()]
    )


def stack_views(images: Mapping[str, np.ndarray] | np.ndarray, views: int) -> np.ndarray:
    """``{view: (H, W, 3)}`` in ``VIEWS`` order, or an array (V, H, W, 3), -> (1, V, H, W, 3) uint8."""
    if isinstance(images, Mapping):
        missing = [v for v in VIEWS[:views] if v not in images]
        if missing:
            raise EncoderError(f"observation images lack the views {missing} (have {sorted(images)})")
        images = np.stack([np.asarray(images[v]) for v in VIEWS[:views]])
    arr = np.asarray(images)
    if arr.ndim != 4 or arr.shape[0] != views:
        raise EncoderError(f"expected {views} views (V, H, W, 3), got shape {arr.shape}")
    return arr[None]


@dataclass
class DelePolicy:
    """Model, statistics and frozen encoders of one checkpoint.

    Attributes:
        model: the DELE model in eval mode.
        stats: its normalisation statistics.
        vision: the frozen vision encoder the checkpoint names.
        text: the frozen text encoder, or None when every instruction used is
            already in ``instruction_cache``.
        steps: Euler steps per chunk (default the config's).
        device: where the model runs.
        noise_scale: the sampler starts from ``noise_scale * eps`` (1: the
            flow's own distribution; below 1 a lower-temperature sample).
    """

    model: DeleModel
    stats: PolicyStats
    vision: VisionEncoder
    text: TextEncoder | None = None
    steps: int | None = None
    device: torch.device = field(default_factory=lambda: torch.device("cpu"))
    noise_scale: float = 1.0
    instruction_cache: dict[str, tuple[torch.Tensor, torch.Tensor]] = field(default_factory=dict)
    _schedule: StepSchedule | None = field(default=None, repr=False)

    def step_schedule(self) -> StepSchedule:
        """The Euler steps' time conditioning, computed once (the weights are frozen here)."""
        n = self.steps or self.config.euler_steps
        if self._schedule is None or self._schedule.steps != n:
            with torch.inference_mode():
                self._schedule = self.model.step_schedule(n, next(self.model.parameters()).dtype)
        return self._schedule

    @property
    def config(self) -> DeleConfig:
        return self.model.cfg

    @classmethod
    def from_checkpoint(cls, path: str | Path, device: str = "cpu", load_text: bool = True) -> DelePolicy:
        """Load a checkpoint folder and the encoders it names.

        Raises:
            CheckpointError: the checkpoint is missing or broken.
            EncoderError: an encoder cannot be loaded.
        """
        ckpt = load_checkpoint(path)
        cfg = ckpt.config
        vision = VisionEncoder(cfg.vision_encoder, image_size=cfg.image_size, grid=cfg.vision_grid).to(device)
        text = TextEncoder(cfg.text_encoder) if load_text else None
        return cls(ckpt.build_model(device), ckpt.stats, vision, text, device=torch.device(device))

    def encode_instruction(self, instruction: str) -> tuple[torch.Tensor, torch.Tensor]:
        """(1, T, text_dim) features and (1, T) mask, computed once per instruction."""
        if instruction not in self.instruction_cache:
            if self.text is None:
                raise EncoderError(f"instruction {instruction!r} is not cached and no text encoder is loaded")
            self.instruction_cache[instruction] = self.text.encode([instruction], tokens=self.config.text_tokens)
        return self.instruction_cache[instruction]

    def predict(
        self,
        images: Mapping[str, np.ndarray] | np.ndarray,
        state: np.ndarray,
        instruction: str,
        generator: torch.Generator | None = None,
        cache: bool = True,
        prefix: ChunkPrefix | None = None,
        rtc: RtcConfig | None = None,
    ) -> np.ndarray:
        """One action chunk (H, 14) float64 for one observation (see the module docstring).

        ``prefix`` (its rows in the action layout, anchored at this observation)
        guides the sampler as ``rtc`` says (default ``RtcConfig()``); the chunk's
        first ``prefix.delay`` rows are left as sampled (the caller replaces them).
        """
        rtc = RtcConfig() if rtc is None else rtc
        vjp = prefix is not None and rtc.guidance == "vjp"
        # the backward pass of vjp guidance cannot run on tensors made in inference mode
        with torch.no_grad() if vjp else torch.inference_mode():
            return self._predict(images, state, instruction, generator, cache, prefix, rtc, vjp)

    def _predict(self, images, state, instruction, generator, cache, prefix, rtc, vjp) -> np.ndarray:
        cfg = self.config
        text, text_mask = self.encode_instruction(instruction)
        vision = self.vision(stack_views(images, cfg.views))
        dtype = next(self.model.parameters()).dtype
        vision = self.stats.vision.normalize(vision.to(self.device, dtype))
        q = torch.as_tensor(np.asarray(state, dtype=np.float64).reshape(1, -1), dtype=dtype, device=self.device)
        noise = torch.randn((1, cfg.horizon, cfg.action_dim), generator=generator, dtype=dtype)
        noise = (self.noise_scale * noise).to(self.device)
        guidance = None
        if prefix is not None:
            target = self.stats.actions.normalize(prefix.actions)
            guidance = prefix_guidance(target, prefix.delay, cfg.horizon, rtc, like=noise)
        schedule = None if not cache or (vjp and guidance is not None) else self.step_schedule()
        y = sample_actions(
            self.model,
            text.to(self.device, dtype),
            text_mask.to(self.device),
            vision,
            self.stats.state.normalize(q),
            steps=self.steps,
            cache=cache,
            noise=noise,
            schedule=schedule,
            guidance=guidance,
        )
        return decode_actions(
            y[0], self.stats.actions, cfg.gripper_dims, cfg.gripper_threshold, clamp=cfg.clamp_to_data_range
        )
