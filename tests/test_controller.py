"""Whole-body controller (``controller.py``): tracking, joint limits, best effort, delta modes, infeasibility, errors.

Tolerances are ``controller_helpers``'s: every waypoint of a reachable chunk within
1 mm and 0.5 degree of its target, checked on the plan's residuals and again by
forward kinematics of the full robot MJCF (``full_fk``); positions within the limits
and per-waypoint steps within ``v_max / action_rate``, both to 1e-9. Self-collision is
in ``test_collision.py``, the two backends' agreement in ``test_backend.py``, the
config in ``test_controller_config.py``.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from controller_helpers import (
    MOVES,
    POS_TOL,
    ROT_TOL,
    SLOW,
    assert_reached,
    assert_velocity_bounded,
    assert_within_limits,
    chunk,
    state_at,
    targets_of,
)
from hypothesis import given
from hypothesis import strategies as st

from dele_wbc.actions import ActionChunk, ActionSpec, DeltaMode, chunk_from_poses, euler_to_matrix
from dele_wbc.controller import ControllerConfig, WholeBodyController
from dele_wbc.controller.backend import pose_errors
from dele_wbc.errors import ConfigError, ControllerError


def arm_steps(translation: float, rotation: float) -> st.SearchStrategy:
    """One arm's per-step delta (dx dy dz droll dpitch dyaw), each within +-translation [m] or +-rotation [rad]."""
    return st.tuples(*[st.floats(-translation, translation)] * 3, *[st.floats(-rotation, rotation)] * 3)


small_step = arm_steps(0.005, 0.02)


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


big_step = arm_steps(0.05, 0.5)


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
    rest = state_at(robot, robot.home)
    with pytest.raises(ControllerError, match="qd"):
        ctrl.plan(ch, replace(rest, qd=np.zeros(robot.nq - 1)))
    blind = np.zeros(robot.nq)
    blind[0] = np.nan  # plans as from rest
    assert ctrl.plan(ch, replace(rest, qd=blind)).all_reached


def test_constructor_errors(robot):
    with pytest.raises(ConfigError, match="unknown controller backend"):
        WholeBodyController(robot, "pinocchio")
    with pytest.raises(ConfigError):
        WholeBodyController(robot, "mink", config={"position_cost": 1.0})
    with pytest.raises(ControllerError):
        WholeBodyController("astribot_s1", "mink")
