"""Geom-pair distances, mink's collision-avoidance rows, and the step guard.

For a pair of geoms (1, 2) at signed distance ``d`` (``mj_geomDistance``, witness
points ``p_1, p_2``, unit normal ``n`` from ``p_1`` to ``p_2``) below the detection
distance, mink's ``CollisionAvoidanceLimit`` gives one inequality on the joint
displacement ``dq`` (here at dt = 1, see ``mink_backend``):

.. math::

    -s\\, n^T (J_2(p_2) - J_1(p_1))\\, dq \\le
        \\begin{cases} g\\,(d - d_{min}) + r & d > d_{min} \\\\ r & \\text{otherwise} \\end{cases}

with ``s = 1`` for ``d >= 0`` and ``s = -1`` in penetration (the witness normal
flips), gain ``g``, relaxation ``r`` and ``J_b(p)`` the translational Jacobian of
the point ``p`` fixed to body ``b``. :meth:`CollisionPairs.rows` builds them with
mink's own ``compute_contact_normal_jacobian`` (a test holds them to
``CollisionAvoidanceLimit.compute_qp_inequalities``), but returns only the rows of
the pairs in range instead of one row per pair, most of them empty.

A broadphase leaves only the pairs worth a ``mj_geomDistance`` call: a pair is
skipped when a lower bound on its distance exceeds the reach. mink's bound is the
bounding spheres' gap ``|x_1 - x_2| - r_1 - r_2``; here it is the distance from one
geom's solid (box, capsule) to the other's bounding sphere, both ways, which is never
looser and keeps a wall (a huge bounding sphere) from passing every pair
(:func:`broadphase`, compiled with numba). The same distances serve the step guard: the rows linearise each distance at
one witness pair, which misses rotations that bring another corner closer (two
boxes face to face), so :meth:`CollisionPairs.allows` checks a step against the
true distances after it: no pair may end below ``min(its distance before, margin -
tolerance)``.
"""

from __future__ import annotations

import mink
import mujoco
import numpy as np
from mink.limits.collision_avoidance_limit import compute_contact_normal_jacobian
from numba import njit

from ..robot import RobotModel
from .config import ControllerConfig

_SPHERE, _CAPSULE, _CYLINDER, _BOX = (
    int(mujoco.mjtGeom.mjGEOM_SPHERE),
    int(mujoco.mjtGeom.mjGEOM_CAPSULE),
    int(mujoco.mjtGeom.mjGEOM_CYLINDER),
    int(mujoco.mjtGeom.mjGEOM_BOX),
)


@njit(cache=True, inline="always")
def solid_distance(kind, size, rbound, xpos, xmat, g, p0, p1, p2):  # pragma: no cover - compiled
    """A lower bound on the distance from the point ``p`` to geom ``g``'s solid.

    Exact for a box (point to oriented box), a capsule (point to segment minus
    radius) and a sphere; a cylinder counts as the capsule that contains it, any
    other shape as its bounding sphere. (Indices, not row views: a view per call
    costs more than the arithmetic.)
    """
    d0, d1, d2 = p0 - xpos[g, 0], p1 - xpos[g, 1], p2 - xpos[g, 2]
    k = kind[g]
    if k == _BOX:
        outside = 0.0
        for j in range(3):  # the point in the box frame: column j of xmat (row-major R)
            excess = abs(xmat[g, j] * d0 + xmat[g, 3 + j] * d1 + xmat[g, 6 + j] * d2) - size[g, j]
            if excess > 0.0:
                outside += excess * excess
        return np.sqrt(outside)
    if k == _CAPSULE or k == _CYLINDER:
        z0, z1, z2 = xmat[g, 2], xmat[g, 5], xmat[g, 8]  # the local z axis carries the segment
        along = min(max(z0 * d0 + z1 * d1 + z2 * d2, -size[g, 1]), size[g, 1])
        a0, a1, a2 = d0 - along * z0, d1 - along * z1, d2 - along * z2
        return np.sqrt(a0 * a0 + a1 * a1 + a2 * a2) - size[g, 0]
    radius = size[g, 0] if k == _SPHERE else rbound[g]
    return np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) - radius


