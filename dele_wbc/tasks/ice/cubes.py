"""The ice: :data:`CUBE_COUNT` loose cubes with chamfered edges.

Each cube (``ice_cube_NN``, a free body) is a convex mesh: a cube of edge
``cube_size`` with every edge chamfered by ``CUBE_CHAMFER`` of it
(:func:`cube_vertices`), so a ramp pushed at a cube meets a chamfer at 45 degrees
and lifts it onto the ramp, where a sharp edge pressed against the next cube or a
wall jams. The mass is the whole (unchamfered) cube's at ice's density; the
config's friction (the geoms' priority makes it the friction of every contact a
cube has); contacts as stiff and as critically damped as every free object's (no
bounce); condim 3 (no torsional or rolling friction to solve for). Where they start
is the scene's (:func:`~.scene.cube_starts`).
"""

from __future__ import annotations

import itertools

import mujoco
import numpy as np

from ..physics import FREE_OBJECT_SOLIMP, FREE_OBJECT_SOLREF
from .config import IceConfig

__all__ = ["CUBE_CHAMFER", "CUBE_COUNT", "CUBE_GRID", "ICE_DENSITY", "add_cubes", "cube_name", "cube_vertices"]

CUBE_COUNT = 24
"""How many ice cubes the bin holds (``docs/tasks.md``: chosen for the simulation's speed)."""
CUBE_CHAMFER = 0.24
"""Each cube edge's chamfer, a fraction of the cube's edge (a tray cube's rounded edges): a
ramp pushed at a cube meets a chamfer and lifts it, where a sharp edge jams."""
CUBE_GRID = (2, 4, 3)
"""Their start: columns along x, along y, and layers (a pile at the bin's back)."""
ICE_DENSITY = 917.0
"""[kg/m^3]."""


def cube_name(i: int) -> str:
    """The body and geom name of cube ``i``."""
    return f"ice_cube_{i:02d}"


def cube_vertices(size: float) -> np.ndarray:
    """(24, 3) vertices of a cube of edge ``size`` with every edge chamfered by
    ``CUBE_CHAMFER * size`` (their convex hull is the cube's collision shape) [m]."""
    h, k = size / 2, size / 2 - CUBE_CHAMFER * size
    corners = {
        tuple(sign * v for sign, v in zip(signs, perm, strict=True))
        for perm in set(itertools.permutations((h, k, k)))
        for signs in itertools.product((-1.0, 1.0), repeat=3)
    }
    return np.array(sorted(corners))


def add_cubes(spec: mujoco.MjSpec, c: IceConfig, starts: np.ndarray) -> None:
    """Add the cubes to ``spec``, cube ``i`` centred at ``starts[i]`` (world, [m]), level."""
    s = c.cube_size
    spec.add_mesh(name="ice_cube_mesh", uservert=cube_vertices(s).ravel().tolist())
    for i, p in enumerate(starts):
        body = spec.worldbody.add_body(name=cube_name(i), pos=p.tolist())
        body.add_freejoint(name=f"{cube_name(i)}_free")
        body.add_geom(
            name=cube_name(i),
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname="ice_cube_mesh",
            mass=ICE_DENSITY * s**3,
            rgba=[0.85, 0.93, 1.0, 0.8],
            friction=[c.cube_friction, 0.005, 0.0001],
            condim=3,
            priority=1,  # the cube's friction is every one of its contacts'
            solref=FREE_OBJECT_SOLREF,
            solimp=FREE_OBJECT_SOLIMP,
        )
