"""The add-ice scene: a counter, an ice bin under a hinged lid, loose ice, a scoop and a cup.

Layout, seen from above (world frame: the robot starts near the origin facing
+x, y to its left)::

                  ^ +x          lid hinge (back top edge of the bin)
          +-------|-------+
   cup    |  ice bin      |     scoop: bowl away from the robot,
   [ ]    |  (cubes)      |     [bowl]=== handle towards the right hand
          +===bar=========+
   y > 0   counter front edge x = counter_x                y < 0

Bin (``ice_bin``, static on the counter): an open box, inside ``BIN_INNER``
(200 x 260 x 100 mm), walls and floor ``BIN_WALL`` thick. Its frame: origin at
its front face's bottom middle, axes as the world's.

Lid (``ice_lid``, a child of the bin): a plate over the bin hinged along the
bin's back top edge (:mod:`~dele_wbc.tasks.articulated.hinge`, axis +y, so a
positive angle lifts its front edge), reaching ``LID_LIP`` beyond the bin's
front face (a lip a hand lifts from below), with a bar on two posts near its
front edge. Its range ends at ``LID_STOP`` (105
degrees), past vertical. The hinge is a friction stay (``lid_frictionloss``
above the weight's moment near vertical): a lid lifted past 45-76 degrees (where
its weight's moment, 0.3-0.6 N m shut, falls below the friction) stays where it
is let go; below that its weight closes it, slowed by the soft-close damping. A
free hand lifts the lid once and lets go, the lid stays out of the scoop's way
while both hands work (one holds the cup, the other the scoop), and a hand
closes it by pushing its top edge back past the stay. The 0 stop is the
closed lid, 1 mm above the walls.

Ice (:mod:`.cubes`: :data:`CUBE_COUNT` loose cubes with chamfered edges). They start
stacked three high on a 2 x 4 grid in the back of the bin,
leaving its front ``PILE_SETBACK`` of floor free for a bowl to enter by.

Scoop (``ice_scoop``, a free body lying on the counter): a bowl (``BOWL_INNER``,
90 x 75 mm, side walls 55 mm above its floor, so a layer of cubes lies below
their tops, and a 5 mm lip at its open front) and a 150 mm handle (``HANDLE``)
from the top of its back wall towards the robot, its axis 125 mm above the
counter, so that a hand holding its end clears the bin's 112 mm wall while the
bowl lies level on the bin's floor. Frame: origin under the bowl's floor
centre, x from the handle to the lip, z up. Level, cubes lie on the floor
inside the walls (ice's friction lets them slide to the walls); tipped forward,
they rest on the lip up to 20 degrees nose down (the lip, 5 mm, meets their
chamfers, so they roll over it from about 25 degrees); at 80 degrees the bowl
empties. The handle's friction is the pads' grip (1.0, condim 4).

Cup (``ice_cup``, a free body on the counter): a square tumbler, 72 mm outside,
4 mm walls, 100 mm tall, open top; frame origin at its bottom's centre, z up.

Every wall is a box (fast, and a box's thickness is what a cube meets). Every
element is named ``ice_*``; the controller keeps the robot off all but the
cubes (``OBSTACLE_PREFIXES``), the hands off all but those they work
(``HAND_CONTACTS``).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ..articulated.hinge import HingeParams, add_hinge
from ..lighting import add_room_light
from ..physics import FREE_OBJECT_SOLIMP, FREE_OBJECT_SOLREF, add_floor, configure_physics
from .config import IceConfig
from .cubes import CUBE_CHAMFER, CUBE_COUNT, CUBE_GRID, ICE_DENSITY, add_cubes, cube_name, cube_vertices

__all__ = [
    "BIN_INNER",
    "BIN_WALL",
    "BOWL_INNER",
    "BOWL_WALL",
    "CUBE_CHAMFER",
    "CUBE_COUNT",
    "CUP_INNER",
    "HAND_CONTACTS",
    "HANDLE",
    "ICE_DENSITY",
    "LID_LIP",
    "LID_STOP",
    "LID_THICKNESS",
    "OBSTACLE_PREFIXES",
    "PILE_SETBACK",
    "add_ice",
    "bin_origin",
    "cube_name",
    "cube_starts",
    "cube_vertices",
    "ice_scene_spec",
    "lid_hinge_params",
]

COUNTER_DEPTH = 0.65
COUNTER_Y = (-0.75, 0.70)

BIN_INNER = (0.20, 0.26, 0.10)
"""Inside of the bin [m]: depth (x), width (y), height (z) above its floor."""
BIN_WALL = 0.012
"""Thickness of the bin's walls and floor [m]."""
BIN_OUTER = (BIN_INNER[0] + 2 * BIN_WALL, BIN_INNER[1] + 2 * BIN_WALL, BIN_INNER[2] + BIN_WALL)

