"""Training labels of a demonstration: the chunk a policy would have had to emit at each frame.

An episode of N frames (one per executed action step, 30 Hz) records at frame
t the measured EE poses ``E_t`` (2, 4, 4, world), the chassis pose ``B_t``
(from q_t: ``dele_wbc.controller.chassis_pose(q_t[:3])``), and the step's
command: the EE targets ``T_t`` (2, 4, 4, world) and gripper bits ``g_t`` (2,).
The label of frame t is the chunk that, emitted at t from the state at t in
the dataset's delta mode (``dele_wbc.actions.ActionSpec.delta_mode``),
reproduces the next H commanded targets::

    k_j   = min(t + j, N - 1)                                  j = 0 .. H-1
    A_t   = chunk_from_poses([E_t, T_{k_0}, ..., T_{k_{H-1}}], B_t, [g_{k_0}, ..., g_{k_{H-1}}])
    pad_t[j] = (t + j > N - 1)

so ``chunk_to_targets(A_t, ChunkAnchor(E_t, B_t))[j] = T_{t+j}`` for every
unpadded step j (to round-off), and steps past the episode's end hold the last
target ``T_{N-1}`` and the last bits ``g_{N-1}``: in the incremental and
EE-frame modes a padded step's pose delta is set to exactly zero (a zero in
normalised space would decode to the data mean instead), in the
chunk-relative mode it repeats the last real offset exactly. ``pad_t`` masks those
steps out of the loss.

Steps that must never be asked for (``masked``: a recovery demonstration's
deliberately missed approach, ``dele.collect.rehearse``) are masked the same
way in every label that contains them, with the step after each (in the
incremental mode a step's delta is taken from the target before it)::

    pad_t[j] |= masked[k_j] or (j > 0 and masked[k_{j-1}])

Their deltas stay what was commanded.

A label may also end early, at a cut: no label runs past the first cut ``c``
after its frame (a DAgger collection cuts at the end of each chunk the learner
drove, ``dele.collect.dagger``: past it the robot went where the learner took
it, and the next plan starts from there)::

    e_t = min({c in cuts : c > t} | {N})
    k_j = min(t + j, e_t - 1),   pad_t[j] |= (t + j > e_t - 1)

with the steps past the cut held, as past the episode's end.

Frame t's first steps are the expert's own chunk where t is a chunk start
(the expert's chunk is anchored at the same measured state); elsewhere the
label runs across the expert's re-planning boundaries, as a policy that
re-plans at any step must.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from dele_wbc.actions import ActionChunk, ActionSpec, ChunkAnchor, DeltaMode, chunk_from_poses
from dele_wbc.controller import chassis_pose

from .errors import DatasetError

__all__ = ["EpisodeLabels", "base_poses", "chunk_labels", "label_targets"]


@dataclass(frozen=True)
class EpisodeLabels:
    """The label chunks of one episode.

    Attributes:
        actions: (N, H, 14) float64, frame t's chunk in the policy layout
            ``[left: dx dy dz droll dpitch dyaw g, right: same]``.
        is_pad: (N, H) bool, True for steps past the episode's end or masked.
        violations: (N,) int, components of frame t's chunk beyond the spec's
            per-step bounds (``ActionChunk.violations``; a policy emitting that
            chunk in strict mode would be rejected). The expert's own chunks keep
            the bounds, but a label that crosses one of its re-planning joins
            carries the jump from the old chunk's last command to the new chunk's
            first, which is the tracking error at the join.
        spec: the ``ActionSpec`` whose ``delta_mode`` the deltas follow.
    """

    actions: np.ndarray
    is_pad: np.ndarray
    violations: np.ndarray
    spec: ActionSpec

    @property
    def horizon(self) -> int:
        return int(self.actions.shape[1])


def base_poses(q: np.ndarray) -> np.ndarray:
    """World chassis poses (N, 4, 4) from joint positions (N, >= 3) ordered x, y, yaw first."""
    q = np.asarray(q, dtype=float)
    return np.stack([chassis_pose(row[:3]) for row in q])


def _check(name: str, arr: np.ndarray, shape: tuple[int, ...]) -> None:
    if arr.shape != shape:
        raise DatasetError(f"chunk_labels: {name} has shape {arr.shape}, expected {shape}")
    if not np.all(np.isfinite(arr)):
        raise DatasetError(f"chunk_labels: {name} has non-finite values")


def chunk_labels(
    ee_poses: np.ndarray,
    base: np.ndarray,
    targets: np.ndarray,
    gripper: np.ndarray,
    horizon: int = 60,
    spec: ActionSpec | None = None,
    masked: np.ndarray | None = None,
    cuts: Sequence[int] = (),
) -> EpisodeLabels:
    """Frame t's label chunk for every frame of an episode (see the module docstring).

    Args:
        ee_poses: (N, 2, 4, 4) measured world EE poses ``E_t``.
        base: (N, 4, 4) world chassis poses ``B_t`` (``base_poses(q)``).
        targets: (N, 2, 4, 4) commanded world EE targets ``T_t`` of each step.
        gripper: (N, 2) commanded gripper bits ``g_t`` (0 open, 1 close).
        horizon: H, steps per chunk.
        spec: ``ActionSpec()`` if None; its ``delta_mode`` selects the deltas.
        masked: (N,) bool, steps that are no label (None: none).
        cuts: frames in 1 .. N that no earlier frame's label runs past (the module docstring).

    Raises:
        DatasetError: shapes that do not agree, non-finite values, bits not 0/1,
            cuts outside 1 .. N, or poses that ``chunk_from_poses`` rejects
            (the message names the frame).
    """
    spec = ActionSpec() if spec is None else spec
    ee_poses, base = np.asarray(ee_poses, dtype=float), np.asarray(base, dtype=float)
    targets, gripper = np.asarray(targets, dtype=float), np.asarray(gripper, dtype=float)
    if isinstance(horizon, bool) or not isinstance(horizon, (int, np.integer)) or horizon < 1:
        raise DatasetError(f"chunk_labels: horizon must be an int >= 1, got {horizon!r}")
    n = ee_poses.shape[0] if ee_poses.ndim else 0
    if n < 1:
        raise DatasetError("chunk_labels: the episode has no frames")
    _check("ee_poses", ee_poses, (n, 2, 4, 4))
    _check("base", base, (n, 4, 4))
    _check("targets", targets, (n, 2, 4, 4))
    _check("gripper", gripper, (n, 2))
    if not np.all((gripper == 0) | (gripper == 1)):
        raise DatasetError("chunk_labels: gripper commands must be 0 or 1")
    masked = np.zeros(n, dtype=bool) if masked is None else np.asarray(masked)
    if masked.shape != (n,) or masked.dtype != bool:
        raise DatasetError(f"chunk_labels: masked must be ({n},) bool, got {masked.shape} {masked.dtype}")
    ends = _label_ends(cuts, n)
    j = np.arange(horizon)
    actions = np.empty((n, horizon, 14))
    is_pad = np.empty((n, horizon), dtype=bool)
    violations = np.zeros(n, dtype=np.int64)
    for t in range(n):
        end = ends[t]
        k = np.minimum(t + j, end - 1)
        is_pad[t] = (t + j > end - 1) | masked[k] | np.concatenate([[False], masked[k[:-1]]])
        first = end - t  # the first held step
        poses = np.concatenate([ee_poses[t][None], targets[k]], axis=0)
        try:
            chunk = chunk_from_poses(poses, base[t], gripper[k], spec)
        except ValueError as exc:  # ActionError: a pose that is not rigid
            raise DatasetError(f"chunk_labels: frame {t}: {exc}") from exc
        actions[t] = chunk.to_array()
        violations[t] = len(chunk.violations())
        if first < horizon:
            _hold_padding(actions[t], first, spec)
    return EpisodeLabels(actions=actions, is_pad=is_pad, violations=violations, spec=spec)


_POSE_COLUMNS = [c for c in range(14) if c % 7 != 6]


def _hold_padding(row: np.ndarray, first: int, spec: ActionSpec) -> None:
    """Steps from ``first`` on hold the last target: their delta exactly zero (incremental,
    EE-frame) or the last offset (chunk-relative), not chunk_from_poses's ~1e-17 of round-off."""
    row[first:, _POSE_COLUMNS] = row[first - 1, _POSE_COLUMNS] if spec.delta_mode is DeltaMode.CHUNK_RELATIVE else 0.0


