"""A push-to-close, pull-to-open catch: a sprung plunger with two bevels and a strike.

Real appliance doors (a microwave's, a cupboard's roller or ball catch) close
with a push and open with a firm pull, with no handle to turn: a spring-loaded
plunger stands across the path of a strike on the leaf, and both of its flanks
are bevelled, so the strike drives it back whichever way it moves, but needs
much more force on the steep (opening) flank than on the shallow (closing) one.

Frame. The catch sits in a frame fixed to the cabinet (``pos``, ``rot`` in its
body): x is the direction the strike moves as the leaf closes, y the plunger's
axis (the plunger is pushed back towards +y; its tip points -y), z = x cross y.
The plunger's joint ``<name>_plunger`` slides along +y over ``[0, travel]``
with a spring preloaded by ``preload``. Its section in x-y (extruded over
``+-half_height`` in z) is a bar ``2 half_width`` wide whose tip, at y = 0,
is cut on the closing side (-x) at ``close_bevel`` and on the opening side
(+x) at ``open_bevel`` from the x axis, over ``bevel_depth`` along y.

The strike (``<name>_strike``, a box on the leaf) has its plunger-side face at
y = ``engagement``: the plunger overlaps its path by that much. Closed (leaf at
its stop), the strike lies on the +x side of the plunger, ``gap`` clear of the
plunger's widest point. Opening moves it along -x onto the opening bevel; with
the spring force ``S = stiffness (preload + s)`` at plunger travel ``s``, the
pull that drives the plunger back is, for a bevel at ``alpha`` from x and
friction ``mu`` on it,

    F_x = S (tan(alpha) + mu) / (1 - mu tan(alpha)),

largest as the strike's edge reaches the plunger's tip (``s = engagement``):
``release_force(params, mu)``. Closing drives the plunger back the same way
on the closing bevel, with ``close_bevel < open_bevel``: a light push closes
the leaf, a firm pull opens it. The measured figures (the leaf's hinge
friction added) are the task config's to document.

Contacts: the plunger and the strike collide with each other only
(``CATCH_COLLISION_BIT``), through a stiff contact (``CATCH_SOLREF``,
``CATCH_SOLIMP``), so the strike's tongue passes through the cabinet's front
frame unseen by anything else. :func:`catch_engaged` says whether the strike
is behind the plunger.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from ...errors import ConfigError
from ..params import check_non_negative

__all__ = [
    "CATCH_COLLISION_BIT",
    "CatchParams",
    "add_catch",
    "catch_engaged",
    "plunger_vertices",
    "release_force",
]

CATCH_COLLISION_BIT = 1 << 4
CATCH_FRICTION = (0.15, 0.005, 0.0001)  # a nylon roller on a steel strike: low friction
CATCH_SOLREF = (0.004, 1.0)
CATCH_SOLIMP = (0.99, 0.999, 0.001, 0.5, 2.0)
STOP_SOLREF = (0.004, 1.0)
PLUNGER_LENGTH = 0.02  # along y, from the tip
STRIKE_LENGTH = 0.012  # along x
STRIKE_DEPTH = 0.010  # along y, below its plunger-side face
STRIKE_RGBA = (0.6, 0.6, 0.62, 1.0)


@dataclass(frozen=True)
class CatchParams:
    """Geometry and spring of one catch (metres, radians, N/m).

    Attributes:
        stiffness: plunger spring [N/m].
        preload: spring compression with the plunger out on its stop [m].
        engagement: how far the plunger overlaps the strike's path [m].
        travel: plunger stroke [m], more than ``engagement``.
        half_width: plunger half width along x [m].
        half_height: plunger and strike half height along z [m].
        bevel_depth: how far along y the bevels reach from the tip [m], at
            least ``engagement`` (the strike meets bevels only, never a flat flank).
        close_bevel, open_bevel: bevel angles from x on the closing (-x) and
            opening (+x) flanks [rad].
        gap: clearance between the closed strike and the plunger [m].
        damping: plunger damping [N s/m]; mass: plunger mass [kg]; armature [kg].
    """

    stiffness: float = 1200.0
    preload: float = 0.003
    engagement: float = 0.004
    travel: float = 0.008
    half_width: float = 0.006
    half_height: float = 0.008
    bevel_depth: float = 0.005
    close_bevel: float = math.radians(35.0)
    open_bevel: float = math.radians(60.0)
    gap: float = 0.001
    damping: float = 3.0
    mass: float = 0.01
    armature: float = 0.005

    def __post_init__(self) -> None:
        check_non_negative(self)
        if not 0.0 < self.engagement <= self.bevel_depth < self.travel + self.engagement:
            raise ConfigError(
                f"CatchParams: need 0 < engagement ({self.engagement}) <= bevel_depth ({self.bevel_depth})"
            )
        if not self.engagement < self.travel:
            raise ConfigError(f"CatchParams: travel ({self.travel}) must exceed engagement ({self.engagement})")
        for name in ("close_bevel", "open_bevel"):
            if not 0.0 < getattr(self, name) < math.radians(80.0):
                raise ConfigError(f"CatchParams.{name} = {getattr(self, name)} must lie in (0, 80 deg)")
        if self.tip_width <= 0.0005:
            raise ConfigError(
                f"CatchParams: the bevels leave a tip of {1e3 * self.tip_width:.2f} mm; widen the plunger"
            )

    @property
    def tip_width(self) -> float:
        """Width of the plunger's flat tip [m] between the two bevels."""
        d = self.bevel_depth
        return 2 * self.half_width - d / math.tan(self.close_bevel) - d / math.tan(self.open_bevel)

    @property
    def release_travel(self) -> float:
        """How far the strike moves along -x from closed before it clears the plunger [m]:
        the gap, then the opening bevel's run over the engagement."""
        return self.gap + self.bevel_depth / math.tan(self.open_bevel)


