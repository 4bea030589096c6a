"""A pull handle: a straight bar on two posts, standing off a leaf's face.

The refrigerator's vertical pull bar, and any appliance's bar handle. Built in
the leaf body's frame from three numbers of the leaf (where the bar's middle
sits on the face, the face's outward normal ``n`` and the bar's direction
``a``, perpendicular to ``n``):

- the grip ``<name>_bar``: a capsule of ``radius`` and straight length
  ``length`` along ``a``, its axis ``standoff`` off the face along ``n``; a hand
  closes on it across ``a``. Stiff contact (``solref``, ``solimp``) and firm
  friction (``friction``, condim 4: torsional friction, so a bar held in a
  gripper does not spin between the pads as the leaf swings);
- two posts ``<name>_post_{0,1}`` (cylinders of ``post_radius``) from the face
  to the bar, at ``post_inset`` from the bar's ends; they carry the bar's
  mass with it (``mass``, split bar 70 %, posts 15 % each);
- the site ``<name>_site`` at the bar's middle on its axis, with axes
  x = ``a`` (along the bar), z = ``n`` (away from the face, towards the user),
  y = z x x. A gripper grasps the bar with its closing direction along y and
  its approach along -z.

The clear gap behind the bar, ``standoff - radius`` minus the face, is where a
finger goes: the defaults leave 43 mm, more than a pad's 12 mm.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ...errors import ConfigError

__all__ = ["PullHandleParams", "add_pull_handle", "handle_frame"]


@dataclass(frozen=True)
class PullHandleParams:
    """Geometry, mass and contact of one bar handle.

    Attributes:
        length: straight length of the bar [m] (0.05-1.0).
        radius: bar radius [m] (0.008-0.03).
        standoff: face to the bar's axis [m], at least ``radius + 0.02`` so
            that a finger fits behind the bar.
        post_radius: radius of the two posts [m].
        post_inset: distance of each post from its end of the bar [m].
        mass: total mass of bar and posts [kg].
        friction: sliding, torsional, rolling friction of the bar.
        solref, solimp: the bar's contact softness (stiff: a handle does not give).
        rgba: colour.
    """

    length: float = 0.30
    radius: float = 0.0125
    standoff: float = 0.055
    post_radius: float = 0.008
    post_inset: float = 0.02
    mass: float = 0.25
    friction: tuple[float, float, float] = (1.2, 0.02, 0.0001)
    solref: tuple[float, float] = (0.01, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.95, 0.99, 0.001, 0.5, 2.0)
    rgba: tuple[float, float, float, float] = (0.80, 0.80, 0.82, 1.0)

    def __post_init__(self) -> None:
        if not 0.05 <= self.length <= 1.0:
            raise ConfigError(f"PullHandleParams.length = {self.length} is outside [0.05, 1.0] m")
        if not 0.008 <= self.radius <= 0.03:
            raise ConfigError(f"PullHandleParams.radius = {self.radius} is outside [0.008, 0.03] m")
        if not self.standoff >= self.radius + 0.02:
            raise ConfigError(
                f"PullHandleParams.standoff = {self.standoff} must be >= radius + 0.02 = {self.radius + 0.02} m"
            )
        if not 0.0 <= self.post_inset < self.length / 2:
            raise ConfigError(f"PullHandleParams.post_inset = {self.post_inset} is outside [0, length / 2) m")
        if not self.mass > 0.0:
            raise ConfigError(f"PullHandleParams.mass = {self.mass} must be > 0 kg")


def handle_frame(normal, axis) -> np.ndarray:
    """The site's rotation (columns x, y, z) for a face normal ``n`` and bar direction ``a``:
    ``x = a``, ``z = n``, ``y = z x x``.

    Raises:
        ConfigError: ``n`` and ``a`` are not perpendicular unit-able vectors.
    """
    n = np.asarray(normal, float)
    a = np.asarray(axis, float)
    if np.linalg.norm(n) < 1e-9 or np.linalg.norm(a) < 1e-9:
        raise ConfigError("handle normal and axis must be non-zero")
    n, a = n / np.linalg.norm(n), a / np.linalg.norm(a)
    if abs(float(n @ a)) > 1e-6:
        raise ConfigError(f"handle axis {a} is not perpendicular to the face normal {n}")
    return np.column_stack([a, np.cross(n, a), n])


def add_pull_handle(leaf: mujoco.MjsBody, name: str, params: PullHandleParams, pos, normal, axis) -> mujoco.MjsSite:
    """Add the bar, its posts and its site to ``leaf`` (see the module docstring).

    Args:
        leaf: the body the handle is fixed to (a door leaf).
        name: prefix of the handle's geoms and site.
        params: the handle's geometry, mass and contact.
        pos: the point on the leaf's face behind the bar's middle, leaf frame [m].
        normal: the face's outward normal, leaf frame.
        axis: the bar's direction, leaf frame, perpendicular to ``normal``.

    Returns:
        The site ``<name>_site``.
    """
    R = handle_frame(normal, axis)
    a, n = R[:, 0], R[:, 2]
    base = np.asarray(pos, float)
    centre = base + params.standoff * n
    half = params.length / 2
    leaf.add_geom(
        name=f"{name}_bar",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[*(centre - half * a), *(centre + half * a)],
        size=[params.radius, 0.0, 0.0],
        mass=0.7 * params.mass,
        rgba=params.rgba,
        condim=4,
        friction=params.friction,
        solref=params.solref,
        solimp=params.solimp,
    )
    for i, sign in enumerate((-1.0, 1.0)):
        foot = base + sign * (half - params.post_inset) * a
        leaf.add_geom(
            name=f"{name}_post_{i}",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            fromto=[*foot, *(foot + (params.standoff - params.radius) * n)],
            size=[params.post_radius, 0.0, 0.0],
            mass=0.15 * params.mass,
            rgba=params.rgba,
            solref=params.solref,
            solimp=params.solimp,
        )
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, R.ravel())
    return leaf.add_site(
        name=f"{name}_site", pos=centre, quat=quat, size=[0.006, 0.0, 0.0], rgba=(0.9, 0.1, 0.1, 0.5), group=4
    )
