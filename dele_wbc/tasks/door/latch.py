"""The door's latch (a lever-driven retractor and a beveled, spring-loaded bolt) and its closer.

Latch: ``door_retractor`` slides on ``door_retractor_slide``, coupled to the lever
by a joint equality, ``q_r = latch_travel * q_lever``; the bolt ``door_bolt`` rides
on it on its own slide ``door_bolt_slide`` (``q_b >= 0``, pushed in beyond the
retractor) with the preloaded latch spring. The lever pulls the bolt in; the
bolt can be pushed in without the lever, as by the keeper on its bevel when the
door swings shut. The bolt collides with the keeper only
(``LATCH_COLLISION_BIT``), through a stiff contact (``LATCH_SOLREF``,
``LATCH_SOLIMP``). See :mod:`.scene` for where it sits.

Closer: ``door_closer``, an actuator on the hinge with zero gain and an affine bias,
adds the closing moment ``tau_c = closer_torque + closer_rate * angle``.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..articulated.hinge import CloserParams
from ..articulated.hinge import add_closer as hinge_closer
from .config import BOLT_PROTRUSION, DoorConfig

__all__ = ["BOLT_HALF", "LATCH_COLLISION_BIT", "add_closer", "add_latch", "bolt_wedge_vertices"]

BOLT_HALF = (0.006, 0.015, 0.010)  # bolt box half sizes (normal, travel, height)
BOLT_TRAVEL = 0.03
BOLT_SPRINGREF = -0.005  # 5 mm preload towards extended
BOLT_DAMPING = 5.0  # [N s/m] near-critical on its spring: a jerked lever cannot throw the bolt in
BOLT_ARMATURE = 0.005
STOP_SOLREF = (0.005, 1.0)  # lever and bolt stops: firmer than the default 0.02 s
BOLT_MASS = 0.05
RETRACTOR_MASS = 0.02
LATCH_COLLISION_BIT = 1 << 3
LATCH_FRICTION = (0.3, 0.005, 0.0001)  # a greased latch
KEEPER_RGBA = (0.70, 0.68, 0.60, 1.0)
# Bolt-keeper contact: stiff (a steel bolt in a steel keeper), so that 1,000 N at
# the handle sinks the bolt well under 2 mm (the default softness let it sink
# 10 mm at 375 N, flip the contact normal sideways and drive the bolt in).
LATCH_SOLREF = (0.004, 1.0)
LATCH_SOLIMP = (0.99, 0.999, 0.001, 0.5, 2.0)


def add_latch(spec: mujoco.MjSpec, leaf: mujoco.MjsBody, config: DoorConfig, pos) -> None:
    """Add the retractor, the bolt, its wedge mesh and the lever coupling to ``leaf``.

    ``pos``: the retractor's frame in the leaf's frame (the latch edge, mid-thickness,
    at the lever's height). The lever joint ``door_lever_hinge`` must exist.
    """
    retractor = leaf.add_body(name="door_retractor", pos=pos)
    retractor.add_joint(
        name="door_retractor_slide",
        type=mujoco.mjtJoint.mjJNT_SLIDE,
        axis=[0.0, 1.0, 0.0],  # positive retracts, into the leaf
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        range=[0.0, BOLT_TRAVEL],
        armature=BOLT_ARMATURE,
        solref_limit=STOP_SOLREF,
    )
    retractor.add_geom(
        name="door_retractor_block",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[0.0, 0.03, 0.0],
        size=[0.004, 0.005, 0.004],
        mass=RETRACTOR_MASS,
        contype=0,
        conaffinity=0,
        group=3,
    )
    bolt = retractor.add_body(name="door_bolt")
    bolt.add_joint(
        name="door_bolt_slide",
        type=mujoco.mjtJoint.mjJNT_SLIDE,
        axis=[0.0, 1.0, 0.0],  # positive: pushed in beyond the retractor
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        range=[0.0, BOLT_TRAVEL],
        stiffness=[config.latch_spring, 0.0, 0.0],
        springref=BOLT_SPRINGREF,
        damping=[BOLT_DAMPING, 0.0, 0.0],
        armature=BOLT_ARMATURE,
        solref_limit=STOP_SOLREF,
    )
    spec.add_mesh(name="door_bolt_wedge", uservert=bolt_wedge_vertices().ravel().tolist())
    bolt.add_geom(
        name="door_bolt_tip",
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname="door_bolt_wedge",
        mass=BOLT_MASS,
        rgba=KEEPER_RGBA,
        contype=LATCH_COLLISION_BIT,
        conaffinity=LATCH_COLLISION_BIT,
        friction=LATCH_FRICTION,
        solref=LATCH_SOLREF,
        solimp=LATCH_SOLIMP,
        priority=1,
    )
    # Written as q_lever = q_retractor / latch_travel, not the other way round:
    # the solver's regulariser for a joint equality ignores the polynomial and
    # sums the two dofs' inverse inertias, which the light lever dominates. With
    # the retractor as joint1 the coupling came out as soft as the bolt's own
    # spring (the bolt lagged the lever by half); this way it holds to ~0.01 mm.
    spec.add_equality(
        name="door_latch_coupling",
        type=mujoco.mjtEq.mjEQ_JOINT,
        objtype=mujoco.mjtObj.mjOBJ_JOINT,
        name1="door_lever_hinge",
        name2="door_retractor_slide",
        # polycoef acts on qpos (radians) whatever compiler.angle says
        data=[0.0, 1.0 / config.latch_travel, 0.0, 0.0, 0.0] + [0.0] * 7,
    )


def add_closer(spec: mujoco.MjSpec, config: DoorConfig) -> None:
    """Add ``door_closer`` on ``door_hinge``: force ``-(closer_torque + closer_rate * angle)``,
    independent of ctrl; force-limited like every actuator (a closer only closes)."""
    hinge_closer(spec, "door_hinge", "door_closer", CloserParams(config.closer_torque, config.closer_rate))


def bolt_wedge_vertices() -> np.ndarray:
    """The bolt's eight vertices in its body frame (at the latch edge, mid-thickness).

    A box ``2 BOLT_HALF[0]`` thick (x, the door normal), reaching from ``y =
    -BOLT_PROTRUSION`` (the tip, past the leaf's edge) into the leaf, ``2
    BOLT_HALF[2]`` tall, with the tip's closing-side edge (-x: the side that
    leads when the door swings shut) cut at 45 degrees over the bolt's whole
    thickness. The +x face, which meets the keeper when the door is pushed, stays
    flat over the whole engagement; the bevel meets the keeper's far edge when
    the door swings shut and drives the bolt in.
    """
    hx, hz = BOLT_HALF[0], BOLT_HALF[2]
    tip, back = -BOLT_PROTRUSION, -BOLT_PROTRUSION + 2 * BOLT_HALF[1]
    bevel = 2 * hx  # 45 degrees over the full thickness
    section = [(hx, tip), (hx, back), (-hx, back), (-hx, tip + bevel)]
    return np.array([(x, y, z) for z in (-hz, hz) for x, y in section])
