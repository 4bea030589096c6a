"""The microwave scene: a counter, a countertop microwave and a popcorn package, built with MjSpec.

Layout, seen from above (world frame: the robot starts near the origin facing
+x, y to its left)::

                 ^ +x                       back wall
        +--------|-----------------+--------------+
        | left   |   cavity        | partition    |  control panel
        | wall   |  (turntable)    |  catch       |  (solid block)
        +========|=================+==#===========+   front face x = microwave_x
        hinge  door leaf (45 mm)    lip|pocket       o start button
        y = y0 + 0.25                  free edge y = y0 - 0.115
                                 robot side

Cabinet frame (``microwave_cabinet``): origin at the front face, the cabinet's
middle, on the counter (``microwave_x, microwave_y, counter_height``), axes as
the world's. The cabinet is hollow: bottom, top, left wall, back wall and a
partition around the cavity (``CAVITY``: x in [0, 0.31], y in [-0.09, 0.23],
z in [0.04, 0.25]); the control panel right of it is one solid block with the
start button on its face.

Door (``microwave_door``, a child of the cabinet): hinged about a vertical axis
at its back left edge, at (0, 0.25) in the cabinet frame; its joint
``microwave_door_hinge`` turns about -z so a positive angle swings the free
edge towards the robot (it opens towards the robot's left); range
``HINGE_RANGE``, the 0 stop is the closed door (its back face 1 mm in front of
the cabinet). Damping and dry friction, no closer: the door stays where it is
let go. At its free edge, the recessed grip
(:mod:`~dele_wbc.tasks.articulated.recessed_grip`): a 60 mm pocket beside a
20 mm lip that the pads squeeze; the grasp site ``microwave_grip_site``.

Catch (:mod:`~dele_wbc.tasks.articulated.catch`): the plunger sits in the
partition 12 mm behind the front face, pushed back upwards (catch frame: x =
+x, y = +z); the strike rides on a tongue from the door's back face. Pushed
shut, the door drives the plunger up its 35 degree bevel and it snaps down
behind the strike; pulled, the strike must drive it up the 55 degree bevel.

Start button (:mod:`~dele_wbc.tasks.articulated.push_button`): on the
panel's face, ``BUTTON_POS`` in the cabinet frame, pressed along +x.

Turntable: a glass disc on a vertical hinge ``microwave_turntable_hinge``,
driven by a velocity servo ``microwave_turntable_motor`` (gain
``TURNTABLE_KV``, force-limited to ``TURNTABLE_TORQUE``); the appliance sets
its ctrl to ``TURNTABLE_SPEED`` while heating and 0 otherwise (its servo then
holds the disc). The cavity lamp ``microwave_lamp`` (a geom whose colour the
appliance switches) and the light ``microwave_cavity_light`` (``active``
switched) show heating to a camera.

Package (``microwave_package``): a free box 150 x 30 x 120 mm standing on its
150 x 30 face on the counter at the pose drawn per seed, friction 0.8
(cardboard), condim 4 so a two-pad grasp resists twisting, its contacts as
stiff as every free object's (``FREE_OBJECT_SOLREF``, ``FREE_OBJECT_SOLIMP``).

Every element is named ``microwave_*``. The controller keeps the robot off all
of them (``OBSTACLE_PREFIXES``), the hands off all but those they work (``HAND_CONTACTS``).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ..articulated.catch import CatchParams, add_catch
from ..articulated.push_button import PushButtonParams, add_push_button
from ..articulated.recessed_grip import RecessedGripParams, add_recessed_grip
from ..lighting import add_room_light
from ..physics import FREE_OBJECT_SOLIMP, FREE_OBJECT_SOLREF, add_floor, configure_physics
from .config import MicrowaveConfig

__all__ = [
    "CAVITY",
    "COUNTER_SETBACK",
    "DOOR_HINGE",
    "DOOR_WIDTH",
    "GRIP",
    "HINGE_RANGE",
    "HAND_CONTACTS",
    "OBSTACLE_PREFIXES",
    "PACKAGE_HALF",
    "STATIC_PREFIXES",
    "add_microwave",
    "button_params",
    "catch_params",
    "microwave_scene_spec",
]

# Cabinet geometry in the cabinet frame [m].
CABINET_DEPTH = 0.34
CABINET_HALF_WIDTH = 0.25
CABINET_HEIGHT = 0.28
CAVITY = ((0.0, 0.31), (-0.09, 0.23), (0.04, 0.25))  # x, y, z intervals of the cavity
PANEL_Y = (-CABINET_HALF_WIDTH, -0.11)
# The control panel's front slab, not an obstacle: the controller keeps its 2 cm
# margin from the panel block behind it, so a fingertip can reach the button.
FASCIA_DEPTH = 0.03
COUNTER_SETBACK = 0.14  # the counter's front edge in front of the cabinet's face
COUNTER_DEPTH = 0.65
COUNTER_Y = (-0.75, 0.55)

# Door.
DOOR_HINGE = (0.0, CABINET_HALF_WIDTH)  # x, y of the hinge axis in the cabinet frame
DOOR_WIDTH = 0.365  # hinge to free edge: the free edge at y = -0.115
DOOR_Z = (0.005, 0.275)
DOOR_GAP = 0.001  # the closed door's back face in front of the cabinet's
GRIP_HEIGHT = 0.14  # the pocket's middle above the counter
GRIP = RecessedGripParams()
WINDOW_MARGIN = (0.035, 0.045)  # the door's frame round its window, along y and z [m]
GLASS_RGBA = (0.15, 0.17, 0.17, 0.35)
HINGE_RANGE = (0.0, math.radians(115.0))
HINGE_ARMATURE = 0.01

# Catch, start button, turntable, lamp.
CATCH_POS = (0.012, -0.100, 0.20)  # plunger tip in the cabinet frame
CATCH_ROT = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # columns x=+x, y=+z, z=-y
BUTTON_POS = (0.0, -0.18, 0.09)
_BUTTON_ROT = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # columns: z = -x (outward)
TURNTABLE_CENTRE = (0.155, 0.07)
TURNTABLE_RADIUS = 0.13
TURNTABLE_TOP = 0.055  # above the counter
TURNTABLE_SPEED = 0.6  # rad/s (a real one: 5-6 rpm)
TURNTABLE_KV = 2.0  # N m s/rad
TURNTABLE_TORQUE = 0.5  # N m
LAMP_OFF_RGBA = (0.35, 0.35, 0.30, 1.0)
LAMP_ON_RGBA = (1.0, 0.92, 0.55, 1.0)
DISPLAY_OFF_RGBA = (0.12, 0.12, 0.13, 1.0)
DISPLAY_ON_RGBA = (0.2, 0.85, 0.45, 1.0)  # the panel's display lit: seen from the front

# Package: half sizes (x along its 150 mm side, y the 30 mm thickness, z the 120 mm height).
PACKAGE_HALF = (0.075, 0.015, 0.06)
PACKAGE_FRICTION = (0.8, 0.01, 0.0001)

STATIC_PREFIXES = ("microwave_counter", "microwave_shell", "microwave_panel", "microwave_fascia")
"""Every static geom of the appliance and the counter (for the strike rule)."""
MOVING_PREFIXES = (
    "microwave_door",
    "microwave_grip",
    "microwave_catch_strike",
    "microwave_button",
    "microwave_turntable",
    "microwave_package",
)
"""The parts that move: the door with its grip and strike, the button, the turntable, the package."""
OBSTACLE_PREFIXES = STATIC_PREFIXES + MOVING_PREFIXES  # the controller keeps the robot off all of them
HAND_CONTACTS = ("microwave_fascia", *MOVING_PREFIXES)
"""What the hands may touch: the parts they work and the slab around the button."""


def catch_params(config: MicrowaveConfig) -> CatchParams:
    """The catch of ``config``: its spring, 35 / 55 degree bevels."""
    return CatchParams(stiffness=config.catch_spring, close_bevel=math.radians(35.0), open_bevel=math.radians(55.0))


def button_params(config: MicrowaveConfig) -> PushButtonParams:
    """The start button of ``config``: its spring, 4 mm preload, 6 mm travel, switch at 4 mm."""
    return PushButtonParams(stiffness=config.button_spring)


def _box(body, name, xs, ys, zs, rgba, **kw) -> mujoco.MjsGeom:
    lo = np.array([xs[0], ys[0], zs[0]], float)
    hi = np.array([xs[1], ys[1], zs[1]], float)
    return body.add_geom(
        name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=(lo + hi) / 2, size=(hi - lo) / 2, rgba=rgba, **kw
    )


def add_microwave(spec: mujoco.MjSpec, config: MicrowaveConfig) -> None:
    """Add the counter, the microwave, the package and the lights to ``spec``'s worldbody.

    Angles are written in ``spec.compiler``'s unit. The robot start offset in
    ``config`` is the environment's to apply.
    """
    angle = math.degrees if spec.compiler.degree else float
    c = config
    shell = (*c.cabinet_rgb, 1.0)
    h = c.counter_height

    # Counter: a block from the floor to its top.
    front = c.microwave_x - COUNTER_SETBACK
    counter_body = spec.worldbody.add_body(name="microwave_counter_body")
    _box(
        counter_body,
        "microwave_counter",
        (front, front + COUNTER_DEPTH),
        COUNTER_Y,
        (0.0, h),
        (*c.counter_rgb, 1.0),
        friction=[0.8, 0.01, 0.0001],
    )

    cab = spec.worldbody.add_body(name="microwave_cabinet", pos=[c.microwave_x, c.microwave_y, h])
    (x0, x1), (y0, y1), (z0, z1) = CAVITY
    d, hw, ht = CABINET_DEPTH, CABINET_HALF_WIDTH, CABINET_HEIGHT
    for name, xs, ys, zs in (
        ("microwave_shell_bottom", (0.0, d), (PANEL_Y[1], hw), (0.0, z0)),
        ("microwave_shell_top", (0.0, d), (PANEL_Y[1], hw), (z1, ht)),
        ("microwave_shell_left", (0.0, d), (y1, hw), (z0, z1)),
        ("microwave_shell_back", (x1, d), (y0, y1), (z0, z1)),
        ("microwave_shell_partition", (0.0, d), (PANEL_Y[1], y0), (z0, z1)),
        ("microwave_fascia", (0.0, FASCIA_DEPTH), PANEL_Y, (0.0, ht)),
        ("microwave_panel", (FASCIA_DEPTH, d), PANEL_Y, (0.0, ht)),
    ):
        _box(cab, name, xs, ys, zs, shell)
    # the cavity's inside faces, a visual lining (no collision)
    _box(
        cab,
        "microwave_cavity_lining",
        (x1 - 0.001, x1),
        (y0, y1),
        (z0, z1),
        (0.75, 0.72, 0.6, 1.0),
        contype=0,
        conaffinity=0,
        group=1,
    )
    _box(cab, "microwave_lamp", (0.12, 0.18), (0.19, 0.225), (z1 - 0.006, z1), LAMP_OFF_RGBA, contype=0, conaffinity=0)
    _box(
        cab,
        "microwave_display",
        (-0.001, 0.0),
        (-0.23, -0.13),
        (0.19, 0.24),
        DISPLAY_OFF_RGBA,
        contype=0,
        conaffinity=0,
    )
    cavity_centre = [(x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2]
    spec_light = cab.add_light(
        name="microwave_cavity_light",
        pos=[x0 + 0.15, cavity_centre[1], z1 - 0.01],
        dir=[0.0, 0.0, -1.0],
        diffuse=[1.0, 0.9, 0.6],
        specular=[0.1, 0.1, 0.1],
        cutoff=80.0,
        castshadow=False,
    )
    spec_light.active = False

    # Turntable.
    table = cab.add_body(name="microwave_turntable", pos=[*TURNTABLE_CENTRE, z0])
    table.add_joint(
        name="microwave_turntable_hinge",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[0.0, 0.0, 1.0],
        damping=[0.01, 0.0, 0.0],
        armature=0.01,
    )
    table.add_geom(
        name="microwave_turntable_glass",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        pos=[0.0, 0.0, (TURNTABLE_TOP - z0) / 2],
        size=[TURNTABLE_RADIUS, (TURNTABLE_TOP - z0) / 2, 0],
        mass=0.5,
        rgba=[0.8, 0.85, 0.85, 1.0],
        friction=[0.8, 0.01, 0.0001],
    )
    table.add_geom(
        name="microwave_turntable_mark",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[TURNTABLE_RADIUS * 0.75, 0.0, TURNTABLE_TOP - z0 + 0.0005],
        size=[0.02, 0.006, 0.0005],
        mass=0.001,
        rgba=[0.2, 0.3, 0.8, 1.0],
        contype=0,
        conaffinity=0,
    )
    motor = spec.add_actuator(
        name="microwave_turntable_motor",
        trntype=mujoco.mjtTrn.mjTRN_JOINT,
        target="microwave_turntable_hinge",
        gaintype=mujoco.mjtGain.mjGAIN_FIXED,
        biastype=mujoco.mjtBias.mjBIAS_AFFINE,
    )
    motor.gainprm[0] = TURNTABLE_KV
    motor.biasprm[:3] = [0.0, 0.0, -TURNTABLE_KV]
    motor.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    motor.forcerange = [-TURNTABLE_TORQUE, TURNTABLE_TORQUE]
    motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    motor.ctrlrange = [0.0, TURNTABLE_SPEED]

    # Door: body frame on the hinge axis (the back face's left edge), axes as the cabinet's.
    leaf_pos = np.array([-DOOR_GAP, DOOR_HINGE[1], 0.0])
    door = cab.add_body(name="microwave_door", pos=leaf_pos.tolist())
    door.add_joint(
        name="microwave_door_hinge",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[0.0, 0.0, -1.0],  # positive: the free edge swings towards the robot
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        range=[angle(HINGE_RANGE[0]), angle(HINGE_RANGE[1])],
        damping=[c.hinge_damping, 0.0, 0.0],
        frictionloss=c.hinge_frictionloss,
        armature=HINGE_ARMATURE,
    )
    t = GRIP.thickness
    door_height = DOOR_Z[1] - DOOR_Z[0]
    panel_width = DOOR_WIDTH - GRIP.width
    volume = t * door_height * DOOR_WIDTH
    density = c.door_mass / volume
    # The leaf between the hinge and the grip: a frame round a glass pane (full
    # thickness, collides like the frame; see-through, so a camera sees the
    # cavity's light and turntable with the door shut).
    y_in, y_out = -panel_width, 0.0
    z_lo, z_hi = DOOR_Z
    wy, wz = WINDOW_MARGIN
    pieces = (
        ("microwave_door_frame_bottom", (y_in, y_out), (z_lo, z_lo + wz), shell),
        ("microwave_door_frame_top", (y_in, y_out), (z_hi - wz, z_hi), shell),
        ("microwave_door_frame_latch", (y_in, y_in + wy), (z_lo + wz, z_hi - wz), shell),
        ("microwave_door_frame_hinge", (y_out - wy, y_out), (z_lo + wz, z_hi - wz), shell),
        ("microwave_door_glass", (y_in + wy, y_out - wy), (z_lo + wz, z_hi - wz), GLASS_RGBA),
    )
    for name, ys, zs, rgba in pieces:
        size = np.array([t, ys[1] - ys[0], zs[1] - zs[0]]) / 2
        door.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=[-t / 2, (ys[0] + ys[1]) / 2, (zs[0] + zs[1]) / 2],
            size=size.tolist(),
            mass=float(density * 8 * np.prod(size)),
            rgba=rgba,
        )
    grip_origin = [-t, -DOOR_WIDTH, GRIP_HEIGHT]  # front face, free edge, pocket middle
    add_recessed_grip(
        door,
        "microwave_grip",
        grip_origin,
        np.eye(3),
        DOOR_Z[0] - GRIP_HEIGHT,
        DOOR_Z[1] - GRIP_HEIGHT,
        GRIP,
        density,
        rgba=shell,
    )
    # the catch's tongue from the door's back face to the strike (visual: the strike collides)
    door.add_geom(
        name="microwave_door_tongue",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[0.015, CATCH_POS[1] - DOOR_HINGE[1], CATCH_POS[2] - 0.006],
        size=[0.015, 0.006, 0.002],
        rgba=[0.6, 0.6, 0.62, 1.0],
        contype=0,
        conaffinity=0,
        mass=0.0,
    )
    add_catch(spec, cab, door, "microwave_catch", CATCH_POS, CATCH_ROT, leaf_pos, catch_params(c))
    spec.add_exclude(bodyname1="microwave_cabinet", bodyname2="microwave_door")

    # Start button on the panel's face.
    bq = np.zeros(4)
    mujoco.mju_mat2Quat(bq, _BUTTON_ROT.ravel())
    add_push_button(spec, cab, "microwave_button", BUTTON_POS, bq, button_params(c), rgba=(0.2, 0.7, 0.3, 1.0))

    # Package, standing on the counter.
    pkg = spec.worldbody.add_body(
        name="microwave_package",
        pos=[front + c.package_setback, c.package_y, h + PACKAGE_HALF[2]],
        quat=[math.cos(c.package_yaw / 2), 0.0, 0.0, math.sin(c.package_yaw / 2)],
    )
    pkg.add_freejoint(name="microwave_package_free")
    pkg.add_geom(
        name="microwave_package_box",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=list(PACKAGE_HALF),
        mass=c.package_mass,
        rgba=[*c.package_rgb, 1.0],
        friction=list(PACKAGE_FRICTION),
        condim=4,
        solref=FREE_OBJECT_SOLREF,
        solimp=FREE_OBJECT_SOLIMP,
    )
    pkg.add_geom(
        name="microwave_package_label",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[0.0, -PACKAGE_HALF[1] - 0.0005, 0.015],
        size=[0.05, 0.0005, 0.03],
        rgba=[0.95, 0.9, 0.3, 1.0],
        contype=0,
        conaffinity=0,
        mass=0.0,
    )

    # A spot light behind and above the robot, aimed at the counter.
    add_room_light(
        spec, "microwave_room_light", [c.microwave_x - 2.0, -0.2, 2.4], [c.microwave_x, -0.1, h], c.light_intensity
    )


def microwave_scene_spec(config: MicrowaveConfig | None = None) -> mujoco.MjSpec:
    """A microwave-only scene: floor, counter, microwave, package and the physics options.

    For tests, benchmarks and viewing; the task environment adds the same to the robot's spec.
    """
    spec = mujoco.MjSpec()
    spec.modelname = "microwave_scene"
    spec.compiler.degree = False
    configure_physics(spec)
    add_floor(spec, 3.0)
    add_microwave(spec, config if config is not None else MicrowaveConfig())
    return spec
