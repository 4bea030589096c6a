"""The Pepsi scene: a refrigerator with a sealed door, a pull bar, shelves and cans, on MjSpec.

Layout, seen from above (world frame: the robot starts near the origin facing
+x, y to its left, floor z = 0)::

          +x ^       back wall
             |   +---------------------+
             |   |            (B)      |   can shelf: back-row distractor B,
             |   |      (T)     (R)    |   target T and front distractor R
             |   +=====================+   front (gasket) plane x = fridge_x
             |    |]  door, closed    o    o: hinge axis (the cabinet's right side)
             |     ^ pull bar                  the door swings open towards the robot,
                                               to its right (-y)
        <- +y (robot's left)                         -y (robot's right) ->
                            robot, at the origin

- Cabinet (``pepsi_fridge``, static): ``door_width`` wide, ``CABINET_DEPTH`` deep,
  ``CABINET_HEIGHT`` tall, walls ``WALL`` thick, open at the front plane x =
  ``fridge_x``; three shelves, the can shelf's top at ``shelf_height`` and one
  ``SHELF_PITCH`` above and below it. Its interior volume (the box the cans
  must leave) is :func:`interior_box`.
- Door (``pepsi_door``): a slab ``DOOR_THICKNESS`` thick in front of the
  cabinet (a ``DOOR_GAP`` clear of the front plane when closed), hinged on
  ``pepsi_door_hinge`` (axis +z) along its outer face's right edge at y =
  ``hinge_y``, so positive angles swing its free (left) edge towards the robot
  and to the right; the inner corner at the hinge then moves on a circle that
  never enters the cabinet. The lower limit 0 is the closed stop (a joint limit
  with a firm ``STOP_SOLREF``: the door closes on the gasket plane without
  touching the cabinet geoms); the upper limit ``HINGE_RANGE[1]`` is the
  hinge's own stop. No closer: damping and dry friction keep the door where
  it is left.
- Seal (``pepsi_door_seal``, :mod:`..articulated.seal`): the gasket's closing
  moment, ``seal_moment`` from the stop to 1 degree, none beyond 2 degrees.
- Pull bar (``pepsi_handle_*``, :mod:`..articulated.pull_handle`): vertical,
  ``HANDLE.length`` long, on the door's outer face ``HANDLE_INSET`` from its
  free edge, its middle at ``handle_height``. Its site ``pepsi_handle_site``:
  x up along the bar, z out of the door towards the robot (closed: -x world).
- Grab rail (``pepsi_door_rail_*``): a vertical bar on the door's inner face,
  ``RAIL_RADIUS`` from the hinge, standing ``RAIL.standoff`` (75 mm) off the
  face, as a door bin's front rail does: room for an open gripper's finger
  behind it, so a hand can take the opened door from its inner side along the
  leaf (the only side it can reach once the door is wide open) to swing it
  further or back. Closed, it sits inside the cabinet's opening, in front of
  the shelves (which start ``SHELF_SETBACK`` behind the front plane).
- Cans (``pepsi_can_target``, ``pepsi_can_back``, ``pepsi_can_right``): free
  bodies (cylinders 66 x 122 mm, ``can_mass``) standing on the can shelf,
  held there by gravity and friction only. The target is blue (Pepsi), the
  others red and green. Their contacts are stiff enough (the free objects' ``FREE_OBJECT_SOLREF``) that a
  can held at 30 N per pad sinks into a pad well under a millimetre.

Every element is named ``pepsi_*``.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ..articulated.pull_handle import PullHandleParams, add_pull_handle
from ..articulated.seal import SealParams, add_seal
from ..lighting import add_room_light
from ..physics import FREE_OBJECT_SOLIMP, FREE_OBJECT_SOLREF, add_floor, configure_physics
from .config import CAN_HALF_HEIGHT, CAN_RADIUS, PepsiConfig

__all__ = [
    "CABINET_DEPTH",
    "CABINET_HEIGHT",
    "CAN_NAMES",
    "DOOR_GAP",
    "DOOR_THICKNESS",
    "HANDLE",
    "HANDLE_INSET",
    "HINGE_RANGE",
    "RAIL",
    "RAIL_RADIUS",
    "WALL",
    "add_fridge",
    "can_positions",
    "fridge_scene_spec",
    "handle_radius",
    "hinge_axis_point",
    "interior_box",
    "seal_params",
]

CABINET_DEPTH = 0.62
CABINET_HEIGHT = 1.75
WALL = 0.03
SHELF_THICKNESS = 0.02
SHELF_PITCH = 0.40
DOOR_THICKNESS = 0.05
DOOR_GAP = 0.003
DOOR_FLOOR_GAP = 0.01
HANDLE_INSET = 0.05  # bar axis to the door's free edge
HANDLE = PullHandleParams()
RAIL = PullHandleParams(length=0.25, standoff=0.075, mass=0.15)
RAIL_RADIUS = 0.44  # grab rail axis to the hinge axis, along the door
SHELF_SETBACK = 0.10  # the shelves start this far behind the front plane, clear of the rail
HINGE_RANGE = (0.0, math.radians(110.0))
HINGE_ARMATURE = 0.05
STOP_SOLREF = (0.005, 1.0)
CAN_NAMES = ("pepsi_can_target", "pepsi_can_back", "pepsi_can_right")
CAN_FRICTION = (0.8, 0.01, 0.0001)
SHELF_FRICTION = (0.6, 0.005, 0.0001)
SHELF_RGBA = (0.85, 0.92, 0.95, 0.6)


def seal_params(config: PepsiConfig) -> SealParams:
    """The door seal of ``config``: ``seal_moment`` up to 1 degree, none beyond 2."""
    return SealParams(holding_moment=config.seal_moment)


def hinge_axis_point(config: PepsiConfig) -> np.ndarray:
    """A point on the door's hinge axis at floor height (world) [m]."""
    return np.array([config.fridge_x - DOOR_GAP - DOOR_THICKNESS, config.hinge_y, 0.0])