def _label_ends(cuts: Sequence[int], n: int) -> np.ndarray:
    """(N,) ``e_t``: one past the last step frame t's label may use (the module docstring)."""
    ends = np.full(n, n, dtype=np.int64)
    for c in cuts:
        if isinstance(c, bool) or not isinstance(c, (int, np.integer)) or not 1 <= c <= n:
            raise DatasetError(f"chunk_labels: cut {c!r} is not a frame in 1 .. {n}")
        ends[:c] = np.minimum(ends[:c], c)
    return ends


def label_targets(
    action: np.ndarray, ee_pose: np.ndarray, base_pose: np.ndarray, spec: ActionSpec | None = None
) -> np.ndarray:
    """World EE targets (H, 2, 4, 4) of a label chunk emitted from ``(ee_pose, base_pose)``.

    The inverse of ``chunk_labels`` for one frame: ``label_targets(A_t, E_t, B_t)[j]
    = T_{t+j}`` on unpadded steps. Bounds are not checked (a demonstration's
    motion is what it is).
    """
    spec = ActionSpec() if spec is None else spec
    a = np.asarray(action, dtype=float).reshape(-1, 2, 7)
    chunk = ActionChunk(deltas=a[..., :6], gripper=a[..., 6], spec=spec)
    return chunk.to_targets(ChunkAnchor(ee_poses=ee_pose, base_pose=base_pose))