def release_force(params: CatchParams, friction: float = CATCH_FRICTION[0]) -> float:
    """The quasi-static pull [N] on the strike that drives the plunger off it (module docstring)."""
    t = math.tan(params.open_bevel)
    spring = params.stiffness * (params.preload + params.engagement)
    if friction * t >= 1.0:
        return math.inf  # self-locking
    return spring * (t + friction) / (1.0 - friction * t)


def plunger_vertices(params: CatchParams) -> np.ndarray:
    """The plunger's eight vertices in its body frame (tip at y = 0; see the module docstring)."""
    hw, hz, d = params.half_width, params.half_height, params.bevel_depth
    tip_lo = -hw + d / math.tan(params.close_bevel)
    tip_hi = hw - d / math.tan(params.open_bevel)
    section = [(tip_lo, 0.0), (tip_hi, 0.0), (hw, d), (hw, PLUNGER_LENGTH), (-hw, PLUNGER_LENGTH), (-hw, d)]
    return np.array([(x, y, z) for z in (-hz, hz) for x, y in section])


def add_catch(
    spec: mujoco.MjSpec,
    frame: mujoco.MjsBody,
    leaf: mujoco.MjsBody,
    name: str,
    pos,
    rot: np.ndarray,
    leaf_pos,
    params: CatchParams,
) -> None:
    """Add the plunger to ``frame`` and the strike to ``leaf``.

    Args:
        pos: the catch frame's origin (the plunger tip's centre at rest) in ``frame``'s frame.
        rot: (3, 3) the catch frame's axes (columns x, y, z) in ``frame``'s frame.
        leaf_pos: the leaf body's origin in ``frame``'s frame with the leaf closed;
            the leaf's axes are ``frame``'s when closed (the leaf's joint at 0).
    """
    rot = np.asarray(rot, dtype=float)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.ravel())
    plunger = frame.add_body(name=f"{name}_plunger", pos=list(pos), quat=list(quat))
    plunger.add_joint(
        name=f"{name}_plunger",
        type=mujoco.mjtJoint.mjJNT_SLIDE,
        axis=[0.0, 1.0, 0.0],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        range=[0.0, params.travel],
        stiffness=[params.stiffness, 0.0, 0.0],
        springref=-params.preload,
        damping=[params.damping, 0.0, 0.0],
        armature=params.armature,
        solref_limit=STOP_SOLREF,
    )
    mesh = f"{name}_plunger_mesh"
    spec.add_mesh(name=mesh, uservert=plunger_vertices(params).ravel().tolist())
    contact = dict(
        contype=CATCH_COLLISION_BIT,
        conaffinity=CATCH_COLLISION_BIT,
        friction=list(CATCH_FRICTION),
        solref=list(CATCH_SOLREF),
        solimp=list(CATCH_SOLIMP),
    )
    plunger.add_geom(
        name=f"{name}_plunger_tip",
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname=mesh,
        mass=params.mass,
        rgba=list(STRIKE_RGBA),
        priority=1,
        **contact,
    )
    # The strike: closed, its plunger-side face at y = engagement, gap clear of
    # the plunger's +x flank. Written in the leaf's frame (axes = frame's when closed).
    centre_catch = np.array(
        [params.half_width + params.gap + STRIKE_LENGTH / 2, params.engagement - STRIKE_DEPTH / 2, 0.0]
    )
    centre = np.asarray(pos, float) + rot @ centre_catch - np.asarray(leaf_pos, float)
    leaf.add_geom(
        name=f"{name}_strike",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=centre.tolist(),
        quat=list(quat),
        size=[STRIKE_LENGTH / 2, STRIKE_DEPTH / 2, params.half_height + 0.002],
        mass=0.01,
        rgba=list(STRIKE_RGBA),
        **contact,
    )


def catch_engaged(plunger_travel: float, strike_offset: float, params: CatchParams) -> bool:
    """Whether the catch holds the leaf shut.

    ``plunger_travel``: the plunger's joint position [m]; ``strike_offset``: how
    far the strike has moved along -x from its closed place [m] (the leaf's
    angle times the strike's radius from the hinge). Engaged: the strike has not
    yet cleared the plunger (``strike_offset < release_travel``) and the plunger
    stands in its path by at least half the engagement (``plunger_travel <
    engagement / 2``), so a strike riding under a pushed-back plunger (a leaf
    being closed, or pulled open) does not count.
    """
    return bool(strike_offset < params.release_travel and plunger_travel < params.engagement / 2)