LID_GAP = 0.001  # the closed lid's underside above the walls' tops
LID_THICKNESS = 0.012
LID_OVERHANG = 0.01  # beyond the bin's side faces
LID_LIP = 0.03
"""How far the lid reaches beyond the bin's front face [m]: the lip a hand lifts it by from below."""
LID_STOP = math.radians(105.0)
"""The lid's open stop [rad]: past vertical, so the lid rests open on it."""
LID_BAR = (0.04, 0.12, 0.018, 0.045)
"""The lid's bar: its axis behind the lid's front edge, length, square section, axis above the lid's top [m]."""
LID_ARMATURE = 0.01

BOWL_INNER = (0.09, 0.075)
"""The scoop bowl's floor inside its walls [m]: along the scoop (x), across (y)."""
BOWL_WALL = 0.005
"""Thickness of the bowl's floor and walls [m]."""
BOWL_SIDE = 0.060
"""Top of the bowl's side walls above the scoop's origin [m]."""
BOWL_LIP = 0.010
"""Top of the bowl's front lip above the scoop's origin [m]."""
HANDLE = (0.15, 0.022, 0.018, 0.125)
"""The scoop's handle: length (x, from the back wall towards the robot), width (y),
height (z), its axis above the scoop's origin [m]."""
RAMP = (math.radians(25.0), 0.003)
"""The ramp before the lip: its slope and thickness [rad, m]; pushed along a floor, it slides under cubes."""
BOWL_DENSITY = 1500.0  # a polycarbonate scoop [kg/m^3]
HANDLE_MASS = 0.03  # [kg]
SCOOP_FRICTION = (0.5, 0.005, 0.0001)
HANDLE_FRICTION = (1.0, 0.01, 0.0001)

CUP_OUTER = 0.072
CUP_WALL = 0.004
CUP_BOTTOM = 0.006
CUP_HEIGHT = 0.10
CUP_INNER = (CUP_OUTER / 2 - CUP_WALL, CUP_BOTTOM, CUP_HEIGHT)
"""The cup's inside in its frame: half width [m], floor and rim heights [m]."""
CUP_FRICTION = (0.8, 0.01, 0.0001)

PILE_SETBACK = 0.11
"""The pile's front behind the bin's inside front face [m]: the floor a bowl enters the bin by."""

STATIC_PREFIXES = ("ice_counter", "ice_bin")
"""The static geoms: the counter and the bin."""
MOVING_PREFIXES = ("ice_lid", "ice_scoop", "ice_cup")
"""The parts that move and that the robot works: the lid with its bar, the scoop, the cup."""
OBSTACLE_PREFIXES = STATIC_PREFIXES + MOVING_PREFIXES
"""What the controller keeps the robot off (the cubes are not: the scoop digs into them)."""
HAND_CONTACTS = ("ice_lid", "ice_scoop_handle", "ice_cup")
"""What the hands may touch: the lid (lifted by its lip, pulled by its bar), the scoop's handle and the cup."""


def lid_hinge_params(config: IceConfig) -> HingeParams:
    """The lid's hinge: axis +y in the lid's frame, 0 to ``LID_STOP``, the config's damping and friction."""
    return HingeParams(
        axis=(0.0, 1.0, 0.0),
        range=(0.0, LID_STOP),
        damping=config.lid_damping,
        frictionloss=config.lid_frictionloss,
        armature=LID_ARMATURE,
    )


def bin_origin(config: IceConfig) -> np.ndarray:
    """The bin frame's origin in the world [m] (its front face's bottom middle)."""
    return np.array([config.counter_x + config.bin_setback, config.bin_y, config.counter_height])


def cube_starts(config: IceConfig) -> np.ndarray:
    """(CUBE_COUNT, 3) start centres of the cubes in the world [m]: the grid of ``CUBE_GRID``
    over the bin's floor behind ``PILE_SETBACK``."""
    nx, ny, nz = CUBE_GRID
    s = config.cube_size
    pitch_x, pitch_y = (BIN_INNER[0] - PILE_SETBACK) / nx, BIN_INNER[1] / ny
    out = []
    for k in range(nz):
        for i in range(nx):
            for j in range(ny):
                x = BIN_WALL + PILE_SETBACK + (i + 0.5) * pitch_x
                y = -BIN_INNER[1] / 2 + (j + 0.5) * pitch_y
                z = BIN_WALL + s / 2 + k * (s + 0.0005) + 0.0002
                out.append((x, y, z))
    return bin_origin(config) + np.array(out[:CUBE_COUNT])