def handle_radius(config: PepsiConfig) -> float:
    """Distance from the hinge axis to the pull bar's foot on the door's face [m]."""
    return config.door_width - HANDLE_INSET


def interior_box(config: PepsiConfig) -> tuple[np.ndarray, np.ndarray]:
    """The cabinet's interior, ``(low, high)`` corners of a world-aligned box [m]:
    from the front plane to the back wall, wall to wall, floor to roof."""
    y0 = config.fridge_y - config.door_width / 2 + WALL
    y1 = config.fridge_y + config.door_width / 2 - WALL
    x0, x1 = config.fridge_x, config.fridge_x + CABINET_DEPTH - WALL
    return np.array([x0, y0, WALL]), np.array([x1, y1, CABINET_HEIGHT - WALL])


def can_positions(config: PepsiConfig) -> dict[str, np.ndarray]:
    """World position of each can's centre, by body name, as it stands on the shelf [m]."""
    z = config.shelf_height + CAN_HALF_HEIGHT
    y_t = config.fridge_y + config.target_offset_y
    x = config.fridge_x
    return {
        "pepsi_can_target": np.array([x + config.target_depth, y_t, z]),
        "pepsi_can_back": np.array([x + config.back_depth, y_t - config.back_gap, z]),
        "pepsi_can_right": np.array([x + config.right_depth, y_t - config.right_gap, z]),
    }


