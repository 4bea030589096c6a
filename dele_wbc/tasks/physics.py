"""Scene pieces every task shares: physics options, the floor, a look-at camera."""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = [
    "FREE_OBJECT_SOLIMP",
    "FREE_OBJECT_SOLREF",
    "add_floor",
    "add_look_at_camera",
    "configure_physics",
    "look_at",
]

FLOOR_RGBA = (0.55, 0.52, 0.48, 1.0)

FREE_OBJECT_SOLREF = (0.005, 1.0)
"""``solref`` of every free object's collision geoms (the cans, the package): a 5 ms
time constant, critically damped, four times stiffer than MuJoCo's default 20 ms,
so that an object squeezed at 30 N per pad or thrown against a wall sinks into it
by millimetres, not centimetres, and does not creep out of a closed hand."""
FREE_OBJECT_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)
"""``solimp`` of every free object's collision geoms: impedance 0.95 at contact,
0.99 from 1 mm of penetration (MuJoCo's default: 0.9 to 0.95 over 1 mm)."""


def configure_physics(spec: mujoco.MjSpec) -> None:
    """Set the options every task assumes (the conventions: ``docs/how_it_works.md``).

    2 ms step, implicitfast integration (stable with joint damping), elliptic
    friction cones and impratio 10 so that grasp contacts do not slip.
    """
    spec.option.timestep = 0.002
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0


def add_floor(spec: mujoco.MjSpec, half_size: float = 6.0, rgba=FLOOR_RGBA) -> mujoco.MjsGeom:
    """A ground plane ``floor`` at z = 0 spanning ``[-half_size, half_size]^2`` [m]."""
    floor = spec.worldbody.add_geom()
    floor.name = "floor"
    floor.type = mujoco.mjtGeom.mjGEOM_PLANE
    floor.size = [half_size, half_size, 0.1]
    floor.rgba = list(rgba)
    return floor


def look_at(eye, target) -> tuple[np.ndarray, np.ndarray]:
    """MuJoCo camera ``xyaxes`` looking from ``eye`` at ``target`` with z up.

    The camera looks along its -z: ``x = forward x e_z``, ``y = x x forward``
    (normalised), so the image's up is the world's up.
    """
    forward = np.asarray(target, float) - np.asarray(eye, float)
    forward /= np.linalg.norm(forward)
    x = np.cross(forward, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(x, forward)
    return x, y


def add_look_at_camera(spec: mujoco.MjSpec, name: str, eye, target, fovy: float) -> mujoco.MjsCamera:
    """A fixed world camera ``name`` at ``eye`` [m] looking at ``target`` [m], ``fovy`` [deg]."""
    x, y = look_at(eye, target)
    cam = spec.worldbody.add_camera()
    cam.name = name
    cam.pos = np.asarray(eye, float)
    R = np.column_stack([x, y, np.cross(x, y)])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, R.flatten())
    cam.quat = quat
    cam.fovy = float(fovy)
    return cam
