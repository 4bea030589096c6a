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

A bounding-sphere test (``|x_1 - x_2| > r_1 + r_2 + reach`` cannot be closer than
``reach``; mink's broadphase, compiled with numba here) leaves only the pairs worth a
``mj_geomDistance`` call. The same distances serve the step guard: the rows linearise each distance at
one witness pair, which misses rotations that bring another corner closer (two
boxes face to face), so :meth:`CollisionPairs.allows` checks a step against the
true distances after it: no pair may end below ``min(its distance before, margin -
tolerance)``.
"""

from __future__ import annotations

import mujoco
import numpy as np
from mink.limits.collision_avoidance_limit import compute_contact_normal_jacobian
from numba import njit


@njit(cache=True)
def sphere_candidates(xpos, g1, g2, bound2):  # pragma: no cover - compiled
    """Pairs p whose geom centres are within ``sqrt(bound2[p])``: the broadphase survivors."""
    out = np.empty(len(g1), dtype=np.int64)
    n = 0
    for p in range(len(g1)):
        a, b = g1[p], g2[p]
        dx, dy, dz = xpos[a, 0] - xpos[b, 0], xpos[a, 1] - xpos[b, 1], xpos[a, 2] - xpos[b, 2]
        if dx * dx + dy * dy + dz * dz <= bound2[p]:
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

    def __init__(self, model: mujoco.MjModel, geom_pairs, margin: float, detection: float,
                 gain: float = 0.85, relaxation: float = 0.0, tolerance: float = 1e-3):
        pairs = np.asarray(list(geom_pairs), dtype=int).reshape(-1, 2)
        self.model = model
        self.g1, self.g2 = pairs[:, 0].copy(), pairs[:, 1].copy()
        self.pairs = [(int(a), int(b)) for a, b in pairs]
        rbound = model.geom_rbound
        self._rsum = rbound[self.g1] + rbound[self.g2]
        self._unbounded = (rbound[self.g1] <= 0) | (rbound[self.g2] <= 0)  # planes, height fields
        self._bound2 = {}  # per reach: squared centre distance beyond which a pair is out of reach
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
        bound2 = self._bound2.get(reach)
        if bound2 is None:
            bound2 = self._bound2[reach] = np.where(self._unbounded, np.inf, self._rsum + reach) ** 2
        candidates = sphere_candidates(data.geom_xpos, self.g1, self.g2, bound2)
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
                rows.append(compute_contact_normal_jacobian(
                    model, data, g1, g2, fromto, self._normal, self._jac1, self._jac2))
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