def add_fridge(spec: mujoco.MjSpec, config: PepsiConfig) -> None:
    """Add the cabinet, its shelves, the door with its seal and bar, the cans and a light.

    Angles are written in the unit of ``spec.compiler``. The robot start
    offset in ``config`` is applied by the environment, not here.
    """
    angle = math.degrees if spec.compiler.degree else float
    W, D, H = config.door_width, CABINET_DEPTH, CABINET_HEIGHT
    rgba = (*config.cabinet_rgb, 1.0)
    inner_rgba = (*(0.95 * c for c in config.cabinet_rgb), 1.0)

    # Cabinet, in a frame at (fridge_x, fridge_y, 0): x from the front plane back, y centred.
    cab = spec.worldbody.add_body(name="pepsi_fridge", pos=[config.fridge_x, config.fridge_y, 0.0])
    for name, xs, ys, zs in (
        ("pepsi_fridge_back", (D - WALL, D), (-W / 2, W / 2), (0.0, H)),
        ("pepsi_fridge_left", (0.0, D - WALL), (W / 2 - WALL, W / 2), (0.0, H)),
        ("pepsi_fridge_right", (0.0, D - WALL), (-W / 2, -W / 2 + WALL), (0.0, H)),
        ("pepsi_fridge_top", (0.0, D - WALL), (-W / 2 + WALL, W / 2 - WALL), (H - WALL, H)),
        ("pepsi_fridge_bottom", (0.0, D - WALL), (-W / 2 + WALL, W / 2 - WALL), (0.0, WALL)),
    ):
        _box(cab, name, xs, ys, zs, rgba if name != "pepsi_fridge_bottom" else inner_rgba)
    for i, top in enumerate(
        (config.shelf_height - SHELF_PITCH, config.shelf_height, config.shelf_height + SHELF_PITCH)
    ):
        shelf = _box(
            cab,
            f"pepsi_fridge_shelf_{i}",
            (SHELF_SETBACK, D - WALL),
            (-W / 2 + WALL, W / 2 - WALL),
            (top - SHELF_THICKNESS, top),
            SHELF_RGBA,
        )
        shelf.friction = SHELF_FRICTION

    # Door: body frame on the hinge axis (outer face, right edge), axes as world.
    door = spec.worldbody.add_body(name="pepsi_door", pos=hinge_axis_point(config).tolist())
    door.add_joint(
        name="pepsi_door_hinge",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[0.0, 0.0, 1.0],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        range=[angle(HINGE_RANGE[0]), angle(HINGE_RANGE[1])],
        damping=[config.hinge_damping, 0.0, 0.0],
        frictionloss=config.hinge_frictionloss,
        armature=HINGE_ARMATURE,
        solref_limit=STOP_SOLREF,
    )
    door_h = H - 2 * DOOR_FLOOR_GAP
    door.add_geom(
        name="pepsi_door_panel",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[DOOR_THICKNESS / 2, W / 2, DOOR_FLOOR_GAP + door_h / 2],
        size=[DOOR_THICKNESS / 2, W / 2, door_h / 2],
        mass=config.door_mass,
        rgba=rgba,
    )
    add_pull_handle(
        door,
        "pepsi_handle",
        HANDLE,
        pos=[0.0, handle_radius(config), config.handle_height],
        normal=[-1.0, 0.0, 0.0],
        axis=[0.0, 0.0, 1.0],
    )
    add_pull_handle(
        door,
        "pepsi_door_rail",
        RAIL,
        pos=[DOOR_THICKNESS, RAIL_RADIUS, config.handle_height],
        normal=[1.0, 0.0, 0.0],
        axis=[0.0, 0.0, 1.0],
    )
    add_seal(spec, "pepsi_door_hinge", "pepsi_door_seal", seal_params(config))

    # Cans: free bodies standing on the can shelf.
    colours = {
        "pepsi_can_target": config.target_rgb,
        "pepsi_can_back": config.back_rgb,
        "pepsi_can_right": config.right_rgb,
    }
    for name, pos in can_positions(config).items():
        can = spec.worldbody.add_body(name=name, pos=pos.tolist())
        can.add_freejoint(name=f"{name}_free")
        can.add_geom(
            name=f"{name}_body",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[CAN_RADIUS, CAN_HALF_HEIGHT, 0.0],
            mass=config.can_mass,
            rgba=(*colours[name], 1.0),
            condim=4,
            friction=CAN_FRICTION,
            solref=FREE_OBJECT_SOLREF,
            solimp=FREE_OBJECT_SOLIMP,
        )

    # A spot light behind and above the robot, aimed at the fridge.
    add_room_light(
        spec,
        "pepsi_light",
        [config.fridge_x - 2.0, 0.3, 2.6],
        [config.fridge_x, config.fridge_y, 1.0],
        config.light_intensity,
        ambient=0.2,
    )


def fridge_scene_spec(config: PepsiConfig | None = None) -> mujoco.MjSpec:
    """A fridge-only scene: floor, fridge, cans, light and the physics options.

    For tests, benchmarks and viewing; the task environment adds the fridge to
    the robot's spec instead.
    """
    spec = mujoco.MjSpec()
    spec.modelname = "pepsi_scene"
    spec.compiler.degree = False
    configure_physics(spec)
    add_floor(spec, half_size=3.0)
    add_fridge(spec, config if config is not None else PepsiConfig())
    return spec


def _box(body, name, xs, ys, zs, rgba) -> mujoco.MjsGeom:
    """An axis-aligned box spanning the given intervals of ``body``'s frame."""
    lo = np.array([xs[0], ys[0], zs[0]], dtype=float)
    hi = np.array([xs[1], ys[1], zs[1]], dtype=float)
    return body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX, pos=(lo + hi) / 2, size=(hi - lo) / 2, rgba=rgba)
