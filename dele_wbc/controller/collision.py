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

A broadphase leaves only the pairs worth a ``mj_geomDistance`` call: a pair is skipped
when a lower bound on its distance exceeds the reach. mink's bound is the bounding
spheres' gap ``|x_1 - x_2| - r_1 - r_2``; here it is the distance from one geom's solid
(box, capsule) to the other's bounding sphere, both ways, which is never looser and
keeps a wall (a huge bounding sphere) from passing every pair
(``collision_kernels.broadphase``, compiled with numba). The same distances serve the
step guard: the rows linearise each distance at one witness pair, which misses rotations
that bring another corner closer (two boxes face to face), so
:meth:`CollisionPairs.allows` checks a step against the true distances after it: no pair
may end below ``margin - tolerance``, and one that started the plan below it may not end
more than ``slack`` below where it started (the rows hold it to first order; the slack
is the curvature of the steps along it, and it does not add up over a plan's steps).
Distances alone cannot see a step that carries a link through a thin part, since from
the far side the part is far: so a pair in range before a step also keeps its side, its
separating direction ``s n`` before and after the step may not point apart,
``(s n)_{before}^T (s n)_{after} >= 0`` (:meth:`CollisionPairs.crossed`). The guard's scan
takes the distances only; a pair's Jacobian rows are computed once a step is accepted,
and once per pair (a geom that no joint moves, a wall or a mocap body, has J = 0).

**Braking.** The plan starts from the measured configuration, but the robot is
moving: whatever part of its velocity ``v_0`` the plan does not carry, the
retimer's start blend removes (``retiming/blend.py``), and the blend carries the
robot on by up to ``4 T_b |dv| / 27`` with ``T_b >= 4 max_j |dv_j| / a_j``. A plan
that stops a link at the margin in front of a wall it was closing on then puts it
into the wall (the chassis closing on a counter at 0.24 m/s: 3.4 cm past a 2 cm
margin). :meth:`CollisionPairs.brake` takes the worst case, the plan stopping
(``dv = v_0``): a pair closing at ``c = G v_0 > 0`` keeps the margin plus
``4 T_b c / 27`` for the plan, in the rows only (the guard keeps the plain margin).
``T_b`` is the shortest blend times an allowance (``ControllerConfig.collision_braking``,
2): the retimer lengthens the blend up a ladder until path and blend keep the limits
together, and in the ice expert's seed 29 it took 1.7 times the shortest (2.49 s for the
chassis at 0.37 m/s).
"""

from __future__ import annotations

import mink
import mujoco
import numpy as np
from mink.limits.collision_avoidance_limit import compute_contact_normal_jacobian

from ..robot import RobotModel
from .collision_kernels import broadphase, keeps_apart, separating_directions, turned_against
from .config import ControllerConfig

BRAKE_REACH = 0.1
"""How far beyond the detection distance a pair is looked at for braking [m]: one that
enters the detection range during the plan keeps its braking margin too."""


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
        slack: how far a plan may take a pair below its distance at the plan's start,
            where that is already under the margin less ``tolerance`` [m]: the
            curvature of the steps that the rows hold to first order (a link sliding
            along another), not a corner turning in.
        recovery: how far a pair inside the margin must move apart per solve, at most
            [m]: its row asks ``min(gain (margin - d), recovery)`` of separation; 0 is
            mink's row there (no closer).
        braking: the braking margin's blend allowance (:meth:`brake`); 0: none.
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
        slack: float = 1e-3,
        recovery: float = 0.0,
        braking: float = 0.0,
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
        self.slack = slack
        self.recovery = recovery
        self.guard_reach = margin + 0.01
        self.braking_allowance = braking
        self.braking = np.zeros(len(self.pairs))  # each pair's extra margin in the rows (:meth:`brake`)
        moves = _bodies_with_dofs(model)
        # a geom on a body no joint moves (the world, a mocap body) has J = 0: skip its mj_jac
        self._moves = [(bool(moves[model.geom_bodyid[a]]), bool(moves[model.geom_bodyid[b]])) for a, b in self.pairs]
        self._fromto = np.empty(6)
        self._normal = np.empty(3)
        self._jac1 = np.empty((3, model.nv))
        self._jac2 = np.empty((3, model.nv))

    def __len__(self) -> int:
        return len(self.pairs)

    def scan(self, data: mujoco.MjData, reach: float | None = None) -> tuple[np.ndarray, list[int], np.ndarray]:
        """Distances capped at ``reach`` (the detection distance by default), the pairs
        below it and their witness points ``(n, 6)`` (``mj_geomDistance``'s fromto)."""
        reach = self.detection if reach is None else reach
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
        near, dists, witness = [], [], []
        model, fromto, pairs, geom_distance = self.model, self._fromto, self.pairs, mujoco.mj_geomDistance
        for i in candidates.tolist():
            g1, g2 = pairs[i]
            dist = geom_distance(model, data, g1, g2, reach, fromto)
            if abs(dist - reach) < 1e-12:  # mink's test for "beyond reach"
                continue
            near.append(i)
            dists.append(dist)
            witness.append(fromto.copy())
        distance[near] = dists
        return distance, near, np.array(witness).reshape(-1, 6)

    def distances(self, data: mujoco.MjData) -> np.ndarray:
        """Per-pair distance [m] at ``data``'s kinematics, capped at ``margin + 0.01``."""
        return self.scan(data, self.guard_reach)[0]

    def rows(self, data: mujoco.MjData, scan=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """mink's rows ``G dq <= h`` of the pairs below the detection distance, and all distances.

        ``data`` needs ``mj_kinematics`` and ``mj_comPos`` (for the Jacobians); ``scan``
        is :meth:`scan`'s result at the same kinematics, when already taken. Returns
        ``(G (n, nv), h (n,), distance (K,))``; ``distance`` is capped at the detection
        distance. Each row is mink's ``n^T (J_2(p_2) - J_1(p_1))``
        (``compute_contact_normal_jacobian``), signed as the module docstring says.
        """
        distance, near, witness = self.scan(data) if scan is None else scan
        if not near:
            return np.zeros((0, self.model.nv)), np.zeros(0), distance
        model, normal, jac1, jac2 = self.model, self._normal, self._jac1, self._jac2
        body = model.geom_bodyid
        rows = np.empty((len(near), model.nv))
        for r, (i, fromto) in enumerate(zip(near, witness, strict=True)):
            g1, g2 = self.pairs[i]
            moves1, moves2 = self._moves[i]
            if moves1 and moves2:
                rows[r] = compute_contact_normal_jacobian(model, data, g1, g2, fromto, normal, jac1, jac2)
                continue
            normal[:] = fromto[3:] - fromto[:3]
            mujoco.mju_normalize3(normal)
            if moves1:  # J_2 = 0
                mujoco.mj_jac(model, data, jac1, None, fromto[:3], body[g1])
                rows[r] = -(normal @ jac1)
            elif moves2:  # J_1 = 0
                mujoco.mj_jac(model, data, jac2, None, fromto[3:], body[g2])
                rows[r] = normal @ jac2
            else:
                rows[r] = 0.0
        d = distance[near]
        G = np.where(d >= 0, -1.0, 1.0)[:, None] * rows
        # inside the margin: mink's "no closer" (h = relaxation), or with ``recovery`` "apart by
        # gain (margin - d), at most recovery a solve", so that a pair the physics pressed in
        # is moved back out instead of held where it was pushed
        margin = self.margin + self.braking[near]
        inside = np.maximum(self.gain * (d - margin), -self.recovery)
        h = np.where(d > margin, self.gain * (d - margin), inside) + self.relaxation
        return G, h, distance

    def brake(self, data: mujoco.MjData, velocity: np.ndarray | None, acceleration: np.ndarray) -> None:
        """Set each pair's braking margin for a plan that starts at ``data`` (kinematics as
        for :meth:`rows`) moving at ``velocity`` (nv,), with the joints' acceleration
        limits ``acceleration`` (nv,; inf where a dof has none): the module docstring.
        ``None`` or a robot at rest: no braking margin."""
        self.braking[:] = 0.0
        if velocity is None or self.braking_allowance == 0.0:
            return
        v = np.asarray(velocity, dtype=float)
        moving = v != 0.0
        if not moving.any():
            return
        blend = self.braking_allowance * 4.0 * float(np.max(np.abs(v[moving]) / acceleration[moving]))
        scan = self.scan(data, self.detection + BRAKE_REACH)
        if not scan[1]:
            return
        G, _, _ = self.rows(data, scan)
        closing = G @ v
        self.braking[scan[1]] = 4.0 * blend * np.maximum(closing, 0.0) / 27.0

    def sides(self, scan) -> tuple[np.ndarray, np.ndarray]:
        """The pairs in range of ``scan`` (ascending) and their separating directions ``s n``
        (unit, from geom 1 towards geom 2 whether they touch or not); a pair at distance 0
        has none."""
        distance, near, witness = scan
        return separating_directions(np.asarray(near, dtype=np.int64), distance, witness)

    def crossed(self, before: tuple[np.ndarray, np.ndarray], now: tuple[np.ndarray, np.ndarray], data) -> bool:
        """Whether a pair of ``before`` (:meth:`sides` before a step) changed sides over it:
        its direction in ``now`` (:meth:`sides` after it, at ``data``) points against the
        one before. A pair that left the range is measured again at ``data``, up to 1 m."""
        pairs, directions = before
        if not len(pairs):
            return False
        missing = np.empty(len(pairs), dtype=np.int64)
        n_missing = turned_against(pairs, directions, now[0], now[1], missing)
        if n_missing < 0:
            return True
        fromto = self._fromto
        for r in missing[:n_missing].tolist():
            g1, g2 = self.pairs[pairs[r]]
            d = mujoco.mj_geomDistance(self.model, data, g1, g2, 1.0, fromto)
            apart = (fromto[3:] - fromto[:3]) * (1.0 if d >= 0 else -1.0)
            if d < 1.0 and float(directions[r] @ apart) < 0.0:
                return True
        return False

    def allows(self, start: np.ndarray, after: np.ndarray) -> bool:
        """Whether distances ``after`` keep every pair safe, for a plan whose pairs started at
        distances ``start``: none ends below ``margin - tolerance`` unless it started
        there, and then not more than ``slack`` below its start."""
        return bool(keeps_apart(start, after, self.margin - self.tolerance, self.slack))


def _bodies_with_dofs(model: mujoco.MjModel) -> np.ndarray:
    """Per body: whether a joint moves it (a dof on the path from the world to it)."""
    moves = np.zeros(model.nbody, dtype=bool)
    for b in range(1, model.nbody):  # a parent's id is below its child's
        moves[b] = model.body_dofnum[b] > 0 or moves[model.body_parentid[b]]
    return moves


def _robot_geoms(robot: RobotModel, groups: tuple[str, ...], hands_touch: bool) -> tuple[str, ...]:
    """The robot geoms of ``groups``, without the hands' when they may touch."""
    names = robot.geom_names(groups)
    if not hands_touch:
        return names
    hands = set(robot.hand_geoms("left")) | set(robot.hand_geoms("right"))
    return tuple(n for n in names if n not in hands)


def _obstacles_by_geoms(robot: RobotModel, config: ControllerConfig) -> list[tuple[tuple[str, ...], tuple[str, ...]]]:
    """(robot geoms, obstacle names) per set of robot geoms kept from them: an obstacle's
    own groups, else the config's, without the hands where they may touch it."""
    by_geoms: dict[tuple[str, ...], list[str]] = {}
    for o in config.obstacles:
        geoms = _robot_geoms(robot, o.groups or tuple(config.obstacle_groups), o.hands_touch)
        by_geoms.setdefault(geoms, []).append(o.name)
    return [(geoms, tuple(names)) for geoms, names in by_geoms.items() if geoms]


def collision_limit(robot: RobotModel, config: ControllerConfig, model: mujoco.MjModel):
    """mink's collision limit over the self-collision and obstacle pairs, or None."""
    pairs = list(robot.collision_pairs) if config.collision_avoidance else []
    pairs += _obstacles_by_geoms(robot, config)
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

    Every robot geom of an obstacle's groups (``config.obstacle_groups`` by default;
    the hands left out where ``hands_touch``) is paired with that obstacle,
    including the pairs mink's rules drop: static obstacles are geoms of the world
    body, moving ones of mocap bodies hanging from it, and the chassis hangs from
    the world by its planar joints, so mink's parent-child rule left the chassis
    unconstrained against every wall.
    """
    limit = collision_limit(robot, config, model)
    if limit is None:
        return None
    pairs = [tuple(int(g) for g in pair) for pair in limit.geom_id_pairs]
    known = set(pairs) | {(b, a) for a, b in pairs}
    for geoms, names in _obstacles_by_geoms(robot, config):
        for name in geoms:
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
        recovery=config.collision_recovery,
        braking=config.collision_braking,
    )
