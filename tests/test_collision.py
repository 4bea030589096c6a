"""Collision pairs: distances, mink's rows, the broadphase and the step guard; the controller keeping the margin.

Self-collision is held to ``controller_helpers.COLLISION_TOLERANCE``: no pair of
``robot.collision_pairs`` closer than the configured margin minus 2 mm at any waypoint,
distances from ``mujoco.mj_geomDistance`` on the controller's MuJoCo model (``distances``).
"""

from __future__ import annotations

from dataclasses import replace

import mink
import mujoco
import numpy as np
import pytest
from controller_helpers import COLLISION_TOLERANCE, assert_velocity_bounded, assert_within_limits, chunk, state_at

from dele_wbc.controller import ControllerConfig, WholeBodyController
from dele_wbc.controller.collision import CollisionPairs, collision_limit, collision_pairs
from dele_wbc.controller.mink_backend import controller_model
from dele_wbc.controller.obstacles import Obstacle


@pytest.fixture(scope="module")
def setup(robot):
    config = ControllerConfig(collision_recovery=0.0)  # mink's rows exactly
    model = controller_model(robot)
    limit = collision_limit(robot, config, model)
    return robot, model, limit, collision_pairs(robot, config, model)


def configurations(robot, n: int, seed: int = 0, spread: float = 0.6):
    """Random in-limit configurations around home; wide enough to bring arms together."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = robot.home + rng.normal(0.0, spread, robot.nq)
        yield np.clip(q, robot.limits.lower, robot.limits.upper)


def at(model, robot, q) -> mink.Configuration:
    conf = mink.Configuration(model)
    full = np.zeros(model.nq)
    full[robot.mujoco_indices_joints_only(model)] = q
    conf.update(full)
    return conf


def test_rows_are_minks_rows(setup):
    """G, h equal mink's compute_qp_inequalities at dt = 1, restricted to its finite rows."""
    robot, model, limit, pairs = setup
    checked = 0
    for q in configurations(robot, 60):
        conf = at(model, robot, q)
        G, h, distance = pairs.rows(conf.data)
        G_ref, h_ref = limit.compute_qp_inequalities(conf, 1.0)
        finite = np.isfinite(h_ref)
        np.testing.assert_array_equal(h, h_ref[finite])
        np.testing.assert_array_equal(G, G_ref[finite])
        assert (distance[~finite] == limit.collision_detection_distance).all()
        checked += int(finite.sum())
    assert checked > 100  # the configurations do bring pairs into range


def test_distances_match_brute_force(setup):
    """The broadphase drops no pair in reach: every distance equals mj_geomDistance, capped."""
    robot, model, _, pairs = setup
    fromto = np.zeros(6)
    for q in configurations(robot, 40, seed=1):
        data = at(model, robot, q).data
        got = pairs.distances(data)
        reach = pairs.guard_reach
        ref = [mujoco.mj_geomDistance(model, data, a, b, reach, fromto) for a, b in pairs.pairs]
        np.testing.assert_array_equal(got, ref)


def test_broadphase_keeps_every_pair_in_reach_near_a_wall(robot):
    """A wall and a tilted post (big bounding spheres, the broadphase's hard case): the
    distances still equal a brute-force mj_geomDistance over every pair."""
    obstacles = (
        Obstacle("wall", pos=(0.75, 0.0, 1.0), size=(0.02, 1.5, 1.0)),
        Obstacle("post", pos=(0.5, -0.45, 0.9), size=(0.04, 0.04, 0.6), quat=(0.966, 0.0, 0.259, 0.0)),
    )
    config = ControllerConfig(obstacles=obstacles)
    model = controller_model(robot, obstacles)
    pairs = collision_pairs(robot, config, model)
    fromto = np.zeros(6)
    in_range = 0
    for q in configurations(robot, 60, seed=4, spread=0.8):
        data = at(model, robot, q).data
        for reach in (pairs.guard_reach, pairs.detection):
            got = pairs.scan(data, reach)[0]
            ref = [mujoco.mj_geomDistance(model, data, a, b, reach, fromto) for a, b in pairs.pairs]
            np.testing.assert_array_equal(got, ref)
            in_range += int(np.sum(np.asarray(ref) < reach))
    assert in_range > 50


