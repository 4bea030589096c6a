"""Real-time chunking (RTC) in the Euler sampler: the next chunk joins the one still running.

While chunk k executes, chunk k+1 is sampled from an observation taken before
k ends. The policy is told the ``m`` rows of chunk k that were not executed at
that observation, ``Y`` (re-anchored at the observation, normalised as the
labels are: ``PolicyStats.actions``), and the delay ``d``: the number of
those rows that will still run before chunk k+1 takes over. Following Black,
Galliker and Levine (2025), the sampler guides the new chunk towards ``Y``
with a soft mask over the chunk's ``H`` steps::

    W_i = 1                                  i < d
    W_i = c_i (e^{c_i} - 1) / (e - 1)        d <= i < E,   c_i = (E - i) / (E - d + 1)
    W_i = 0                                  i >= E

with ``E = H - s`` the end of the soft region (``s``: the execution horizon,
the steps executed between requests; by default ``E = m``, the prefix's
length, as no target exists past it). ``schedule="linear"`` drops the factor
``(e^{c_i} - 1) / (e - 1)`` (``W_i = c_i``); ``"ones"`` keeps 1 up to ``E``;
``"zeros"`` keeps only the first ``d``. When ``E < d`` the ones stop at ``E``.

Each Euler step (tau from 0, noise, to 1, data; ``A^tau`` the current
sample, ``v = u_a(A^tau, tau)``, ``n`` steps) becomes::

    A1 = A^tau + (1 - tau) v                       the step's estimate of the clean chunk
    g  = J^T ((Y - A1) * W)                        J = dA1 / dA^tau
    w  = min(beta, (1 - tau) / tau * (tau^2 + (1 - tau)^2) / (1 - tau)^2)    (beta at tau = 0)
    A^tau <- A^tau + (v + w g) / n

``guidance="vjp"`` computes ``J^T`` with a backward pass through the model
(the paper's pseudo-inverse guidance); ``guidance="identity"`` (the default,
as LeRobot's RTC does) takes ``J = I``, so ``g`` is the weighted error
itself and no backward pass runs. With ``beta = 0`` every step is the
unguided one, bit for bit. After decoding, the chunk's first ``d`` rows are
replaced by the prefix's: those steps are the ones the robot executes
during the delay (``DeleChunkPolicy.act_with_prefix``).

Errors: ``PolicyConfigError`` for a bad ``RtcConfig`` field.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np
import torch
from torch import Tensor

from .config import check_real
from .errors import PolicyConfigError

SCHEDULES = ("exp", "linear", "ones", "zeros")
"""Soft-mask schedules (see the module docstring); ``"exp"`` is the paper's."""
GUIDANCE = ("identity", "vjp")
"""How the error is carried back to the sample: ``J = I`` (no backward pass) or a vector-Jacobian product."""


@dataclass(frozen=True)
class RtcConfig:
    """Real-time chunking's settings.

    Attributes:
        beta: the largest guidance weight, in [0, 1000] (0: no guidance; the paper clips at
            5, and 1 is what the door checkpoint's validation chose, ``docs/serving.md``).
        schedule: the soft mask's decay, one of ``SCHEDULES``.
        execution_horizon: ``s``, the soft region ends at ``H - s`` (and never
            past the prefix); None: it ends where the prefix ends.
        guidance: one of ``GUIDANCE``.

    Raises:
        PolicyConfigError: a field outside its range, naming it.
    """

    beta: float = 1.0
    schedule: str = "exp"
    execution_horizon: int | None = None
    guidance: str = "identity"

    def __post_init__(self) -> None:
        object.__setattr__(self, "beta", check_real("RtcConfig", "beta", self.beta, 0.0, 1e3))
        if self.schedule not in SCHEDULES:
            raise PolicyConfigError(f"RtcConfig.schedule must be one of {SCHEDULES}, got {self.schedule!r}")
        if self.guidance not in GUIDANCE:
            raise PolicyConfigError(f"RtcConfig.guidance must be one of {GUIDANCE}, got {self.guidance!r}")
        s = self.execution_horizon
        if s is not None and (isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0):
            raise PolicyConfigError(f"RtcConfig.execution_horizon must be None or an int >= 0, got {s!r}")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RtcConfig:
        """An ``RtcConfig`` from a mapping of its fields (an unknown key is a ``PolicyConfigError``)."""
        if not isinstance(data, Mapping):
            raise PolicyConfigError(f"RtcConfig must be read from a mapping, got {type(data).__name__}")
        unknown = sorted(set(data) - {f.name for f in fields(cls)})
        if unknown:
            raise PolicyConfigError(f"RtcConfig has no fields {unknown}")
        return cls(**data)


