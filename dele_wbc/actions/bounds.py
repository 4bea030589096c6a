"""The spec's per-step bounds: finding violations and clipping to them.

Each step's translation components are bounded by ``max_translation`` [m] and
its Euler components by ``max_rotation`` [rad], per arm. In ``INCREMENTAL`` and
``EE_FRAME`` mode the bound applies to the delta itself. In ``CHUNK_RELATIVE``
mode every offset is relative to the chunk start, so the bound applies to the
change between consecutive offsets (step 0 against the zero offset)::

    dp_k - dp_{k-1},    euler(R(d_k) R(d_{k-1})^T)

which is the incremental delta of the same motion. Clipping there rate-limits:
each offset moves from the previous *clipped* offset toward its requested value
by at most the bound.

Values within 1e-12 of a bound are not flagged (round-off only). The
functions here are private to the package: ``ActionChunk.from_array`` rejects
or clips with them and ``ActionChunk.violations`` lists them.
"""

from __future__ import annotations

import numpy as np

from ._read import _describe
from .euler import euler_to_matrix, matrix_to_euler
from .layout import ARMS, COMPONENTS, ROTATION, TRANSLATION
from .spec import ActionSpec, DeltaMode

# Values within this much of a bound are not flagged: the chunk-relative step
# changes are recomputed through rotation matrices and carry ~1e-16 round-off.
_BOUND_SLACK = 1e-12


def _unit(component: int) -> str:
    return "m" if component < 3 else "rad"


def _bounds(spec: ActionSpec) -> np.ndarray:
    return np.array([spec.max_translation] * 3 + [spec.max_rotation] * 3)


def _step_changes(deltas: np.ndarray) -> np.ndarray:
    """Chunk-relative offsets -> per-step changes (H, 2, 6), as incremental deltas."""
    changes = np.empty_like(deltas)
    previous = np.concatenate([np.zeros((1,) + deltas.shape[1:]), deltas[:-1]])
    changes[..., TRANSLATION] = deltas[..., TRANSLATION] - previous[..., TRANSLATION]
    R = euler_to_matrix(deltas[..., ROTATION])
    R_prev = euler_to_matrix(previous[..., ROTATION])
    changes[..., ROTATION] = matrix_to_euler(R @ np.swapaxes(R_prev, -1, -2))
    return changes


def _violation_text(k: int, arm: int, c: int, value: float, bound: float, mode: DeltaMode) -> str:
    where = f"step {k}, {ARMS[arm]} arm, {COMPONENTS[c]}"
    if mode is DeltaMode.CHUNK_RELATIVE:
        since = "the chunk start" if k == 0 else f"step {k - 1}"
        return (
            f"{where} changes by {_describe(value)} since {since}, exceeding the bound "
            f"{bound:.6g} {_unit(c)} (chunk_relative: bounds apply to step-to-step changes)"
        )
    return f"{where} = {_describe(value)} exceeds the bound {bound:.6g} {_unit(c)}"


def _find_violations(deltas: np.ndarray, spec: ActionSpec) -> list[str]:
    bounds = _bounds(spec)
    with np.errstate(all="ignore"):
        per_step = _step_changes(deltas) if spec.delta_mode is DeltaMode.CHUNK_RELATIVE else deltas
        mask = ~(np.abs(per_step) <= bounds + _BOUND_SLACK)  # NaN counts as a violation
    return [
        _violation_text(k, arm, c, float(per_step[k, arm, c]), bounds[c], spec.delta_mode)
        for k, arm, c in np.argwhere(mask)
    ]


def _clip_text(k: int, arm: int, c: int, old: float, new: float, mode: DeltaMode) -> str:
    what = "change" if mode is DeltaMode.CHUNK_RELATIVE else "="
    return f"step {k}, {ARMS[arm]} arm, {COMPONENTS[c]} {what} {_describe(old)} clipped to {_describe(new)} {_unit(c)}"


def _clip(deltas: np.ndarray, spec: ActionSpec) -> tuple[np.ndarray, list[str]]:
    bounds = _bounds(spec)
    limit = bounds + _BOUND_SLACK
    reports: list[str] = []
    if spec.delta_mode is not DeltaMode.CHUNK_RELATIVE:
        clipped = np.clip(deltas, -bounds, bounds)
        for k, arm, c in np.argwhere(np.abs(deltas) > limit):
            reports.append(_clip_text(k, arm, c, deltas[k, arm, c], clipped[k, arm, c], spec.delta_mode))
        return np.where(np.abs(deltas) > limit, clipped, deltas), reports
    # Chunk-relative: rate-limit each offset against the previous *clipped* one,
    # which is sequential, hence the loop.
    out = deltas.copy()
    prev_t = np.zeros((2, 3))
    prev_R = np.broadcast_to(np.eye(3), (2, 3, 3))
    for k in range(deltas.shape[0]):
        R_k = euler_to_matrix(deltas[k, :, ROTATION])
        change = np.concatenate(
            [
                deltas[k, :, TRANSLATION] - prev_t,
                matrix_to_euler(R_k @ np.swapaxes(prev_R, -1, -2)),
            ],
            axis=-1,
        )
        over = np.abs(change) > limit
        if over.any():
            limited = np.where(over, np.clip(change, -bounds, bounds), change)
            for arm, c in np.argwhere(over):
                reports.append(_clip_text(k, arm, c, change[arm, c], limited[arm, c], spec.delta_mode))
            out[k, :, TRANSLATION] = prev_t + limited[:, TRANSLATION]
            R_k = euler_to_matrix(limited[:, ROTATION]) @ prev_R
            out[k, :, ROTATION] = matrix_to_euler(R_k)
            R_k = euler_to_matrix(out[k, :, ROTATION])  # what later steps will see
        prev_t = out[k, :, TRANSLATION]
        prev_R = R_k
    return out, reports