@njit(cache=True)
def broadphase(xpos, xmat, g1, g2, kind, size, rbound, unbounded, reach):  # pragma: no cover - compiled
    """Pairs that may be closer than ``reach``: all but those a lower bound puts beyond it.

    The bound of a pair is the larger of (geom 2's solid to geom 1's centre, minus
    geom 1's bounding radius) and the same the other way round: each geom lies in
    its bounding sphere, so neither can be closer than that.
    """
    out = np.empty(len(g1), dtype=np.int64)
    n = 0
    for p in range(len(g1)):
        a, b = g1[p], g2[p]
        if not unbounded[p]:
            d0, d1, d2 = xpos[a, 0] - xpos[b, 0], xpos[a, 1] - xpos[b, 1], xpos[a, 2] - xpos[b, 2]
            if np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) - rbound[a] - rbound[b] > reach + 1e-9:
                continue  # the bounding spheres alone (mink's test) rule it out
            bound = max(
                solid_distance(kind, size, rbound, xpos, xmat, b, xpos[a, 0], xpos[a, 1], xpos[a, 2]) - rbound[a],
                solid_distance(kind, size, rbound, xpos, xmat, a, xpos[b, 0], xpos[b, 1], xpos[b, 2]) - rbound[b],
            )
            if bound > reach + 1e-9:
                continue
        out[n] = p
        n += 1
    return out[:n]


@njit(cache=True)
def keeps_apart(before, after, floor):  # pragma: no cover - compiled
    """No pair ends below ``min(its distance before, floor)``."""
    for i in range(len(after)):
        if after[i] < min(before[i], floor):
            return False
    return True


