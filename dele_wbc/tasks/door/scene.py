"""The door scene: a push door with a lever handle and a latch bolt, built with MjSpec.

Layout, seen from above (world frame: the robot starts near the origin facing
+x, y to its left, floor z = 0)::

                        ^ +x (the door is pushed open this way)
                        |
     wall  | hinge |    |                              | latch |  wall
    =======|=jamb==| o==|============ leaf ==========b=|#jamb==|=======
                   hinge                    ==+        keeper #, bolt b
                   y = W - 0.48            lever       latch edge y = -0.48
                                      (robot side)
    <- +y (robot's left)                                 -y (robot's right) ->

                             robot, at the origin

- The closed leaf's robot-side face and the wall's robot-side face lie in the
  plane x = ``wall_x``; the leaf is 0.04 m thick, 2.0 m tall, 0.01 m above the floor.
- The hinge (``door_hinge``, axis +z) runs along the leaf's far (+x) face at
  its left edge (y > 0), so the latch edge moves on a circle of radius W and
  a positive angle opens the door away from the robot. The lower limit 0 is
  the door stop. Gravity exerts no torque about a vertical hinge, so the
  closed door does not drift.
- The latch edge is fixed at y = -0.48 m for every width; the lever pivot is
  ``LEVER_BACKSET`` from it, and the grasp point lies 0.065 m towards the
  hinge, at y = -0.35 m, in front of the right arm.

Latch. The bolt (``door_bolt``) slides along the leaf's edge direction on
``door_bolt_slide`` relative to a retractor (``door_retractor``, on
``door_retractor_slide``), which the lever drives through a joint equality,

    q_r = latch_travel * q_lever,

so turning the lever down pulls the retractor, and the bolt with it, into the
leaf. The bolt's own slide (q_b >= 0, pushed in beyond the retractor) carries
the preloaded latch spring that pushes it out against its stop on the
retractor: the lever pulls the bolt in, but the bolt can be pushed in without
turning the lever, as a real latch's bolt is when the door is swung shut. The
bolt's retraction is ``q_r + q_b`` (``DoorState.bolt_position``). Closed, the
bolt's tip sticks ``BOLT_PROTRUSION`` past the leaf edge, across the
``LATCH_GAP`` into the latch jamb, where the keeper (``door_keeper``) sits 1 mm
in front (+x) of the bolt. Pushing the door drives the bolt's flat +x face
into the keeper's -x face: the contact, not a scripted lock, holds the door,
and it is stiff (``LATCH_SOLREF``, ``LATCH_SOLIMP``): 1,000 N at the handle
sink the bolt less than 2 mm. Once the bolt has retracted by
``LATCH_ENGAGEMENT`` its tip clears the keeper and the door swings. The bolt's
tip is beveled at 45 degrees on its -x side, the side that leads when the door
swings shut: the keeper's far edge rides up the bevel, drives the bolt in, and
once past it the spring snaps the bolt into the keeper's pocket. The door
re-latches by itself. The strike pocket is implicit: the bolt carries its own
collision bit (``LATCH_COLLISION_BIT``) shared only with the keeper, so it
passes through the jamb's box and collides with nothing else (not the floor,
the robot or the jamb).

Closer. ``door_closer``, an actuator on the hinge with no gain and an affine
bias, adds the closing moment ``tau_c = closer_torque + closer_rate * angle``
(``DoorConfig``); the hinge damping is its hydraulic check. A door with
``closer_torque = 0`` has no closer actuator.

Lever. ``door_lever_hinge`` turns about the door normal pointing towards the
robot (leaf -x), so a positive angle turns the grip DOWN (the usual release
direction); range ``LEVER_RANGE``; the spring's reference is -0.4 rad so the
lever rests on its 0 stop with a preload. The grip ``door_lever_grip`` is a
capsule (2.1 cm diameter, 13 cm long) parallel to the leaf, 6 cm in front of
it, pointing from the pivot towards the hinge; friction 1.2 and condim 4.

Handle site ``door_handle_site``: on the grip's axis, 0.065 m from the pivot
(the middle of the free part of the grip). Axes (world, door and lever closed):
x along the grip from the pivot to its free end (+y world), z the door normal
towards the robot (-x world), y = z cross x, the direction the grip moves when
the lever turns down (-z world).

Every element is named ``door_*``; static geoms live in the body
``door_frame`` (a compiler with ``fusestatic`` may fold it into the world; the
geom names keep the prefix).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ..articulated.hinge import HingeParams, add_hinge
from ..lighting import add_room_light
from ..physics import configure_physics
from .config import BOLT_PROTRUSION, LATCH_ENGAGEMENT, LATCH_GAP, LEVER_RANGE, DoorConfig
from .latch import (
    BOLT_HALF,
    KEEPER_RGBA,
    LATCH_COLLISION_BIT,
    LATCH_FRICTION,
    STOP_SOLREF,
    add_closer,
    add_latch,
)

__all__ = [
    "BOLT_PROTRUSION",
    "LATCH_COLLISION_BIT",
    "LATCH_ENGAGEMENT",
    "LATCH_GAP",
    "LATCH_EDGE_Y",
    "LEAF_HEIGHT",
    "LEAF_THICKNESS",
    "LEVER_BACKSET",
    "LEVER_RANGE",
    "HINGE_RANGE",
    "add_door",
    "door_scene_spec",
]

# Geometry [m].
LEAF_HEIGHT = 2.0
LEAF_THICKNESS = 0.04
LEAF_FLOOR_GAP = 0.01
LATCH_EDGE_Y = -0.48
HINGE_GAP = 0.010  # leaves the leaf clear of the hinge jamb up to 1.73 rad
TOP_GAP = 0.004
JAMB_WIDTH = 0.05
WALL_THICKNESS = 0.10
WALL_HEIGHT = 2.5
WALL_HALF_SPAN = 2.0  # the wall runs over y in [-2, 2]
LEVER_BACKSET = 0.065  # lever pivot to the latch edge
LEVER_STANDOFF = 0.06  # grip axis to the leaf's face
GRIP_RADIUS = 0.0105
GRIP_LENGTH = 0.11  # capsule segment; the caps add one radius at each end
GRASP_OFFSET = 0.065  # grasp point along the grip, from the pivot
BOLT_KEEPER_CLEARANCE = 0.001
KEEPER_HALF_HEIGHT = 0.035
KEEPER_DEPTH_Y = 0.025  # how far the keeper reaches into the jamb

# Joints.
HINGE_RANGE = (0.0, 1.7)
HINGE_ARMATURE = 0.02
LEVER_SPRINGREF = -0.4
LEVER_DAMPING = 0.005
LEVER_FRICTIONLOSS = 0.02
LEVER_ARMATURE = 0.001

# Masses [kg].
LEVER_GRIP_MASS = 0.12
LEVER_NECK_MASS = 0.03
ROSE_MASS = 0.10

# Contacts. The bolt collides only with the keeper, through this bit.
DEFAULT_COLLISION_BIT = 1
LEVER_FRICTION = (1.2, 0.01, 0.0001)  # max-combined with the finger's
LEVER_SOLREF = (0.01, 1.0)
LEVER_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)
LEVER_RGBA = (0.75, 0.75, 0.78, 1.0)

# Handle site orientation in the lever frame: columns are the site's x, y, z.
_HANDLE_SITE_MAT = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def add_door(spec: mujoco.MjSpec, config: DoorConfig) -> None:
    """Add the door, its frame, the wall, the keeper and a light to ``spec``'s worldbody.

    Angles are written in the unit of ``spec.compiler`` (degrees unless
    ``compiler.degree`` is false), so a robot spec loaded from any MJCF can
    take the door. The robot start offset in ``config`` is not used here:
    the environment applies it to the robot.
    """
    angle = math.degrees if spec.compiler.degree else float
    width = config.door_width
    t = LEAF_THICKNESS
    hinge_y = LATCH_EDGE_Y + width
    leaf_rgba = (*config.leaf_rgb, 1.0)
    wall_rgba = (*config.wall_rgb, 1.0)
    trim_rgba = (*(0.92 * c for c in config.wall_rgb), 1.0)

    # Static frame, wall and keeper, in a frame at (wall_x, 0, 0).
    frame = spec.worldbody.add_body(name="door_frame", pos=[config.wall_x, 0.0, 0.0])
    top = LEAF_FLOOR_GAP + LEAF_HEIGHT + TOP_GAP
    y_latch_jamb = LATCH_EDGE_Y - LATCH_GAP  # jamb face on the latch side
    y_hinge_jamb = hinge_y + HINGE_GAP
    depth = (0.0, WALL_THICKNESS)
    j0, j1 = y_latch_jamb - JAMB_WIDTH, y_hinge_jamb + JAMB_WIDTH  # outer edges of the jambs
    for name, ys, zs, rgba in (
        ("door_frame_latch_jamb", (j0, y_latch_jamb), (0.0, top + JAMB_WIDTH), trim_rgba),
        ("door_frame_hinge_jamb", (y_hinge_jamb, j1), (0.0, top + JAMB_WIDTH), trim_rgba),
        ("door_frame_head", (y_latch_jamb, y_hinge_jamb), (top, top + JAMB_WIDTH), trim_rgba),
        ("door_wall_right", (-WALL_HALF_SPAN, j0), (0.0, WALL_HEIGHT), wall_rgba),
        ("door_wall_left", (j1, WALL_HALF_SPAN), (0.0, WALL_HEIGHT), wall_rgba),
        ("door_wall_top", (j0, j1), (top + JAMB_WIDTH, WALL_HEIGHT), wall_rgba),
    ):
        _box(frame, name, depth, ys, zs, rgba)

    # Keeper: in front (+x) of the bolt, from the jamb face into the jamb.
    bolt_x = t / 2  # bolt centre behind the wall face (mid-thickness of the leaf)
    keeper = _box(
        frame,
        "door_keeper",
        (bolt_x + BOLT_HALF[0] + BOLT_KEEPER_CLEARANCE, t),
        (y_latch_jamb - KEEPER_DEPTH_Y, y_latch_jamb),
        (config.handle_height - KEEPER_HALF_HEIGHT, config.handle_height + KEEPER_HALF_HEIGHT),
        KEEPER_RGBA,
    )
    keeper.contype = keeper.conaffinity = DEFAULT_COLLISION_BIT | LATCH_COLLISION_BIT
    keeper.friction = LATCH_FRICTION

    # Leaf: body frame on the hinge axis (far face, hinge edge), axes as world.
    leaf = spec.worldbody.add_body(name="door_leaf", pos=[config.wall_x + t, hinge_y, 0.0])
    hinge = HingeParams(
        axis=(0.0, 0.0, 1.0),
        range=HINGE_RANGE,
        damping=config.hinge_damping,
        frictionloss=config.hinge_frictionloss,
        armature=HINGE_ARMATURE,
    )
    add_hinge(leaf, "door_hinge", hinge, degree=spec.compiler.degree)
    leaf.add_geom(
        name="door_leaf_panel",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[-t / 2, -width / 2, LEAF_FLOOR_GAP + LEAF_HEIGHT / 2],
        size=[t / 2, width / 2, LEAF_HEIGHT / 2],
        mass=config.leaf_mass,
        rgba=leaf_rgba,
    )
    pivot = np.array([-t, -(width - LEVER_BACKSET), config.handle_height])
    leaf.add_geom(
        name="door_leaf_rose",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        fromto=[pivot[0], pivot[1], pivot[2], pivot[0] - 0.008, pivot[1], pivot[2]],
        size=[0.025, 0, 0],
        mass=ROSE_MASS,
        rgba=LEVER_RGBA,
    )

    # Lever: body frame at the pivot on the leaf's robot-side face.
    lever = leaf.add_body(name="door_lever", pos=pivot)
    lever.add_joint(
        name="door_lever_hinge",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[-1.0, 0.0, 0.0],  # door normal towards the robot: positive turns the grip down
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        range=[angle(LEVER_RANGE[0]), angle(LEVER_RANGE[1])],
        stiffness=[config.lever_spring, 0.0, 0.0],
        springref=angle(LEVER_SPRINGREF),
        damping=[LEVER_DAMPING, 0.0, 0.0],
        frictionloss=LEVER_FRICTIONLOSS,
        armature=LEVER_ARMATURE,
        solref_limit=STOP_SOLREF,
    )
    lever.add_geom(
        name="door_lever_neck",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        fromto=[-0.008, 0, 0, -LEVER_STANDOFF, 0, 0],
        size=[0.009, 0, 0],
        mass=LEVER_NECK_MASS,
        rgba=LEVER_RGBA,
    )
    lever.add_geom(
        name="door_lever_grip",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[-LEVER_STANDOFF, 0, 0, -LEVER_STANDOFF, GRIP_LENGTH, 0],
        size=[GRIP_RADIUS, 0, 0],
        mass=LEVER_GRIP_MASS,
        rgba=LEVER_RGBA,
        condim=4,
        friction=LEVER_FRICTION,
        solref=LEVER_SOLREF,
        solimp=LEVER_SOLIMP,
    )
    handle_quat = np.zeros(4)
    mujoco.mju_mat2Quat(handle_quat, _HANDLE_SITE_MAT.ravel())
    lever.add_site(
        name="door_handle_site",
        pos=[-LEVER_STANDOFF, GRASP_OFFSET, 0.0],
        quat=handle_quat,
        size=[0.006, 0, 0],
        rgba=(0.9, 0.1, 0.1, 0.5),
        group=4,
    )

    add_latch(spec, leaf, config, pos=[-bolt_x, -width, config.handle_height])
    if config.has_closer:
        add_closer(spec, config)

    # A spot light behind and above the robot, aimed at the door.
    add_room_light(
        spec, "door_light", [config.wall_x - 2.0, 0.0, 2.6], [config.wall_x, -0.1, 1.0], config.light_intensity
    )


def door_scene_spec(config: DoorConfig | None = None) -> mujoco.MjSpec:
    """A door-only scene: floor, door, light and the physics options.

    For tests, benchmarks and viewing; the task environment instead calls
    :func:`add_door` and :func:`configure_physics` on the robot's spec.
    """
    spec = mujoco.MjSpec()
    spec.modelname = "door_scene"
    spec.compiler.degree = False
    configure_physics(spec)
    spec.worldbody.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[WALL_HALF_SPAN + 1.0, WALL_HALF_SPAN + 1.0, 0.05],
        rgba=(0.55, 0.55, 0.55, 1.0),
    )
    add_door(spec, config if config is not None else DoorConfig())
    return spec


def _box(
    body: mujoco.MjsBody,
    name: str,
    xs: tuple[float, float],
    ys: tuple[float, float],
    zs: tuple[float, float],
    rgba: tuple[float, ...],
) -> mujoco.MjsGeom:
    """An axis-aligned box spanning the given intervals of ``body``'s frame."""
    lo = np.array([xs[0], ys[0], zs[0]], dtype=float)
    hi = np.array([xs[1], ys[1], zs[1]], dtype=float)
    return body.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=(lo + hi) / 2,
        size=(hi - lo) / 2,
        rgba=rgba,
    )