def _box(body, name, xs, ys, zs, rgba, **kw) -> mujoco.MjsGeom:
    lo = np.array([xs[0], ys[0], zs[0]], float)
    hi = np.array([xs[1], ys[1], zs[1]], float)
    return body.add_geom(
        name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=(lo + hi) / 2, size=(hi - lo) / 2, rgba=rgba, **kw
    )


def _volume(xs, ys, zs) -> float:
    return (xs[1] - xs[0]) * (ys[1] - ys[0]) * (zs[1] - zs[0])


def _yaw_quat(yaw: float) -> list[float]:
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


def add_ice(spec: mujoco.MjSpec, config: IceConfig) -> None:
    """Add the counter, the bin and its lid, the ice, the scoop, the cup and the light to ``spec``.

    Angles are written in ``spec.compiler``'s unit. The robot start offset in
    ``config`` is the environment's to apply.
    """
    c = config
    h = c.counter_height
    _add_counter(spec, c)
    _add_bin(spec, c)
    _add_scoop(spec, c)
    _add_cup(spec, c)
    add_cubes(spec, c, cube_starts(c))
    source, target = [c.counter_x - 1.6, -0.2, 2.4], [c.counter_x + 0.2, 0.0, h]
    add_room_light(spec, "ice_room_light", source, target, c.light_intensity)


def _add_counter(spec: mujoco.MjSpec, c: IceConfig) -> None:
    body = spec.worldbody.add_body(name="ice_counter_body")
    _box(
        body,
        "ice_counter",
        (c.counter_x, c.counter_x + COUNTER_DEPTH),
        COUNTER_Y,
        (0.0, c.counter_height),
        (*c.counter_rgb, 1.0),
        friction=[0.8, 0.01, 0.0001],
    )


def _add_bin(spec: mujoco.MjSpec, c: IceConfig) -> None:
    rgba = (*c.bin_rgb, 1.0)
    (dx, dy, dz), t = BIN_OUTER, BIN_WALL
    hy = dy / 2
    body = spec.worldbody.add_body(name="ice_bin", pos=bin_origin(c).tolist())
    for name, xs, ys, zs in (
        ("ice_bin_floor", (0.0, dx), (-hy, hy), (0.0, t)),
        ("ice_bin_front", (0.0, t), (-hy, hy), (t, dz)),
        ("ice_bin_back", (dx - t, dx), (-hy, hy), (t, dz)),
        ("ice_bin_left", (t, dx - t), (hy - t, hy), (t, dz)),
        ("ice_bin_right", (t, dx - t), (-hy, -hy + t), (t, dz)),
    ):
        _box(body, name, xs, ys, zs, rgba, friction=[0.5, 0.005, 0.0001])

    # Lid: its frame on the hinge axis, at the back top edge; the plate reaches forward (-x).
    lid = body.add_body(name="ice_lid", pos=[dx, 0.0, dz + LID_GAP])
    add_hinge(lid, "ice_lid_hinge", lid_hinge_params(c), spec.compiler.degree)
    length, wy = dx + LID_LIP, hy + LID_OVERHANG
    bar_x, bar_len, bar_sec, bar_z = LID_BAR
    front = -length
    plate = ((front, 0.0), (-wy, wy), (0.0, LID_THICKNESS))
    bar = ((front + bar_x - bar_sec / 2, front + bar_x + bar_sec / 2), (-bar_len / 2, bar_len / 2))
    bar_zs = (LID_THICKNESS + bar_z - bar_sec / 2, LID_THICKNESS + bar_z + bar_sec / 2)
    post_zs = (LID_THICKNESS, bar_zs[0])
    handle_mass = 0.05
    _box(lid, "ice_lid_plate", *plate, rgba, mass=c.lid_mass - handle_mass)
    _box(lid, "ice_lid_bar", bar[0], bar[1], bar_zs, (0.3, 0.3, 0.32, 1.0), mass=0.6 * handle_mass)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        ys = tuple(sorted((sign * (bar_len / 2 - 0.012), sign * bar_len / 2)))
        _box(lid, f"ice_lid_post_{side}", bar[0], ys, post_zs, (0.3, 0.3, 0.32, 1.0), mass=0.2 * handle_mass)
    lid.add_site(name="ice_lid_bar_site", pos=[front + bar_x, 0.0, LID_THICKNESS + bar_z])
    spec.add_exclude(bodyname1="ice_bin", bodyname2="ice_lid")  # the hinge's 0 stop holds it shut


