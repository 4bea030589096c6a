"""A recessed grip: a pocket in a leaf's front face beside its free edge, and the lip it leaves.

A microwave's (or a flush cupboard door's) grip is no handle but a vertical
pocket cut into the front face next to the free edge; fingers hook into it and
pull. A parallel gripper uses it the same way: one finger goes into the pocket,
the other past the free edge, and the pads squeeze the lip between them, a
strip ``lip_width`` wide and the leaf's full thickness deep.

Frame. The grip is built in a frame of the leaf's body (``pos``, ``rot``):
origin on the front face at the free edge, at the pocket's mid-height; x into
the leaf (the front face's inward normal), y along the face from the free edge
towards the hinge, z = x cross y. In that frame the section occupies
``x in [0, thickness]``, ``y in [0, lip_width + pocket_width]``,
``z in [z_low, z_high]`` (the leaf's extent about the grip), as four boxes:

- ``<name>_lip``: ``y in [0, lip_width]``, full thickness and height: what the pads squeeze;
- ``<name>_back``: the pocket's floor, ``x in [pocket_depth, thickness]``;
- ``<name>_above``, ``<name>_below``: full thickness above and below the pocket.

The rest of the leaf (towards the hinge, from ``y = lip_width +
pocket_width``) is the caller's. The site ``<name>_site`` marks the grasp
point: on the lip's mid-plane, ``grasp_depth`` behind the front face, axes
those of the grip frame (x into the leaf, the pads' approach; y across the
lip, the direction the pads close along).

A gripper open to ``2 w`` (pad faces) fits when ``pocket_width >= w -
lip_width / 2 + pad thickness`` with the grasp point centred on the lip, and
its pads reach ``pad length / 2 + grasp_depth`` behind the face: less than
``pocket_depth`` so the fingertips do not hit the pocket's floor, and less
than ``thickness`` so the outer finger clears whatever lies behind the leaf.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ...errors import ConfigError
from ..params import check_non_negative

__all__ = ["GRIP_SOLIMP", "GRIP_SOLREF", "RecessedGripParams", "add_recessed_grip"]

GRIP_FRICTION = (1.0, 0.01, 0.0001)
GRIP_SOLREF = (0.01, 1.0)  # firmer than the default, as the door's lever grip
GRIP_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)


@dataclass(frozen=True)
class RecessedGripParams:
    """Dimensions of a recessed grip [m].

    Attributes:
        lip_width: the strip between the pocket and the free edge.
        pocket_width: the pocket's width along the face.
        pocket_depth: the pocket's depth into the leaf, less than ``thickness``.
        pocket_height: the pocket's height.
        thickness: the leaf's thickness.
        grasp_depth: the grasp site behind the front face.
    """

    lip_width: float = 0.02
    pocket_width: float = 0.06
    pocket_depth: float = 0.036
    pocket_height: float = 0.12
    thickness: float = 0.045
    grasp_depth: float = 0.002

    def __post_init__(self) -> None:
        check_non_negative(self)
        if not 0.0 < self.pocket_depth < self.thickness:
            raise ConfigError(
                f"RecessedGripParams.pocket_depth = {self.pocket_depth} must lie in (0, thickness {self.thickness})"
            )
        if min(self.lip_width, self.pocket_width, self.pocket_height) <= 0.0:
            raise ConfigError("RecessedGripParams: lip_width, pocket_width and pocket_height must be > 0")

    @property
    def width(self) -> float:
        """The section's width along the face: ``lip_width + pocket_width`` [m]."""
        return self.lip_width + self.pocket_width


def add_recessed_grip(
    leaf: mujoco.MjsBody,
    name: str,
    pos,
    rot: np.ndarray,
    z_low: float,
    z_high: float,
    params: RecessedGripParams,
    density: float,
    rgba=(0.2, 0.2, 0.22, 1.0),
) -> tuple[str, ...]:
    """Add the grip section's boxes and site to ``leaf``; return the geom names.

    Args:
        pos, rot: the grip frame's origin and axes (columns) in the leaf's frame.
        z_low, z_high: the leaf's extent along the grip frame's z about the
            pocket's centre [m] (``z_low < -pocket_height / 2``, ``z_high > pocket_height / 2``).
        density: of the section's boxes [kg/m^3] (each box's mass is its volume times it).
    """
    p = params
    half = p.pocket_height / 2
    if not (z_low < -half and z_high > half):
        raise ConfigError(f"add_recessed_grip: the pocket (+-{half} m) must lie inside [{z_low}, {z_high}]")
    rot = np.asarray(rot, dtype=float)
    pos = np.asarray(pos, dtype=float)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.ravel())
    t, lw, pw = p.thickness, p.lip_width, p.pocket_width
    boxes = (
        (f"{name}_lip", (0.0, t), (0.0, lw), (z_low, z_high)),
        (f"{name}_back", (p.pocket_depth, t), (lw, lw + pw), (-half, half)),
        (f"{name}_above", (0.0, t), (lw, lw + pw), (half, z_high)),
        (f"{name}_below", (0.0, t), (lw, lw + pw), (z_low, -half)),
    )
    names = []
    for geom_name, xs, ys, zs in boxes:
        lo = np.array([xs[0], ys[0], zs[0]])
        hi = np.array([xs[1], ys[1], zs[1]])
        size = (hi - lo) / 2
        leaf.add_geom(
            name=geom_name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=(pos + rot @ ((lo + hi) / 2)).tolist(),
            quat=list(quat),
            size=size.tolist(),
            mass=float(density * 8 * np.prod(size)),
            rgba=list(rgba),
            friction=list(GRIP_FRICTION),
            solref=list(GRIP_SOLREF),
            solimp=list(GRIP_SOLIMP),
            condim=4,
        )
        names.append(geom_name)
    leaf.add_site(
        name=f"{name}_site",
        pos=(pos + rot @ np.array([p.grasp_depth, lw / 2, 0.0])).tolist(),
        quat=list(quat),
        size=[0.005, 0.0, 0.0],
        rgba=[0.9, 0.1, 0.1, 0.5],
        group=4,
    )
    return tuple(names)