def test_no_pairs_in_range_gives_empty_rows(robot):
    """A pair far apart: no rows, distances at the cap."""
    model = controller_model(robot)
    left, right = model.geom("astribot_arm_left_palm_collision").id, model.geom("astribot_arm_right_palm_collision").id
    pairs = CollisionPairs(model, [(left, right)], margin=0.02, detection=0.08)
    data = at(model, robot, robot.home).data
    G, h, distance = pairs.rows(data)
    assert G.shape == (0, model.nv) and h.shape == (0,)
    assert distance.tolist() == [0.08]


def test_guard_allows():
    """A pair may close down to margin - tolerance; one that started the plan closer may
    close by the slack at most, from where it started."""
    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='0.1'/></worldbody></mujoco>")
    guard = CollisionPairs(model, [], margin=0.02, detection=0.08, tolerance=1e-3, slack=1e-4)
    assert guard.allows(np.array([0.05]), np.array([0.0195]))
    assert not guard.allows(np.array([0.05]), np.array([0.0185]))
    assert guard.allows(np.array([0.01]), np.array([0.01]))
    assert guard.allows(np.array([0.01]), np.array([0.00995]))
    assert not guard.allows(np.array([0.01]), np.array([0.0098]))
    assert not guard.allows(np.array([0.0192]), np.array([0.0185]))  # from above the floor: the floor holds


THIN_LEAF = """
<mujoco><worldbody>
  <geom name="leaf" type="box" size="0.02 0.5 0.5"/>
  <body name="probe" mocap="true"><geom name="probe" type="sphere" size="0.03"/></body>
</worldbody></mujoco>
"""


@pytest.mark.parametrize(
    "start, end, crossed",
    [
        ((-0.075, 0.0, 0.0), (0.075, 0.0, 0.0), True),  # through the 4 cm leaf, 2.5 cm clear both sides
        ((-0.075, 0.0, 0.0), (0.075, 0.0, 0.6), True),  # through and out of range: measured again
        ((-0.075, 0.0, 0.0), (-0.075, 0.3, 0.0), False),  # sliding along it
        ((-0.075, 0.0, 0.0), (-0.05, 0.0, 0.0), False),  # into it: the distances' job, same side
        ((-0.075, 0.0, 0.53), (0.0, 0.0, 0.56), False),  # over its top edge, turning round it
    ],
)
def test_guard_sees_a_step_through_a_thin_part(start, end, crossed):
    """Far on both sides of a step, a pair that changed sides is caught by its separating
    direction; one that stayed on its side is not."""
    model = mujoco.MjModel.from_xml_string(THIN_LEAF)
    data = mujoco.MjData(model)
    guard = CollisionPairs(model, [(model.geom("leaf").id, model.geom("probe").id)], margin=0.02, detection=0.08)
    data.mocap_pos[0] = start
    mujoco.mj_kinematics(model, data)
    start = guard.scan(data)
    before = guard.sides(start)
    assert len(before[0]) == 1
    data.mocap_pos[0] = end
    mujoco.mj_kinematics(model, data)
    scan = guard.scan(data)
    assert guard.crossed(before, guard.sides(scan), data) is crossed
    if crossed:
        assert guard.allows(start[0], scan[0])  # the distances alone see nothing wrong


# --------------------------------------------------------------------------- the controller keeps the margin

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


def test_a_pair_inside_the_margin_is_asked_to_move_apart_by_the_recovery(robot):
    """With ``recovery`` the rows are mink's except inside the margin, where a pair must
    separate by ``min(gain (margin - d), recovery)`` a solve instead of holding."""
    model = controller_model(robot)
    held = collision_pairs(robot, ControllerConfig(collision_recovery=0.0), model)
    moved = collision_pairs(robot, ControllerConfig(collision_recovery=5e-4), model)
    assert moved.recovery == 5e-4 and held.recovery == 0.0
    inside = 0
    for q in configurations(robot, 60, seed=3):
        data = at(model, robot, q).data
        G0, h0, d0 = held.rows(data)
        G1, h1, d1 = moved.rows(data)
        np.testing.assert_array_equal(G1, G0)
        np.testing.assert_array_equal(d1, d0)
        near = d0[d0 < held.detection]
        out = near > held.margin
        np.testing.assert_array_equal(h1[out], h0[out])
        want = np.maximum(held.gain * (near[~out] - held.margin), -5e-4) + held.relaxation
        np.testing.assert_allclose(h1[~out], want, rtol=0, atol=4 * np.finfo(float).eps)
        assert (h1[~out] < 0).all() or not (~out).any()
        inside += int((~out).sum())
    assert inside > 0  # the configurations do press pairs inside the margin


