"""The DELE policy behind the evaluation's chunk interface (``dele_wbc.eval.ChunkPolicy``).

``DeleChunkPolicy`` is not privileged: ``act`` reads the observation only (the
three views, q_t with the gripper openings, the instruction) and never
``info``. Each call runs one chunk of inference (``DelePolicy.predict``: the
frozen encoders, then Euler steps with the condition cache), limits each
continuous component to the action interface's per-step bound
(``ActionSpec.max_translation``, ``max_rotation``: the output layer respects the
interface, as a squashing head would), and returns an ``ActionChunk`` that
passed strict validation. Why the limit: the expert's demonstrations carry a
few label steps past the bound (a hand that lags its commanded target by 5-7 cm
when a new chunk restarts from the measured pose), the decoder's clamp to the
data range lets them through, and a chunk carrying one fails validation and
costs a held chunk. A chunk that still does not
validate (non-finite values) is handed on as the raw array, so the environment
rejects it, holds the robot and records the fault: the control loop never dies
on it.

``act_with_prefix`` (asynchronous execution: ``dele_wbc.eval.PrefixChunkPolicy``)
samples the chunk with real-time chunking (``rtc``: guided towards the
prefix's rows) and returns it with its first ``prefix.delay`` rows set to the
prefix's, the steps the robot executes while the chunk is computed.

Determinism: the Euler sampler's noise comes from a generator seeded by
``reset(seed)``, so a trial gives the same chunks on every executor. torch runs
on ``threads`` threads (1 by default: beside the MuJoCo loop more threads only
contend with it; ``benchmarks/bench_policy.py`` measures a chunk's time).

``DEFAULT_CHECKPOINT`` is the door checkpoint committed with the package.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from dele_wbc.actions import (
    ACTION_DIM,
    ARM_DIM,
    ROTATION,
    TRANSLATION,
    ActionChunk,
    ActionSpec,
    ChunkPrefix,
    chunk_or_raw,
)

from .config import check_real
from .inference import DelePolicy, observation_state
from .rtc import RtcConfig

# the action layout's translation and rotation columns of both arms
_COLUMNS = np.arange(ACTION_DIM).reshape(-1, ARM_DIM)
_TRANSLATION = _COLUMNS[:, TRANSLATION].ravel()
_ROTATION = _COLUMNS[:, ROTATION].ravel()

DEFAULT_CHECKPOINT = Path(__file__).resolve().parent / "checkpoints" / "door"
"""The trained door checkpoint committed in the repository (``config.json``, ``model.safetensors``)."""


class DeleChunkPolicy:
    """A DELE checkpoint as a ``ChunkPolicy``; see the module docstring.

    Args:
        checkpoint: a checkpoint folder (default: the committed door checkpoint).
        device: ``"cpu"`` or ``"cuda"``.
        threads: torch CPU threads.
        steps: Euler steps per chunk (default: the checkpoint's config).
        noise_scale: scale of the sampler's starting noise (``DelePolicy.noise_scale``).
        rtc: real-time chunking's settings for ``act_with_prefix`` (an
            ``RtcConfig`` or a mapping of its fields; default ``RtcConfig()``).

    Raises:
        dele.errors.CheckpointError: the checkpoint is missing or broken (the message names the file).
        dele.errors.PolicyConfigError: a ``noise_scale`` outside [0, 1000] (negative, NaN, infinite, not a
            number), or a bad ``rtc`` field.
    """

    privileged = False

    def __init__(
        self,
        checkpoint: str | Path | None = None,
        device: str = "cpu",
        threads: int = 1,
        steps: int | None = None,
        noise_scale: float = 1.0,
        rtc: RtcConfig | Mapping[str, Any] | None = None,
    ):
        check_real("DeleChunkPolicy", "noise_scale", noise_scale, 0.0, 1e3)
        self.rtc = rtc if isinstance(rtc, RtcConfig) else RtcConfig.from_dict(rtc or {})
        torch.set_num_threads(int(threads))
        self.checkpoint = Path(checkpoint) if checkpoint is not None else DEFAULT_CHECKPOINT
        self.policy = DelePolicy.from_checkpoint(self.checkpoint, device=device)
        if steps is not None:
            self.policy.steps = int(steps)
        self.policy.noise_scale = float(noise_scale)
        self.name = f"dele[{self.checkpoint.name}]"
        self.spec = ActionSpec()
        self.faults = 0
        self.reset(0)

    def reset(self, seed: int) -> None:
        """Start a trial: the sampler's noise is seeded by ``seed``."""
        self._generator = torch.Generator().manual_seed(int(seed))

    def act(self, obs: dict, info: dict | None = None) -> ActionChunk | np.ndarray:
        """The next chunk from the observation alone (``info`` is ignored)."""
        return self._validated(self.chunk(obs["images"], observation_state(obs), obs["instruction"]))

    def act_with_prefix(self, obs: dict, info: dict | None, prefix: ChunkPrefix) -> ActionChunk | np.ndarray:
        """The next chunk, sampled with real-time chunking towards ``prefix`` (rows anchored at ``obs``);
        its first ``prefix.delay`` rows are ``prefix.actions[:prefix.delay]`` limited to the bounds."""
        return self._validated(self.chunk(obs["images"], observation_state(obs), obs["instruction"], prefix))

    def chunk(
        self,
        images: Mapping[str, np.ndarray] | np.ndarray,
        state: np.ndarray,
        instruction: str,
        prefix: ChunkPrefix | None = None,
        generator: torch.Generator | None = None,
    ) -> np.ndarray:
        """The (H, 14) float64 chunk ``act`` (no prefix) or ``act_with_prefix`` validates, its first
        ``prefix.delay`` rows the prefix's, every row limited to the interface's bounds;
        ``generator`` defaults to the one ``reset`` seeded."""
        generator = self._generator if generator is None else generator
        chunk = self.policy.predict(images, state, instruction, generator=generator, prefix=prefix, rtc=self.rtc)
        if prefix is not None:
            chunk = prefix.splice(chunk, self.spec)
        return limit_to_bounds(chunk, self.spec)

    def _validated(self, chunk: np.ndarray) -> ActionChunk | np.ndarray:
        out = chunk_or_raw(chunk, self.spec)
        self.faults += not isinstance(out, ActionChunk)
        return out


def limit_to_bounds(chunk: np.ndarray, spec: ActionSpec) -> np.ndarray:
    """``chunk`` (H, 14) with each translation component in ``[-max_translation,
    max_translation]`` and each rotation component in ``[-max_rotation, max_rotation]``
    (gripper bits untouched; NaN stays NaN, for validation to catch)."""
    out = np.array(chunk, dtype=np.float64)
    out[:, _TRANSLATION] = np.clip(out[:, _TRANSLATION], -spec.max_translation, spec.max_translation)
    out[:, _ROTATION] = np.clip(out[:, _ROTATION], -spec.max_rotation, spec.max_rotation)
    return out
