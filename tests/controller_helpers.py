"""Shared by the controller's test modules: tolerances, chunks, the limit and reach checks, pair distances.

Tolerances (held by the tests that import them):

- reached: every waypoint of a reachable chunk within ``POS_TOL`` = 1 mm and
  ``ROT_TOL`` = 0.5 degree of its target (the controller's default tolerances);
- joint limits: positions within [lower, upper] and per-waypoint steps
  ``|q[k+1] - q[k]| <= v_max / action_rate``, both to ``LIMIT_TOL`` = 1e-9;
- self-collision: no pair closer than the configured margin minus
  ``COLLISION_TOLERANCE`` = 2 mm (the controller's guard lets a pair cross the
  margin by at most 1 mm; 1 mm more for the measurement);
- mink vs placo: ``BACKEND_Q_TOL``, ``BACKEND_EE_TOL``, ``BACKEND_ROT_TOL``
  (``test_backend.py`` says what was measured).

The fixtures built on these (``controllers``, ``ctrl``, ``home``, ``distances``,
``full_fk``) are in ``conftest.py``.
"""

from __future__ import annotations

import mujoco
import numpy as np
from hypothesis import HealthCheck, settings

from dele_wbc.actions import ActionChunk, ActionSpec, ChunkAnchor
from dele_wbc.controller import base_pose
from dele_wbc.controller.backend import pose_errors
from dele_wbc.controller.mink_backend import controller_model
from dele_wbc.plan import Plan
from dele_wbc.state import RobotState

BACKENDS = ("mink", "placo")
POS_TOL = 1e-3  # m
ROT_TOL = np.radians(0.5)  # rad
LIMIT_TOL = 1e-9
COLLISION_TOLERANCE = 2e-3  # m below the configured margin
BACKEND_Q_TOL = 3e-3  # rad or m, per joint
BACKEND_EE_TOL = 2e-4  # m
BACKEND_ROT_TOL = np.radians(0.05)  # rad
SLOW = settings(
    max_examples=25,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)


class PairDistances:
    """Distances of every geom pair of ``robot.collision_pairs`` on the controller model."""

    def __init__(self, robot):
        self.model = controller_model(robot)
        self.data = mujoco.MjData(self.model)
        self.qidx = robot.mujoco_indices_joints_only(self.model)

        def gid(name: str) -> int:
            i = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, name)
            assert i >= 0, name
            return i

        self.pairs = sorted(
            {
                (min(gid(a), gid(b)), max(gid(a), gid(b)))
                for left, right in robot.collision_pairs
                for a in left
                for b in right
            }
        )
        self._fromto = np.zeros(6)

    def __call__(self, q: np.ndarray) -> np.ndarray:
        self.data.qpos[:] = 0.0
        self.data.qpos[self.qidx] = q
        mujoco.mj_kinematics(self.model, self.data)
        return np.array([mujoco.mj_geomDistance(self.model, self.data, a, b, 1.0, self._fromto) for a, b in self.pairs])

    def min_over(self, waypoints: np.ndarray) -> float:
        return float(min(self(q).min() for q in waypoints))

    def name(self, i: int) -> str:
        a, b = self.pairs[i]
        return f"{self.model.geom(a).name} / {self.model.geom(b).name}"


def state_at(model, q, **kw) -> RobotState:
    """A RobotState at ``q`` (``model`` is the RobotModel; ``robot=`` names the state's robot)."""
    return RobotState(q=np.asarray(q, dtype=float), qd=np.zeros(model.nq), gripper=np.zeros(2), **kw)


def chunk(
    H: int, left=(0, 0, 0, 0, 0, 0), right=(0, 0, 0, 0, 0, 0), grip=(0, 0), spec: ActionSpec | None = None
) -> ActionChunk:
    """H steps of constant per-step deltas (dx dy dz droll dpitch dyaw) per arm."""
    a = np.zeros((H, 14))
    a[:, 0:6] = left
    a[:, 7:13] = right
    a[:, 6], a[:, 13] = grip
    return ActionChunk.from_array(a, spec)


def assert_within_limits(robot, plan: Plan, start: int = 0) -> None:
    lim = robot.limits
    q = plan.q[start:]
    low = q < lim.lower - LIMIT_TOL
    high = q > lim.upper + LIMIT_TOL
    assert not low.any() and not high.any(), (
        f"position limits exceeded at (waypoint, joint) "
        f"{[(int(k) + start, robot.joint_names[j]) for k, j in np.argwhere(low | high)][:5]}"
    )


def assert_velocity_bounded(robot, plan: Plan, rate: float = 30.0, start: int = 0) -> None:
    step = np.abs(np.diff(plan.q[start:], axis=0))
    bound = robot.limits.velocity / rate + LIMIT_TOL
    over = step > bound
    assert not over.any(), (
        f"per-waypoint step above v_max / rate at (waypoint, joint) "
        f"{[(int(k) + start, robot.joint_names[j]) for k, j in np.argwhere(over)][:5]}, "
        f"worst ratio {np.max(step / (robot.limits.velocity / rate)):.6f}"
    )


def assert_reached(ctrl, plan: Plan, targets: np.ndarray, fk=None) -> None:
    """Residual arrays, flags, and FK of every waypoint against the targets."""
    H = targets.shape[0]
    assert plan.q.shape == (H + 1, ctrl.robot.nq)
    assert plan.reached.all(), plan.summary()
    assert plan.all_reached
    assert (plan.position_error < POS_TOL).all(), plan.summary()
    assert (plan.rotation_error < ROT_TOL).all(), plan.summary()
    assert not plan.infeasible.any()
    for k in range(H):
        for poses in (ctrl.ee_poses(plan.q[k + 1]),) + ((fk(plan.q[k + 1]),) if fk else ()):
            dp, dr = pose_errors(poses, targets[k])
            assert (dp < POS_TOL).all(), f"waypoint {k + 1}: position error {dp} m"
            assert (dr < ROT_TOL).all(), f"waypoint {k + 1}: rotation error {np.degrees(dr)} deg"
            # the plan's residuals are the errors of its own waypoints
            np.testing.assert_allclose(dp, plan.position_error[k], atol=1e-9)
            np.testing.assert_allclose(dr, plan.rotation_error[k], atol=1e-7)


def targets_of(ctrl, ch: ActionChunk, q0: np.ndarray, fk=None) -> np.ndarray:
    """Targets built from an anchor measured independently of the controller's anchor()."""
    ee = fk(q0) if fk else ctrl.ee_poses(q0)
    return ch.to_targets(ChunkAnchor(ee_poses=ee, base_pose=base_pose(ctrl.robot, q0)))


MOVES = {
    "10cm forward in 10 steps": dict(left=(0.01, 0, 0, 0, 0, 0), right=(0.01, 0, 0, 0, 0, 0)),
    "5cm up, 5cm down": dict(left=(0, 0, 0.005, 0, 0, 0), right=(0, 0, -0.005, 0, 0, 0)),
    "hands apart 6cm": dict(left=(0, 0.006, 0, 0, 0, 0), right=(0, -0.006, 0, 0, 0, 0)),
    "roll 0.2 rad, yaw -0.2 rad": dict(left=(0, 0, 0, 0.02, 0, 0), right=(0, 0, 0, 0, 0, -0.02)),
    "left only, diagonal with pitch": dict(left=(0.004, 0.004, 0.004, 0, 0.015, 0)),
}