def _wall_ahead(robot, gap: float):
    """A wall across the chassis' path, ``gap`` [m] in front of its collision box at home."""
    probe = controller_model(robot)
    data = at(probe, robot, robot.home).data
    box = probe.geom("astribot_chassis_collision").id
    front = float(data.geom_xpos[box][0] + probe.geom_size[box][0])
    wall = Obstacle("wall", pos=(front + gap + 0.02, 0.0, 0.5), size=(0.02, 1.5, 0.5), groups=("chassis",))
    config = ControllerConfig(obstacles=(wall,))
    model = controller_model(robot, (wall,))
    return config, model, (model.geom("astribot_chassis_collision").id, model.geom("wall").id)


def test_a_pair_closing_at_the_start_keeps_the_start_blends_reach_more(robot):
    """``brake``: the chassis closing on a wall at v keeps ``4 T_b c / 27`` more in its row
    (T_b = collision_braking x 4 v / a, c its closing speed), nothing when it moves away or
    rests, nothing with the margin off."""
    config, model, pair = _wall_ahead(robot, 0.06)
    pairs = collision_pairs(robot, config, model)
    i = pairs.pairs.index(pair)
    data = at(model, robot, robot.home).data
    a = np.full(model.nv, np.inf)
    ix = robot.mujoco_indices_joints_only(model)
    a[ix] = robot.limits.acceleration
    chassis_x = ix[robot.joint_names.index("astribot_chassis_x")]
    v = np.zeros(model.nv)
    v[chassis_x] = 0.3
    _, h_plain, d = pairs.rows(data)
    pairs.brake(data, v, a)
    blend = config.collision_braking * 4 * 0.3 / a[chassis_x]
    assert pairs.braking[i] == pytest.approx(4 * blend * 0.3 / 27, rel=64 * np.finfo(float).eps)
    assert np.count_nonzero(pairs.braking) == 1  # the only pair it closes on
    _, h_braked, _ = pairs.rows(data)
    row = list(np.flatnonzero(d < pairs.detection)).index(i)
    assert h_braked[row] == pytest.approx(
        max(pairs.gain * (d[i] - pairs.margin - pairs.braking[i]), -pairs.recovery) + pairs.relaxation
    )
    assert h_braked[row] < h_plain[row]
    for velocity in (-v, np.zeros(model.nv), None):
        pairs.brake(data, velocity, a)
        assert not pairs.braking.any()
        np.testing.assert_array_equal(pairs.rows(data)[1], h_plain)
    off = collision_pairs(robot, replace(config, collision_braking=0.0), model)
    off.brake(data, v, a)
    assert not off.braking.any()


def test_a_plan_that_starts_closing_on_a_wall_stops_short_of_it_by_the_braking_margin(robot):
    """The controller's plan from a chassis driving at a wall 10 cm ahead: at rest it may
    come to the margin; at 0.3 m/s its waypoints keep the braking margin more."""
    config, _, _ = _wall_ahead(robot, 0.10)
    ctrl = WholeBodyController(robot, "mink", config)
    step = chunk(60, left=(0.012, 0, 0, 0, 0, 0), right=(0.012, 0, 0, 0, 0, 0))  # both hands forward, 72 cm
    rest = state_at(robot, robot.home)
    moving = state_at(robot, robot.home)
    moving.qd[robot.joint_names.index("astribot_chassis_x")] = 0.3
    model = ctrl.backend.model
    box, wall = model.geom("astribot_chassis_collision").id, model.geom("wall").id
    data = mujoco.MjData(model)
    fromto = np.zeros(6)

    def closest(plan) -> float:
        gaps = []
        for q in plan.q:
            data.qpos[robot.mujoco_indices_joints_only(model)] = q
            mujoco.mj_kinematics(model, data)
            gaps.append(mujoco.mj_geomDistance(model, data, box, wall, 1.0, fromto))
        return min(gaps)

    at_rest, braked = closest(ctrl.plan(step, rest)), closest(ctrl.plan(step, moving))
    assert at_rest < config.collision_margin + 0.01  # the hands pull the chassis up to the margin
    assert braked > at_rest + 0.02
