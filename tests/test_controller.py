"""Whole-body controller: tracking, limits, self-collision, best effort, backends, errors.

Tolerances stated here (and held by the tests):

- reached: every waypoint of a reachable chunk within 1 mm and 0.5 degree of its
  target (the controller's default tolerances), checked on the plan's residuals and
  again by forward kinematics of the waypoints;
- joint limits: positions within [lower, upper] and per-waypoint steps
  ``|q[k+1] - q[k]| <= v_max / action_rate``, both to 1e-9;
- self-collision: no pair of ``robot.collision_pairs`` closer than the configured
  margin minus ``COLLISION_TOLERANCE`` = 2 mm at any waypoint (the controller's guard
  lets a pair cross the margin by at most 1 mm; 1 mm more for the measurement),
  distances from ``mujoco.mj_geomDistance`` on the controller's MuJoCo model;
- mink vs placo on reachable chunks: waypoints within ``BACKEND_Q_TOL`` = 3e-3
  (rad or m, per joint) and tool poses within ``BACKEND_EE_TOL`` = 0.2 mm and
  ``BACKEND_ROT_TOL`` = 0.05 degree of each other (measured on these chunks: 1.1e-3
  rad where an arm joint limit is active, 5e-6 without; 0.04 mm; 0.003 degree).
  Both use the same objective; they differ in how joint limits enter the QP and in
  the QP solver.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dele_wbc.actions import (
    ActionChunk,
    ActionSpec,
    ChunkAnchor,
    DeltaMode,
    chunk_from_poses,
    euler_to_matrix,
)
from dele_wbc.controller import ControllerConfig, WholeBodyController, base_pose
from dele_wbc.controller.backend import pose_errors
from dele_wbc.controller.mink_backend import controller_model
from dele_wbc.errors import ConfigError, ControllerError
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


# --------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def controllers(robot):
    """One controller per backend, default config, shared by the module (plan() resets)."""
    return {name: WholeBodyController(robot, name) for name in BACKENDS}


@pytest.fixture(scope="module", params=BACKENDS)
def ctrl(request, controllers):
    return controllers[request.param]


@pytest.fixture(scope="module")
def home(robot):
    return RobotState(q=robot.home.copy(), qd=np.zeros(robot.nq), gripper=np.zeros(2))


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


@pytest.fixture(scope="module")
def distances(robot):
    return PairDistances(robot)


@pytest.fixture(scope="module")
def full_fk(robot):
    """World tool poses from MuJoCo FK on the full robot MJCF (independent of the backends)."""
    model = robot.build_mujoco_model()
    data = mujoco.MjData(model)
    ix = robot.mujoco_indices(model)

    def fk(q: np.ndarray) -> np.ndarray:
        data.qpos[:] = 0.0
        data.qpos[ix.qpos] = q
        mujoco.mj_kinematics(model, data)
        out = np.zeros((2, 4, 4))
        out[:, 3, 3] = 1.0
        out[:, :3, :3] = data.site_xmat[ix.ee_sites].reshape(2, 3, 3)
        out[:, :3, 3] = data.site_xpos[ix.ee_sites]
        return out

    return fk


# --------------------------------------------------------------------------- helpers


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


small_step = st.tuples(
    st.floats(-0.005, 0.005),
    st.floats(-0.005, 0.005),
    st.floats(-0.005, 0.005),
    st.floats(-0.02, 0.02),
    st.floats(-0.02, 0.02),
    st.floats(-0.02, 0.02),
)


# --------------------------------------------------------------------------- reaching


def test_home_anchor_and_hold(robot, ctrl, home, full_fk):
    """A zero chunk from home holds home exactly and counts as reached."""
    anchor = ctrl.anchor(home)
    np.testing.assert_allclose(anchor.ee_poses, full_fk(robot.home), atol=1e-9)
    np.testing.assert_allclose(anchor.base_pose, np.eye(4), atol=1e-12)
    assert ctrl.ee_poses(robot.home).shape == (2, 4, 4)
    plan = ctrl.plan(ActionChunk.hold(5, gripper=(1, 0)), home)
    assert plan.horizon == 5 and plan.joint_names == robot.joint_names
    np.testing.assert_allclose(plan.q, np.tile(robot.home, (6, 1)), atol=1e-9)
    assert plan.all_reached
    np.testing.assert_array_equal(plan.gripper, np.tile([1, 0], (5, 1)))
    assert not (plan.joint_limited.any() or plan.collision_limited.any() or plan.infeasible.any())


MOVES = {
    "10cm forward in 10 steps": dict(left=(0.01, 0, 0, 0, 0, 0), right=(0.01, 0, 0, 0, 0, 0)),
    "5cm up, 5cm down": dict(left=(0, 0, 0.005, 0, 0, 0), right=(0, 0, -0.005, 0, 0, 0)),
    "hands apart 6cm": dict(left=(0, 0.006, 0, 0, 0, 0), right=(0, -0.006, 0, 0, 0, 0)),
    "roll 0.2 rad, yaw -0.2 rad": dict(left=(0, 0, 0, 0.02, 0, 0), right=(0, 0, 0, 0, 0, -0.02)),
    "left only, diagonal with pitch": dict(left=(0.004, 0.004, 0.004, 0, 0.015, 0)),
}


@pytest.mark.parametrize("move", list(MOVES))
def test_explicit_moves_reached(robot, ctrl, home, full_fk, move):
    ch = chunk(10, **MOVES[move])
    plan = ctrl.plan(ch, home)
    targets = targets_of(ctrl, ch, robot.home, full_fk)
    np.testing.assert_allclose(targets, ch.to_targets(ctrl.anchor(home)), atol=1e-12)
    assert_reached(ctrl, plan, targets, full_fk)
    np.testing.assert_array_equal(plan.q[0], robot.home)
    assert_within_limits(robot, plan)
    assert_velocity_bounded(robot, plan)


def test_forward_move_travels_the_commanded_distance(robot, controllers, home, full_fk):
    """10 cm forward: the hands end 10 cm ahead of where they started, orientation kept."""
    plan = controllers["mink"].plan(chunk(10, left=(0.01, 0, 0, 0, 0, 0), right=(0.01, 0, 0, 0, 0, 0)), home)
    start, end = full_fk(plan.q[0]), full_fk(plan.q[-1])
    np.testing.assert_allclose(end[:, :3, 3] - start[:, :3, 3], [[0.1, 0, 0]] * 2, atol=POS_TOL)
    _, dr = pose_errors(end, start)
    assert (dr < ROT_TOL).all()


@SLOW
@given(
    H=st.integers(1, 10),
    left=small_step,
    right=small_step,
    noise=st.integers(0, 2**32 - 1),
)
def test_random_small_chunks_reached(robot, ctrl, home, H, left, right, noise):
    """Smooth small chunks from home (<= 5 mm, 0.02 rad per step) are reached everywhere."""
    rng = np.random.default_rng(noise)
    a = np.zeros((H, 14))
    a[:, 0:6] = left
    a[:, 7:13] = right
    a[:, [0, 1, 2, 7, 8, 9]] += rng.uniform(-0.001, 0.001, (H, 6))
    a[:, [3, 4, 5, 10, 11, 12]] += rng.uniform(-0.004, 0.004, (H, 6))
    a[:, [6, 13]] = rng.integers(0, 2, (H, 2))
    ch = ActionChunk.from_array(a)
    plan = ctrl.plan(ch, home)
    assert_reached(ctrl, plan, targets_of(ctrl, ch, robot.home))
    np.testing.assert_array_equal(plan.gripper, ch.gripper)
    assert_within_limits(robot, plan)
    assert_velocity_bounded(robot, plan)


# --------------------------------------------------------------------------- limits


big_step = st.tuples(
    st.floats(-0.05, 0.05),
    st.floats(-0.05, 0.05),
    st.floats(-0.05, 0.05),
    st.floats(-0.5, 0.5),
    st.floats(-0.5, 0.5),
    st.floats(-0.5, 0.5),
)


@SLOW
@given(H=st.integers(3, 20), left=big_step, right=big_step, jitter=st.integers(0, 2**32 - 1))
def test_large_pushes_never_exceed_limits(robot, ctrl, home, H, left, right, jitter):
    """Chunks up to the action bounds, mostly unreachable: limits hold, nothing raises."""
    rng = np.random.default_rng(jitter)
    a = np.zeros((H, 14))
    a[:, 0:6] = left
    a[:, 7:13] = right
    a[:, [0, 1, 2, 7, 8, 9]] += rng.uniform(-0.01, 0.01, (H, 6))
    ch = ActionChunk.from_array(a, ActionSpec(on_violation="clip"))
    plan = ctrl.plan(ch, home)
    assert plan.q.shape == (H + 1, robot.nq) and np.isfinite(plan.q).all()
    assert_within_limits(robot, plan)
    assert_velocity_bounded(robot, plan)
    assert not plan.infeasible.any()
    # flags agree with the residuals
    unreached = (plan.position_error >= POS_TOL).any(1) | (plan.rotation_error >= ROT_TOL).any(1)
    np.testing.assert_array_equal(plan.reached, ~unreached)


@pytest.mark.parametrize("direction", ["up", "down", "out"])
def test_push_into_joint_limits(robot, ctrl, home, direction):
    """Hands driven 1.5 m up, down or apart: joints stop at their limits and say so."""
    d = {"up": (0, 0, 0.05), "down": (0, 0, -0.05), "out": (0, 0.05, 0)}[direction]
    right = (d[0], -d[1], d[2])
    plan = ctrl.plan(chunk(30, left=(*d, 0.1, 0, 0), right=(*right, -0.1, 0, 0)), home)
    assert_within_limits(robot, plan)
    assert_velocity_bounded(robot, plan)
    assert plan.joint_limited.any()
    assert not plan.reached[-1]
    lim = robot.limits
    finite = np.isfinite(lim.lower)
    gap = np.minimum(plan.q[-1] - lim.lower, lim.upper - plan.q[-1])[finite]
    assert gap.min() < 0.05, "a push this far should bring some joint near its limit"


def test_velocity_bound_scales_with_action_rate(robot, home):
    """At 60 Hz each waypoint may move half as far as at 30 Hz."""
    ctrl = WholeBodyController(robot, "mink", ControllerConfig(action_rate=60.0))
    plan = ctrl.plan(chunk(20, left=(0.05, 0, 0, 0, 0, 0), right=(0.05, 0, 0, 0, 0, 0)), home)
    assert_velocity_bounded(robot, plan, rate=60.0)
    step = np.abs(np.diff(plan.q, axis=0)) / (robot.limits.velocity / 60.0)
    assert step.max() > 0.99, "the push should saturate some joint's velocity"


def test_start_slightly_outside_limits(robot, ctrl):
    """A measured q a hair outside the limits plans; waypoints 1.. are inside."""
    q = robot.home.copy()
    lim = robot.limits
    j_up = robot.joint_names.index("astribot_arm_left_joint_4")
    j_lo = robot.joint_names.index("astribot_torso_joint_1")
    q[j_up] = lim.upper[j_up] + 2e-3
    q[j_lo] = lim.lower[j_lo] - 1e-3
    plan = ctrl.plan(chunk(5, left=(0.002, 0, 0, 0, 0, 0)), state_at(robot, q))
    np.testing.assert_array_equal(plan.q[0], q)
    assert_within_limits(robot, plan, start=1)
    assert_velocity_bounded(robot, plan, start=1)
    assert np.isfinite(plan.q).all() and not plan.infeasible.any()


# --------------------------------------------------------------------------- self-collision

CROSS = {  # left hand moves right across the body, right hand moves left
    "cross": dict(left=(0, -0.012, 0, 0, 0, 0), right=(0, 0.012, 0, 0, 0, 0)),
    "cross slowly": dict(left=(0, -0.006, 0, 0, 0, 0), right=(0, 0.006, 0, 0, 0, 0)),
    "cross low and forward": dict(left=(0.003, -0.015, -0.004, 0, 0, 0), right=(0.003, 0.015, -0.004, 0, 0, 0)),
}


@pytest.mark.parametrize("case", list(CROSS))
def test_crossing_arms_keep_the_margin(robot, ctrl, home, distances, case):
    plan = ctrl.plan(chunk(60, **CROSS[case]), home)
    margin = ctrl.config.collision_margin
    d = np.array([distances(q) for q in plan.q])
    k, i = np.unravel_index(np.argmin(d), d.shape)
    assert d[k, i] >= margin - COLLISION_TOLERANCE, (
        f"waypoint {k}: {distances.name(i)} at {1e3 * d[k, i]:.1f} mm, margin {1e3 * margin:.0f} mm"
    )
    assert plan.collision_limited.any()
    assert not plan.all_reached  # the hands cannot pass through each other
    assert_within_limits(robot, plan)
    assert_velocity_bounded(robot, plan)


def test_crossing_without_avoidance_collides(robot, home, distances):
    """The crossing chunk does bring pairs together when avoidance is off (the test above
    is not vacuous), and nothing is flagged."""
    ctrl = WholeBodyController(robot, "mink", ControllerConfig(collision_avoidance=False))
    plan = ctrl.plan(chunk(60, **CROSS["cross"]), home)
    assert distances.min_over(plan.q) < 0.0
    assert not plan.collision_limited.any()


def test_configured_margin_is_kept(robot, home, distances):
    cfg = ControllerConfig(collision_margin=0.04, collision_detection=0.1)
    ctrl = WholeBodyController(robot, "mink", cfg)
    plan = ctrl.plan(chunk(40, **CROSS["cross"]), home)
    assert distances.min_over(plan.q) >= 0.04 - COLLISION_TOLERANCE
    assert plan.collision_limited.any()


def test_start_in_collision_does_not_get_worse(robot, controllers, home, distances):
    """From a state with the palms interpenetrating, no pair gets closer than it was
    (or than margin - tolerance), and the plan does not raise."""
    loose = WholeBodyController(robot, "mink", ControllerConfig(collision_avoidance=False))
    q_bad = loose.plan(chunk(60, **CROSS["cross"]), home).q[-1]
    d0 = distances(q_bad)
    assert d0.min() < 0.0
    margin = controllers["mink"].config.collision_margin
    for ctrl in controllers.values():
        plan = ctrl.plan(chunk(20, **CROSS["cross"]), state_at(robot, q_bad))
        floor = np.minimum(d0, margin - 1e-3) - 1e-6
        for k, q in enumerate(plan.q):
            d = distances(q)
            worse = d < floor
            assert not worse.any(), (
                f"{ctrl.backend_name} waypoint {k}: {[distances.name(i) for i in np.flatnonzero(worse)]} got closer"
            )


# --------------------------------------------------------------------------- best effort


def test_unreachable_target_is_a_flagged_best_effort(robot, ctrl, home):
    """Both hands 3 m forward in 2 s: no exception, flagged, limits kept, the base drives."""
    plan = ctrl.plan(chunk(60, left=(0.05, 0, 0, 0, 0, 0), right=(0.05, 0, 0, 0, 0, 0)), home)
    assert not plan.all_reached
    assert not plan.reached[-10:].any()
    assert plan.position_error[-1].min() > 0.5
    assert plan.joint_limited.any()
    assert not plan.infeasible.any()
    assert_within_limits(robot, plan)
    assert_velocity_bounded(robot, plan)
    chassis = plan.q[:, robot.group_index("chassis")]
    assert chassis[-1, 0] > 0.5, f"the base should drive towards the target, got {chassis[-1]}"
    assert abs(chassis[-1, 1]) < 0.05 and abs(chassis[-1, 2]) < 0.05
    assert (np.diff(chassis[:, 0]) > -1e-6).all(), "the base should not back off"
    # the remaining error shrank compared with not moving at all
    moved = ctrl.ee_poses(plan.q[-1])[:, :3, 3]
    start = ctrl.ee_poses(plan.q[0])[:, :3, 3]
    assert (moved[:, 0] - start[:, 0] > 0.5).all()


def test_unreachable_sideways_moves_the_base_sideways(robot, ctrl, home):
    plan = ctrl.plan(chunk(60, left=(0, 0.05, 0, 0, 0, 0)), home)
    assert not plan.reached[-1]
    assert_within_limits(robot, plan)
    assert_velocity_bounded(robot, plan)
    x, y, _ = plan.q[-1, robot.group_index("chassis")]
    assert y > 0.3, f"the base should drive left (+y) towards the left hand's target, got y={y}"


def test_arms_first(robot, controllers, home):
    """A 3 cm reach moves the arm joints, not the base; without the chassis cost the base
    does most of it (so the cost is what makes the arms go first)."""
    ch = chunk(10, left=(0.003, 0, 0, 0, 0, 0), right=(0.003, 0, 0, 0, 0, 0))
    arms = np.concatenate([robot.group_index("arm_left"), robot.group_index("arm_right")])
    chassis = robot.group_index("chassis")
    for ctrl in controllers.values():
        plan = ctrl.plan(ch, home)
        assert plan.all_reached
        base = np.linalg.norm(plan.q[-1, chassis[:2]] - plan.q[0, chassis[:2]])
        assert base < 0.1 * 0.03, f"{ctrl.backend_name}: base moved {1e3 * base:.1f} mm of 30"
        assert abs(plan.q[-1, chassis[2]]) < 1e-3
        assert np.abs(plan.q[-1, arms] - plan.q[0, arms]).max() > 0.02
    free = WholeBodyController(robot, "mink", ControllerConfig(chassis_damping=0.0))
    plan = free.plan(ch, home)
    base = np.linalg.norm(plan.q[-1, chassis[:2]] - plan.q[0, chassis[:2]])
    assert base > 0.5 * 0.03


# --------------------------------------------------------------------------- backends


AGREE = {
    **{name: MOVES[name] for name in ("10cm forward in 10 steps", "roll 0.2 rad, yaw -0.2 rad")},
    "mixed": dict(left=(0.003, 0.002, -0.002, 0.01, -0.01, 0.01), right=(-0.002, -0.003, 0.003, -0.01, 0.01, 0.0)),
}


@pytest.mark.parametrize("case", list(AGREE) + ["seeded random 0", "seeded random 1"])
def test_backends_agree(robot, controllers, home, full_fk, case):
    if case in AGREE:
        ch = chunk(15, **AGREE[case])
    else:
        rng = np.random.default_rng(int(case[-1]))
        a = np.zeros((20, 14))
        a[:, [0, 1, 2, 7, 8, 9]] = rng.uniform(-0.004, 0.004, 6) + rng.uniform(-1e-3, 1e-3, (20, 6))
        a[:, [3, 4, 5, 10, 11, 12]] = rng.uniform(-0.015, 0.015, 6)
        ch = ActionChunk.from_array(a)
    pm, pp = (controllers[b].plan(ch, home) for b in BACKENDS)
    assert pm.all_reached and pp.all_reached
    dq = np.abs(pm.q - pp.q)
    assert dq.max() <= BACKEND_Q_TOL, f"waypoints differ by {dq.max():.2e} at {robot.joint_names[np.argmax(dq.max(0))]}"
    for qm, qp in zip(pm.q, pp.q, strict=True):
        dp, dr = pose_errors(full_fk(qm), full_fk(qp))
        assert (dp <= BACKEND_EE_TOL).all() and (dr <= BACKEND_ROT_TOL).all()


def test_backends_agree_on_forward_kinematics(robot, controllers):
    rng = np.random.default_rng(3)
    lim = robot.limits
    lo = np.where(np.isfinite(lim.lower), lim.lower, -1.0)
    hi = np.where(np.isfinite(lim.upper), lim.upper, 1.0)
    for _ in range(5):
        q = rng.uniform(lo, hi)
        dp, dr = pose_errors(controllers["mink"].ee_poses(q), controllers["placo"].ee_poses(q))
        assert (dp < 1e-6).all() and (dr < 1e-6).all()


# --------------------------------------------------------------------------- delta modes


def test_delta_modes_give_the_same_waypoints(robot, controllers, home):
    """One physical motion written in the three delta modes plans to the same waypoints."""
    ctrl = controllers["mink"]
    anchor = ctrl.anchor(home)
    ch = chunk(
        12,
        left=(0.004, -0.002, 0.003, 0.02, -0.01, 0.015),
        right=(0.002, 0.003, -0.002, -0.015, 0.02, -0.01),
        grip=(1, 0),
    )
    targets = ch.to_targets(anchor)
    poses = np.concatenate([anchor.ee_poses[None], targets])
    # a base pose that is not the identity, so the chassis frame matters
    base = np.eye(4)
    base[:3, :3] = euler_to_matrix([0.0, 0.0, 0.3])
    base[:3, 3] = [0.2, -0.1, 0.0]
    q0 = robot.home.copy()
    q0[robot.group_index("chassis")] = [0.2, -0.1, 0.3]
    state = state_at(robot, q0)
    moved = np.einsum("ij,hajk->haik", base, poses)
    plans = {}
    for mode in DeltaMode:
        spec = ActionSpec(delta_mode=mode)
        c = chunk_from_poses(moved, ctrl.anchor(state).base_pose, ch.gripper, spec)
        assert c.spec.delta_mode is mode
        plans[mode] = ctrl.plan(c, state)
    ref = plans[DeltaMode.INCREMENTAL]
    assert ref.all_reached
    for mode, plan in plans.items():
        np.testing.assert_allclose(plan.q, ref.q, atol=1e-8, err_msg=str(mode))
        np.testing.assert_array_equal(plan.gripper, ch.gripper)
    # and the deltas really differ between modes (the comparison is not trivial)
    arrays = [chunk_from_poses(moved, base, ch.gripper, ActionSpec(delta_mode=m)).deltas for m in DeltaMode]
    assert not np.allclose(arrays[0], arrays[1]) and not np.allclose(arrays[0], arrays[2])


# --------------------------------------------------------------------------- infeasibility


def test_qp_infeasible_holds_and_flags(robot, monkeypatch, home):
    ctrl = WholeBodyController(robot, "mink")
    calls = {"n": 0}
    real = ctrl.backend._solve

    def failing_after(n_ok):
        def solve(H, c, G, h, lb, ub):
            calls["n"] += 1
            if calls["n"] <= n_ok:
                return real(H, c, G, h, lb, ub)
            return None  # no solution found

        return solve

    ch = chunk(8, left=(0.005, 0, 0, 0, 0, 0), right=(0.005, 0, 0, 0, 0, 0))
    # never feasible: every waypoint holds the start, everything flagged
    monkeypatch.setattr(ctrl.backend, "_solve", failing_after(0))
    plan = ctrl.plan(ch, home)
    assert plan.infeasible.all()
    np.testing.assert_array_equal(plan.q, np.tile(robot.home, (9, 1)))
    assert not plan.reached.any()
    np.testing.assert_allclose(plan.position_error, 0.005 * np.arange(1, 9)[:, None].repeat(2, 1), atol=1e-9)
    # feasible for a while: the plan holds the last feasible configuration
    calls["n"] = 0
    monkeypatch.setattr(ctrl.backend, "_solve", failing_after(3))
    plan = ctrl.plan(ch, home)
    first_bad = int(np.argmax(plan.infeasible))
    assert plan.infeasible[first_bad:].all() and not plan.infeasible[:first_bad].any()
    assert first_bad >= 1
    held = plan.q[first_bad]
    assert not np.allclose(held, robot.home)
    np.testing.assert_array_equal(plan.q[first_bad + 1 :], np.tile(held, (8 - first_bad, 1)))
    monkeypatch.undo()
    # the controller is fine afterwards
    assert ctrl.plan(ch, home).all_reached


def test_placo_infeasible_holds_and_flags(robot, monkeypatch, home):
    ctrl = WholeBodyController(robot, "placo")
    real = ctrl.backend.solver

    class Failing:
        dt = 0.0

        def solve(self, integrate):
            raise RuntimeError("QPError: infeasible (test)")

    monkeypatch.setattr(ctrl.backend, "solver", Failing())
    plan = ctrl.plan(chunk(4, left=(0.005, 0, 0, 0, 0, 0)), home)
    assert plan.infeasible.all() and not plan.reached.any()
    np.testing.assert_array_equal(plan.q, np.tile(robot.home, (5, 1)))
    ctrl.backend.solver = real


# --------------------------------------------------------------------------- errors


def test_state_errors(robot, ctrl, home):
    ch = chunk(2)
    with pytest.raises(ControllerError, match="shape"):
        ctrl.plan(ch, state_at(robot, robot.home[:-1]))
    with pytest.raises(ControllerError, match="shape"):
        ctrl.plan(ch, state_at(robot, np.zeros((2, robot.nq))))
    q = robot.home.copy()
    q[10] = np.nan
    with pytest.raises(ControllerError, match="non-finite"):
        ctrl.plan(ch, state_at(robot, q))
    q[10] = np.inf
    with pytest.raises(ControllerError, match="non-finite"):
        ctrl.plan(ch, state_at(robot, q))
    with pytest.raises(ControllerError, match="other"):
        ctrl.plan(ch, state_at(robot, robot.home, robot="other"))
    with pytest.raises(ControllerError, match="RobotState"):
        ctrl.plan(ch, robot.home)
    with pytest.raises(ControllerError, match="ActionChunk"):
        ctrl.plan(np.zeros((2, 14)), home)
    with pytest.raises(ControllerError, match="ActionChunk"):
        ctrl.plan(ch.to_array().tolist(), home)
    with pytest.raises(ControllerError):
        ctrl.anchor(state_at(robot, robot.home, robot="other"))
    # the robot's own name is fine
    assert ctrl.plan(ch, state_at(robot, robot.home, robot=robot.name)).all_reached


@pytest.mark.parametrize(
    "field, value",
    [
        ("position_cost", 0.0),
        ("position_cost", -1.0),
        ("orientation_cost", float("nan")),
        ("action_rate", 0),
        ("action_rate", float("inf")),
        ("position_tolerance", -1e-3),
        ("orientation_tolerance", 0.0),
        ("collision_detection", 0.0),
        ("chassis_damping", -0.1),
        ("damping", float("nan")),
        ("collision_margin", -0.01),
        ("collision_margin", 0.1),  # not below the detection distance
        ("max_iterations", 0),
        ("max_iterations", 2.5),
        ("solver", "quadprog"),
        ("posture_cost", {"legs": 1.0}),
        ("position_cost", "1.0"),
    ],
)
def test_config_errors(field, value):
    with pytest.raises(ConfigError):
        ControllerConfig(**{field: value})


def test_config_is_frozen_and_valid_by_default():
    cfg = ControllerConfig()
    assert set(ControllerConfig.field_names()) >= {"position_cost", "collision_margin", "solver"}
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.position_cost = 2.0


def test_constructor_errors(robot):
    with pytest.raises(ConfigError, match="unknown controller backend"):
        WholeBodyController(robot, "pinocchio")
    with pytest.raises(ConfigError):
        WholeBodyController(robot, "mink", config={"position_cost": 1.0})
    with pytest.raises(ControllerError):
        WholeBodyController("astribot_s1", "mink")


def test_placo_collision_model_matches_the_mjcf_pairs(robot):
    ctrl = WholeBodyController(robot, "placo")
    model = ctrl.backend.wrapper.collision_model
    kinds = {type(model.geometryObjects[p.first].geometry).__name__ for p in model.collisionPairs}
    kinds |= {type(model.geometryObjects[p.second].geometry).__name__ for p in model.collisionPairs}
    assert "Cylinder" not in kinds and "Capsule" in kinds
    assert len(model.collisionPairs) == len(ctrl.backend.guard.pairs)


def test_solver_choice_osqp_and_missing_solver(robot, home):
    import qpsolvers

    ctrl = WholeBodyController(robot, "mink", ControllerConfig(solver="osqp"))
    plan = ctrl.plan(chunk(5, left=(0.004, 0, 0, 0, 0, 0), right=(0, 0, 0.004, 0, 0, 0)), home)
    assert plan.all_reached and not plan.infeasible.any()
    if "proxqp" not in qpsolvers.available_solvers:  # not a dependency of the project
        with pytest.raises(ConfigError, match="'proxqp' is not installed"):
            ControllerConfig(solver="proxqp")