def _add_scoop(spec: mujoco.MjSpec, c: IceConfig) -> None:
    (ix, iy), t = BOWL_INNER, BOWL_WALL
    hx, hy = ix / 2, iy / 2
    pos = [c.counter_x + c.scoop_setback, c.scoop_y, c.counter_height]
    body = spec.worldbody.add_body(name="ice_scoop", pos=pos, quat=_yaw_quat(c.scoop_yaw))
    body.add_freejoint(name="ice_scoop_free")
    length, width, height, axis_z = HANDLE
    rgba = (0.75, 0.77, 0.80, 1.0)
    stiff = {"solref": FREE_OBJECT_SOLREF, "solimp": FREE_OBJECT_SOLIMP}
    back_top = axis_z + height / 2
    for name, xs, ys, zs in (
        ("ice_scoop_floor", (-hx - t, hx + t), (-hy - t, hy + t), (0.0, t)),
        ("ice_scoop_back", (-hx - t, -hx), (-hy - t, hy + t), (t, back_top)),
        ("ice_scoop_left", (-hx, hx + t), (hy, hy + t), (t, BOWL_SIDE)),
        ("ice_scoop_right", (-hx, hx + t), (-hy - t, -hy), (t, BOWL_SIDE)),
        ("ice_scoop_lip", (hx, hx + t), (-hy, hy), (t, BOWL_LIP)),
    ):
        mass = BOWL_DENSITY * _volume(xs, ys, zs)
        _box(body, name, xs, ys, zs, rgba, mass=mass, friction=list(SCOOP_FRICTION), **stiff)
    # the ramp before the lip: its leading edge at the floor's bottom, its top meeting the lip's
    slope, thick = RAMP
    run = (BOWL_LIP - thick * math.cos(slope)) / math.sin(slope)
    axis = np.array([math.cos(slope), 0.0, -math.sin(slope)])
    normal = np.array([math.sin(slope), 0.0, math.cos(slope)])
    edge = np.array([hx + t + run * math.cos(slope) + thick * math.sin(slope), 0.0, 0.0])
    centre = edge - axis * run / 2 + normal * thick / 2
    body.add_geom(
        name="ice_scoop_ramp",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=centre,
        size=[run / 2, hy, thick / 2],
        quat=[math.cos(slope / 2), 0.0, math.sin(slope / 2), 0.0],
        rgba=rgba,
        mass=BOWL_DENSITY * run * 2 * hy * thick,
        friction=list(SCOOP_FRICTION),
        **stiff,
    )
    xs = (-hx - t - length, -hx - t)
    _box(
        body,
        "ice_scoop_handle",
        xs,
        (-width / 2, width / 2),
        (axis_z - height / 2, axis_z + height / 2),
        (0.15, 0.15, 0.17, 1.0),
        mass=HANDLE_MASS,
        friction=list(HANDLE_FRICTION),
        condim=4,
        **stiff,
    )
    body.add_site(name="ice_scoop_handle_site", pos=[xs[0] + 0.05, 0.0, axis_z])


def _add_cup(spec: mujoco.MjSpec, c: IceConfig) -> None:
    o, t = CUP_OUTER / 2, CUP_WALL
    pos = [c.counter_x + c.cup_setback, c.cup_y, c.counter_height]
    body = spec.worldbody.add_body(name="ice_cup", pos=pos)
    body.add_freejoint(name="ice_cup_free")
    pieces = (
        ("ice_cup_bottom", (-o, o), (-o, o), (0.0, CUP_BOTTOM)),
        ("ice_cup_front", (-o, -o + t), (-o, o), (CUP_BOTTOM, CUP_HEIGHT)),
        ("ice_cup_back", (o - t, o), (-o, o), (CUP_BOTTOM, CUP_HEIGHT)),
        ("ice_cup_left", (-o + t, o - t), (o - t, o), (CUP_BOTTOM, CUP_HEIGHT)),
        ("ice_cup_right", (-o + t, o - t), (-o, -o + t), (CUP_BOTTOM, CUP_HEIGHT)),
    )
    total = sum(_volume(xs, ys, zs) for _, xs, ys, zs in pieces)
    for name, xs, ys, zs in pieces:
        _box(
            body,
            name,
            xs,
            ys,
            zs,
            (*c.cup_rgb, 1.0),
            mass=c.cup_mass * _volume(xs, ys, zs) / total,
            friction=list(CUP_FRICTION),
            condim=4,
            solref=FREE_OBJECT_SOLREF,
            solimp=FREE_OBJECT_SOLIMP,
        )


def ice_scene_spec(config: IceConfig | None = None) -> mujoco.MjSpec:
    """An ice-only scene: floor, counter, bin, lid, ice, scoop, cup and the physics options.

    For tests, benchmarks and viewing; the task environment adds the same to the robot's spec.
    """
    spec = mujoco.MjSpec()
    spec.modelname = "ice_scene"
    spec.compiler.degree = False
    configure_physics(spec)
    add_floor(spec, 3.0)
    add_ice(spec, config if config is not None else IceConfig())
    return spec