def soft_mask(delay: int, end: int, horizon: int, schedule: str = "exp") -> np.ndarray:
    """The weights ``W`` (horizon,) of the module docstring, float64, for ``d = delay``, ``E = end``."""
    if schedule not in SCHEDULES:
        raise PolicyConfigError(f"schedule must be one of {SCHEDULES}, got {schedule!r}")
    end = min(max(int(end), 0), horizon)
    start = min(max(int(delay), 0), end)
    i = np.arange(horizon, dtype=np.float64)
    w = np.zeros(horizon)
    w[:start] = 1.0
    soft = (i >= start) & (i < end)
    if schedule == "zeros":
        return w
    if schedule == "ones":
        w[soft] = 1.0
        return w
    c = (end - i[soft]) / (end - start + 1)
    w[soft] = c * np.expm1(c) / (math.e - 1.0) if schedule == "exp" else c
    return w


def guidance_weight(tau: float, beta: float) -> float:
    """``min(beta, (1 - tau) / tau * (tau^2 + (1 - tau)^2) / (1 - tau)^2)``; ``beta`` at tau = 0, 0 at beta = 0."""
    if beta == 0.0:
        return 0.0
    if tau <= 0.0:
        return float(beta)
    if tau >= 1.0:
        return 0.0
    w = (1.0 - tau) / tau * (tau**2 + (1.0 - tau) ** 2) / (1.0 - tau) ** 2
    return float(min(beta, w))


@dataclass(frozen=True, eq=False)
class PrefixGuidance:
    """The guidance of one chunk: target, weights and settings (see the module docstring).

    Attributes:
        target: (1, H, A) ``Y`` in the model's normalised action space, padded
            past the prefix with its last row (the weights are 0 there).
        weights: (1, H, 1) ``W``.
        beta: the largest guidance weight.
        vjp: carry the error back through the model (True) or take ``J = I``.
    """

    target: Tensor
    weights: Tensor
    beta: float
    vjp: bool = False

    def velocity(self, velocity: Callable[[Tensor], Tensor], x: Tensor, tau: float) -> Tensor:
        """``v + w g`` at ``x`` and flow time ``tau``; ``velocity(x)`` is the model's ``u_a``."""
        w = guidance_weight(tau, self.beta)
        if not self.vjp:
            v = velocity(x)
            error = (self.target - (x + (1.0 - tau) * v)) * self.weights
            return v + w * error
        with torch.enable_grad():
            x = x.detach().requires_grad_(True)
            v = velocity(x)
            estimate = x + (1.0 - tau) * v
            error = ((self.target - estimate) * self.weights).detach()
            (correction,) = torch.autograd.grad(estimate, x, error)
        return v.detach() + w * correction


def prefix_guidance(
    target: Tensor | np.ndarray, delay: int, horizon: int, config: RtcConfig, like: Tensor
) -> PrefixGuidance | None:
    """The ``PrefixGuidance`` of a normalised prefix ``target`` (m, A); None when nothing guides
    (an empty prefix, ``beta = 0`` or all weights 0: the sampler is then the unguided one).

    Args:
        delay: ``d``, ``0 <= d <= m``.
        horizon: ``H``, the model's chunk length (a longer prefix is cut to it).
        like: a tensor of the sampler's dtype and device.
    """
    y = torch.as_tensor(np.asarray(target, dtype=np.float64), dtype=like.dtype)[:horizon]
    m = int(y.shape[0])
    if m == 0 or config.beta == 0.0:
        return None
    end = m if config.execution_horizon is None else min(m, horizon - int(config.execution_horizon))
    weights = soft_mask(min(int(delay), m), end, horizon, config.schedule)
    if not weights.any():
        return None
    padded = torch.cat([y, y[-1:].expand(horizon - m, -1)]) if m < horizon else y
    return PrefixGuidance(
        padded[None].to(like.device),
        torch.as_tensor(weights, dtype=like.dtype, device=like.device)[None, :, None],
        config.beta,
        vjp=config.guidance == "vjp",
    )
