"""Per-dimension normalisation statistics and the action decoding.

``Normalizer`` maps ``x`` to ``y = (x - mean) / s`` per dimension, with
``s = std`` where ``std > eps`` and ``s = 1`` otherwise (a constant dimension
becomes 0, never a division by zero); dimensions listed in ``identity`` pass
unchanged (the gripper bits, which are 0/1 and thresholded at the output).
``unnormalize`` is the inverse, ``x = y * s + mean``.

``PolicyStats`` bundles the three normalisers a policy uses (actions, q_t,
the vision features per channel) and is stored in the checkpoint's JSON.
``decode_actions`` turns the model's normalised output into the (H, 14)
chunk ``dele_wbc.actions.ActionChunk.from_array`` reads: continuous dimensions
unnormalised (and optionally clamped to the data's [min, max]), gripper
dimensions thresholded to exactly 0.0 or 1.0.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from .errors import DatasetError


def _vector(value: Any, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim != 1 or arr.size == 0:
        raise DatasetError(f"normalisation statistic {name!r} must be a non-empty vector, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise DatasetError(f"normalisation statistic {name!r} has non-finite entries")
    return arr


@dataclass(frozen=True, eq=False)
class Normalizer:
    """Per-dimension statistics of one feature and the affine map they define.

    Attributes:
        mean, std, min, max: (D,) float64 statistics over the data.
        count: samples the statistics were computed from.
        identity: dimensions left unnormalised.
        eps: std at or below this counts as a constant dimension (scale 1).
    """

    mean: np.ndarray
    std: np.ndarray
    min: np.ndarray
    max: np.ndarray
    count: int = 0
    identity: tuple[int, ...] = ()
    eps: float = 1e-8
    scale: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        arrays = {name: _vector(getattr(self, name), name) for name in ("mean", "std", "min", "max")}
        dims = {a.shape[0] for a in arrays.values()}
        if len(dims) != 1:
            raise DatasetError(
                f"normalisation statistics disagree in size: { {k: v.shape[0] for k, v in arrays.items()} }"
            )
        (dim,) = dims
        identity = tuple(int(i) for i in self.identity)
        if any(not 0 <= i < dim for i in identity):
            raise DatasetError(f"identity dimensions {identity} out of range for {dim} dimensions")
        for name, arr in arrays.items():
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "identity", identity)
        scale = np.where(arrays["std"] > self.eps, arrays["std"], 1.0)
        center = arrays["mean"].copy()
        scale[list(identity)] = 1.0
        center[list(identity)] = 0.0
        scale.setflags(write=False)
        object.__setattr__(self, "scale", scale)
        object.__setattr__(self, "_center", center)

    @property
    def dim(self) -> int:
        return int(self.mean.shape[0])

    @classmethod
    def from_data(cls, x: Any, mask: Any = None, identity: tuple[int, ...] = (), eps: float = 1e-8) -> Normalizer:
        """Statistics of ``x`` (..., D) over all leading axes, where ``mask`` (...) is True.

        Raises:
            DatasetError: no valid sample, or non-finite data.
        """
        arr = np.asarray(x, dtype=np.float64)
        if arr.ndim < 1:
            raise DatasetError("normalisation data must have a feature axis")
        flat = arr.reshape(-1, arr.shape[-1])
        if mask is not None:
            m = np.asarray(mask, dtype=bool).reshape(-1)
            if m.shape[0] != flat.shape[0]:
                raise DatasetError(f"mask has {m.shape[0]} entries for {flat.shape[0]} samples")
            flat = flat[m]
        if flat.shape[0] == 0:
            raise DatasetError("no valid samples to compute normalisation statistics from")
        if not np.all(np.isfinite(flat)):
            raise DatasetError("normalisation data has non-finite values")
        return cls(
            mean=flat.mean(0),
            std=flat.std(0),
            min=flat.min(0),
            max=flat.max(0),
            count=int(flat.shape[0]),
            identity=tuple(identity),
            eps=eps,
        )

    def _params(self, x: Any) -> tuple[Any, Any]:
        center = self._center  # type: ignore[attr-defined]
        if isinstance(x, torch.Tensor):
            return (
                torch.tensor(center, dtype=x.dtype, device=x.device),
                torch.tensor(self.scale, dtype=x.dtype, device=x.device),
            )
        return center, self.scale

    def _check(self, x: Any) -> None:
        if x.shape[-1] != self.dim:
            raise DatasetError(f"feature has {x.shape[-1]} dimensions, the statistics {self.dim}")

    def normalize(self, x: Any) -> Any:
        """``(x - mean) / s`` per dimension (identity dimensions unchanged); torch or numpy."""
        x = x if isinstance(x, torch.Tensor) else np.asarray(x, dtype=np.float64)
        self._check(x)
        center, scale = self._params(x)
        return (x - center) / scale

    def unnormalize(self, y: Any) -> Any:
        """``y * s + mean``, the inverse of ``normalize``."""
        y = y if isinstance(y, torch.Tensor) else np.asarray(y, dtype=np.float64)
        self._check(y)
        center, scale = self._params(y)
        return y * scale + center

    def to_dict(self) -> dict[str, Any]:
        return {
            "mean": self.mean.tolist(),
            "std": self.std.tolist(),
            "min": self.min.tolist(),
            "max": self.max.tolist(),
            "count": self.count,
            "identity": list(self.identity),
            "eps": self.eps,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Normalizer:
        try:
            return cls(
                mean=data["mean"],
                std=data["std"],
                min=data["min"],
                max=data["max"],
                count=int(data.get("count", 0)),
                identity=tuple(data.get("identity", ())),
                eps=float(data.get("eps", 1e-8)),
            )
        except (KeyError, TypeError) as exc:
            raise DatasetError(f"normalisation statistics are incomplete ({type(exc).__name__}: {exc})") from exc


@dataclass(frozen=True, eq=False)
class PolicyStats:
    """The normalisers of a policy: ``actions`` (gripper dims identity), ``state`` (q_t), ``vision`` (per channel)."""

    actions: Normalizer
    state: Normalizer
    vision: Normalizer

    def to_dict(self) -> dict[str, Any]:
        return {"actions": self.actions.to_dict(), "state": self.state.to_dict(), "vision": self.vision.to_dict()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PolicyStats:
        if not isinstance(data, dict) or set(data) != {"actions", "state", "vision"}:
            raise DatasetError("policy statistics need exactly the keys 'actions', 'state' and 'vision'")
        return cls(**{k: Normalizer.from_dict(v) for k, v in data.items()})


def decode_actions(
    y: torch.Tensor | np.ndarray,
    stats: Normalizer,
    gripper_dims: tuple[int, ...],
    threshold: float = 0.5,
    clamp: bool = True,
) -> np.ndarray:
    """Normalised model output (..., H, A) -> float64 actions with gripper bits in {0.0, 1.0}.

    Continuous dimensions are unnormalised and, with ``clamp``, clipped to the
    data's [min, max]; gripper dimensions become ``1.0`` where the output is
    ``>= threshold`` and ``0.0`` elsewhere.
    """
    arr = y.detach().cpu().double().numpy() if isinstance(y, torch.Tensor) else np.asarray(y, dtype=np.float64)
    out = np.asarray(stats.unnormalize(arr), dtype=np.float64)
    if clamp:
        out = np.clip(out, stats.min, stats.max)
    dims = list(gripper_dims)
    out[..., dims] = (arr[..., dims] >= threshold).astype(np.float64)
    return out