class CollisionPairs:
    """Distances and mink's collision rows for a fixed set of geom pairs.

    Args:
        model: the MuJoCo model the geom ids refer to.
        geom_pairs: (K, 2) geom ids (e.g. ``mink.CollisionAvoidanceLimit.geom_id_pairs``).
        margin: minimum distance kept between a pair [m] (mink's
            ``minimum_distance_from_collisions``).
        detection: distance below which a pair gets a row [m].
        gain, relaxation: mink's ``gain`` and ``bound_relaxation``.
        tolerance: how far a step may take a pair below the margin [m].
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        geom_pairs,
        margin: float,
        detection: float,
        gain: float = 0.85,
        relaxation: float = 0.0,
        tolerance: float = 1e-3,
    ):
        pairs = np.asarray(list(geom_pairs), dtype=int).reshape(-1, 2)
        self.model = model
        self.g1, self.g2 = pairs[:, 0].copy(), pairs[:, 1].copy()
        self.pairs = [(int(a), int(b)) for a, b in pairs]
        self._kind = model.geom_type.astype(np.int64)
        self._size = model.geom_size.copy()
        self._rbound = model.geom_rbound.copy()
        self._unbounded = (self._rbound[self.g1] <= 0) | (self._rbound[self.g2] <= 0)  # planes, height fields
        self.margin = margin
        self.detection = detection
        self.gain = gain
        self.relaxation = relaxation
        self.tolerance = tolerance
        self.guard_reach = margin + 0.01
        self._fromto = np.empty(6)
        self._normal = np.empty(3)
        self._jac1 = np.empty((3, model.nv))
        self._jac2 = np.empty((3, model.nv))

    def __len__(self) -> int:
        return len(self.pairs)

    def _scan(self, data: mujoco.MjData, reach: float, jacobians: bool):
        """Distances capped at ``reach``, the pairs below it and, with ``jacobians``,
        their unsigned rows ``n^T (J_2(p_2) - J_1(p_1))``."""
        distance = np.full(len(self.pairs), reach)
        candidates = broadphase(
            data.geom_xpos,
            data.geom_xmat,
            self.g1,
            self.g2,
            self._kind,
            self._size,
            self._rbound,
            self._unbounded,
            reach,
        )
        near, dists, rows = [], [], []
        model, fromto, pairs, geom_distance = self.model, self._fromto, self.pairs, mujoco.mj_geomDistance
        for i in candidates.tolist():
            g1, g2 = pairs[i]
            dist = geom_distance(model, data, g1, g2, reach, fromto)
            if abs(dist - reach) < 1e-12:  # mink's test for "beyond reach"
                continue
            near.append(i)
            dists.append(dist)
            if jacobians:
                rows.append(
                    compute_contact_normal_jacobian(model, data, g1, g2, fromto, self._normal, self._jac1, self._jac2)
                )
        distance[near] = dists
        return distance, near, rows

    def distances(self, data: mujoco.MjData) -> np.ndarray:
        """Per-pair distance [m] at ``data``'s kinematics, capped at ``margin + 0.01``."""
        return self._scan(data, self.guard_reach, jacobians=False)[0]

    def rows(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """mink's rows ``G dq <= h`` of the pairs below the detection distance, and all distances.

        ``data`` needs ``mj_kinematics`` and ``mj_comPos`` (for the Jacobians). Returns
        ``(G (n, nv), h (n,), distance (K,))``; ``distance`` is capped at the detection
        distance.
        """
        distance, near, rows = self._scan(data, self.detection, jacobians=True)
        if not near:
            return np.zeros((0, self.model.nv)), np.zeros(0), distance
        d = distance[near]
        G = np.where(d >= 0, -1.0, 1.0)[:, None] * np.array(rows)
        h = np.where(d > self.margin, self.gain * (d - self.margin), 0.0) + self.relaxation
        return G, h, distance

    def allows(self, before: np.ndarray, after: np.ndarray) -> bool:
        """Whether a step from distances ``before`` to ``after`` keeps every pair safe."""
        return bool(keeps_apart(before, after, self.margin - self.tolerance))


def _obstacles_by_groups(config: ControllerConfig) -> list[tuple[tuple[str, ...], tuple[str, ...]]]:
    """The obstacles' names per robot-group set (an obstacle's own groups, else the config's)."""
    by_groups: dict[tuple[str, ...], list[str]] = {}
    for o in config.obstacles:
        by_groups.setdefault(o.groups or tuple(config.obstacle_groups), []).append(o.name)
    return [(groups, tuple(names)) for groups, names in by_groups.items()]


def collision_limit(robot: RobotModel, config: ControllerConfig, model: mujoco.MjModel):
    """mink's collision limit over the self-collision and obstacle pairs, or None."""
    pairs = list(robot.collision_pairs) if config.collision_avoidance else []
    pairs += [(robot.geom_names(groups), names) for groups, names in _obstacles_by_groups(config)]
    if not pairs:
        return None
    return mink.CollisionAvoidanceLimit(
        model,
        pairs,
        minimum_distance_from_collisions=config.collision_margin,
        collision_detection_distance=config.collision_detection,
    )


def collision_pairs(robot: RobotModel, config: ControllerConfig, model: mujoco.MjModel) -> CollisionPairs | None:
    """The pairs of mink's collision limit (its pair rules, gain and relaxation), or None.

    Every robot geom of an obstacle's groups (``config.obstacle_groups`` by default)
    is paired with that obstacle,
    including the pairs mink's rules drop: the obstacles are static geoms of the
    world body, and the chassis hangs from the world by its planar joints, so
    mink's parent-child rule left the chassis unconstrained against every wall.
    """
    limit = collision_limit(robot, config, model)
    if limit is None:
        return None
    pairs = [tuple(int(g) for g in pair) for pair in limit.geom_id_pairs]
    known = set(pairs) | {(b, a) for a, b in pairs}
    for groups, names in _obstacles_by_groups(config):
        for name in robot.geom_names(groups):
            for obstacle in names:
                pair = (model.geom(name).id, model.geom(obstacle).id)
                if pair not in known:
                    pairs.append(pair)
                    known.add(pair)
    return CollisionPairs(
        model,
        pairs,
        margin=limit.minimum_distance_from_collisions,
        detection=limit.collision_detection_distance,
        gain=limit.gain,
        relaxation=limit.bound_relaxation,
    )
