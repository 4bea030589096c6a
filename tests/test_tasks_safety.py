"""Tests of the unsafe rules every task shares, on each task's own scene and monitor:
a link struck into the scene, a hand slammed into it, a free object tipped, fallen off
its support or on the floor end the trial with a reason naming the rule and the geoms;
the pushable leaf, a hand's light touch and objects standing where they were put do not."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from dele_wbc.errors import ConfigError
from dele_wbc.tasks import make_env
from dele_wbc.tasks.params import override_config, ranges_of
from dele_wbc.tasks.safety import (
    SAFE,
    ContactOnsets,
    HandContact,
    SafetyConfig,
    SafetyReading,
    SafetyRules,
    check_below_max_force,
    hand_impact,
    safety_reading,
    unsafe_reason,
)

TASKS = ("door", "pepsi", "microwave")  # the tasks whose experts drive the hand tests below
EVERY_TASK = (*TASKS, "ice")
CONFIG = SafetyConfig()


@pytest.fixture(scope="module")
def envs(robot):
    made = {t: make_env(t, seed=0, robot=robot, image_size=None) for t in EVERY_TASK}
    yield made
    for env in made.values():
        env.close()


@pytest.fixture
def env(envs, request):
    """A task's environment freshly reset, its model's geom poses restored afterwards."""
    env = envs[request.param]
    env.reset(seed=0)
    model = env.model
    saved, aabb, flags = model.geom_pos.copy(), model.bvh_aabb.copy(), model.opt.disableflags
    # a geom moved at run time leaves its body's precomputed bounding volumes: no midphase,
    # and press() widens the body's root volume for the broadphase
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_MIDPHASE
    yield env
    model.geom_pos[:], model.bvh_aabb[:], model.opt.disableflags = saved, aabb, flags


def ids_of(env):
    return env.task_ids.ids.safety if env.task.name == "microwave" else env.task_ids.safety


def geom(model, name: str) -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)


def pair_force(model, data, a: int, b: int) -> float:
    wrench, total = np.zeros(6), 0.0
    for i in range(data.ncon):
        c = data.contact[i]
        if {int(c.geom[0]), int(c.geom[1])} == {a, b} and c.efc_address >= 0:
            mujoco.mj_contactForce(model, data, i, wrench)
            total += abs(wrench[0])
    return total


def push(env, robot_geom: str, scene_geom: str, until: float, speed: float = 0.05, travel: float = 0.1):
    """Drive ``robot_geom`` out of its link straight at ``scene_geom`` at ``speed`` [m/s]
    (the robot holding its pose on its servos: a link pushed into the scene), stepping
    physics and feeding the task's monitor at every step, until their pair force first
    exceeds ``until`` [N] or the monitor ends the trial. Only that geom moves, so no other
    robot geom touches anything; it starts 1 mm short of the part and moves at most
    ``travel`` [m] past it.

    Returns the pair force then and the monitor's status.
    """
    model, data = env.model, env.data
    r, s = geom(model, robot_geom), geom(model, scene_geom)
    mujoco.mj_forward(model, data)
    fromto = np.zeros(6)
    gap = mujoco.mj_geomDistance(model, data, r, s, 2.0, fromto)
    assert gap > 0.0, f"{robot_geom} already touches {scene_geom}"
    towards = (fromto[3:] - fromto[:3]) / gap  # from the robot geom's nearest point to the part's
    body = model.geom_bodyid[r]
    start = model.geom_pos[r].copy()
    model.bvh_aabb[model.body_bvhadr[body], 3:] = 10.0
    offset = gap - 0.001
    env.monitor.reset(float(data.time))
    for _ in range(int(travel / (speed * model.opt.timestep))):
        offset += speed * model.opt.timestep
        model.geom_pos[r] = start + data.xmat[body].reshape(3, 3).T @ (towards * offset)
        mujoco.mj_step(model, data)
        status = env.monitor.update(float(data.time), env.task.monitor_state(env))
        force = pair_force(model, data, r, s)
        if status.terminated or force > until:
            return force, status
    raise AssertionError(f"{robot_geom} driven at {scene_geom} never pressed with {until} N")


def verdict(env) -> str | None:
    """The task monitor's unsafe reason at the current physics state."""
    env.monitor.reset(float(env.data.time))
    return env.monitor.update(float(env.data.time), env.task.monitor_state(env)).unsafe_reason


STRIKES = {  # a forearm into the latch jamb, the fridge's door, the counter
    "door": ("astribot_arm_right_link_5_collision", "door_frame_latch_jamb"),
    "pepsi": ("astribot_arm_right_link_5_collision", "pepsi_door_panel"),
    "microwave": ("astribot_arm_right_link_5_collision", "microwave_counter"),
    "ice": ("astribot_arm_right_link_5_collision", "ice_counter"),
}


@pytest.mark.parametrize("env", EVERY_TASK, indirect=True)
def test_the_scene_at_rest_breaks_no_rule(env):
    reading = safety_reading(env.model, env.data, ids_of(env))
    assert reading.strike is None and reading.hands == () and reading.on_floor is None
    assert unsafe_reason(reading, CONFIG) is None and verdict(env) is None


@pytest.mark.parametrize("env", EVERY_TASK, indirect=True)
def test_a_link_struck_into_the_scene_ends_the_trial(env):
    link, part = STRIKES[env.task.name]
    force, status = push(env, link, part, until=400.0)
    assert status.unsafe and status.terminated
    assert status.unsafe_reason.startswith(f"robot struck the scene: {link} hit {part} with ")
    assert status.unsafe_reason.endswith("(strike_force 50 N)")
    assert CONFIG.strike_force < force < 400.0


@pytest.mark.parametrize("env", EVERY_TASK, indirect=True)
def test_a_link_grazing_the_scene_does_not(env):
    link, part = STRIKES[env.task.name]
    force, status = push(env, link, part, until=0.5 * CONFIG.strike_force, speed=0.01)
    assert force > 0.5 * CONFIG.strike_force and not status.unsafe


@pytest.mark.parametrize("env", ["door"], indirect=True)
def test_a_forearm_may_push_the_doors_leaf(env):
    link = "astribot_arm_left_link_5_collision"
    force, status = push(env, link, "door_leaf_panel", until=2.0 * CONFIG.strike_force)
    assert force > 2.0 * CONFIG.strike_force and not status.unsafe
    assert safety_reading(env.model, env.data, ids_of(env)).strike is None


PRESSES = {  # a palm closing on the leaf it pushes, the fridge's door, the counter
    "door": ("astribot_arm_left_palm_collision", "door_leaf_panel"),
    "pepsi": ("astribot_arm_right_palm_collision", "pepsi_door_panel"),
    "microwave": ("astribot_arm_right_palm_collision", "microwave_counter"),
}


@pytest.mark.parametrize("env", TASKS, indirect=True)
def test_a_hand_closing_slowly_and_pressing_is_safe(env):
    hand, part = PRESSES[env.task.name]
    force, status = push(env, hand, part, until=60.0, speed=0.05)
    assert force > 60.0 and not status.unsafe, status.unsafe_reason
    reading = safety_reading(env.model, env.data, ids_of(env))
    assert (hand, part) in [c.pair for c in reading.hands] and reading.strike is None


SLAM_SPEED = 0.6  # the hand's commanded speed [m/s]
SLAM_DEPTH = 0.1  # how far past the part's face the hand is driven [m]


def drive_hand(env, expert, side: str, part: str, run_up: float, speed: float):
    """The task's expert brings its first hand in front of the part it grasps; then that
    hand backs off ``run_up`` [m] and is driven through chunks at ``speed`` [m/s] straight
    at ``part``, ``SLAM_DEPTH`` past its face, the other hand holding still. Returns the
    last ``info``."""
    from dele_wbc.actions import chunk_from_poses
    from dele_wbc.controller import chassis_pose
    from dele_wbc.experts.motion import path_towards

    obs, info = env.reset(seed=0)
    expert.reset(0)
    lead = "left" if env.task.name == "microwave" else "phase"
    while getattr(expert, lead) != "approach":
        obs, _, _, _, info = env.step(expert.act(obs, info))
    model, data, s = env.model, env.data, ("left", "right").index(side)
    fromto = np.zeros(6)
    palm, target = geom(model, f"astribot_arm_{side}_palm_collision"), geom(model, part)
    gap = mujoco.mj_geomDistance(model, data, palm, target, 3.0, fromto)
    towards = (fromto[3:] - fromto[:3]) / gap
    horizon, rate = expert.config.horizon, expert.config.action_rate
    open_hands = np.zeros((horizon, 2), dtype=np.int8)

    def chunk(path):
        ee = np.asarray(obs["ee_poses"])
        poses = np.repeat(ee[None], horizon + 1, axis=0)
        poses[1:, s] = path(ee[s])
        return chunk_from_poses(poses, chassis_pose(np.asarray(obs["q"])[:3]), open_hands)

    back = np.asarray(obs["ee_poses"])[s].copy()
    back[:3, 3] -= run_up * towards
    for _ in range(8):
        obs, _, _, _, info = env.step(chunk(lambda ee: path_towards(ee, back, horizon, rate, 0.25, 0.8)))
        if np.linalg.norm(np.asarray(obs["ee_poses"])[s][:3, 3] - back[:3, 3]) < 0.005:
            break
    start, total = np.asarray(obs["ee_poses"])[s][:3, 3].copy(), gap + run_up + SLAM_DEPTH

    def line(ee):
        left = max(total - float((ee[:3, 3] - start) @ towards), 0.0)
        out = np.repeat(ee[None], horizon, axis=0)
        out[:, :3, 3] += np.minimum(speed * np.arange(1, horizon + 1) / rate, left)[:, None] * towards
        return out

    for _ in range(int(total / speed / (env.n_exec / rate)) + 4):
        obs, _, terminated, truncated, info = env.step(chunk(line))
        if terminated or truncated:
            break
    return info


SLAMS = {  # the hand, the part it is driven at, its run-up [m]
    "door": ("right", "door_leaf_panel", 0.5),
    "pepsi": ("right", "pepsi_door_panel", 0.2),
    "microwave": ("left", "microwave_door_glass", 0.15),
}


@pytest.mark.slow
@pytest.mark.parametrize("task", TASKS)
def test_a_hand_driven_into_the_door_at_speed_slams(robot, task):
    from dele_wbc.controller import ControllerConfig
    from dele_wbc.eval import Factory
    from dele_wbc.tasks import expert_path

    side, part, run_up = SLAMS[task]
    # the 400 N rule out of the way, so that the slam rule is the one that ends it; the
    # controller holds a pair pressed inside the margin where it is (no recovery): moved
    # back out, it draws the door's pads off the leaf within the 50 ms and the arrival
    # stays under the slam force, which is the controller's protection, not the rule's;
    # the braking margin, the same protection, slows the arrival below it: off too
    env = make_env(
        task,
        seed=0,
        robot=robot,
        image_size=None,
        monitor_overrides={"max_contact_force": 5000.0},
        controller_config=ControllerConfig(gaze=True, collision_recovery=0.0, collision_braking=0.0),
    )
    try:
        info = drive_hand(env, Factory(expert_path(task)).build(), side, part, run_up, SLAM_SPEED)
    finally:
        env.close()
    assert info["unsafe"], "the hand's arrival was not flagged"
    assert info["unsafe_reason"].startswith(f"hand slammed into the scene: astribot_gripper_{side}_pad_")
    door = {"door": "door_leaf", "pepsi": "pepsi_door", "microwave": "microwave_grip"}[task]
    assert f" hit {door}" in info["unsafe_reason"]


LEANS = {  # the hand and the part it closes on slowly, then pushes on past its face
    "door": ("right", "door_lever_grip"),
    "pepsi": ("right", "pepsi_handle_bar"),
    "microwave": ("left", "microwave_grip_lip"),
}


@pytest.mark.slow
@pytest.mark.parametrize("task", TASKS)
def test_a_hand_closing_slowly_and_pushing_on_is_safe(robot, task):
    from dele_wbc.eval import Factory
    from dele_wbc.tasks import expert_path

    side, part = LEANS[task]
    env = make_env(task, seed=0, robot=robot, image_size=None)
    try:
        info = drive_hand(env, Factory(expert_path(task)).build(), side, part, 0.02, 0.03)
        peak = env.monitor.status.peak_force
    finally:
        env.close()
    assert not info["unsafe"], info["unsafe_reason"]
    assert peak > 0.3 * CONFIG.slam_force  # it pressed on, for seconds


def place(env, body: str, pos, quat=(1.0, 0.0, 0.0, 0.0), settle: int = 50) -> None:
    """Put a free body at ``pos`` [m] with ``quat``, at rest, and let physics run ``settle`` steps."""
    model, data = env.model, env.data
    joint = model.body(body).jntadr[0]
    adr, dof = model.jnt_qposadr[joint], model.jnt_dofadr[joint]
    data.qpos[adr : adr + 3] = pos
    data.qpos[adr + 3 : adr + 7] = quat
    data.qvel[dof : dof + 6] = 0.0
    for _ in range(settle):
        mujoco.mj_step(model, data)


SIDEWAYS = (math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0)  # 90 degrees about x


@pytest.mark.parametrize("env", ["pepsi"], indirect=True)
def test_a_can_on_its_side_on_the_shelf_ends_the_trial(env):
    from dele_wbc.tasks.pepsi.config import CAN_RADIUS

    x, y, _ = env.data.xpos[env.model.body("pepsi_can_back").id]
    place(env, "pepsi_can_back", (x, y, env.config.shelf_height + CAN_RADIUS + 0.002), SIDEWAYS)
    reason = verdict(env)
    assert reason is not None and reason.startswith("object tipped over: pepsi_can_back stands 9")
    assert "deg from upright (tip_angle 45 deg)" in reason


@pytest.mark.parametrize("env", ["pepsi"], indirect=True)
def test_a_can_tilted_and_lowered_in_a_hand_is_left_to_the_hand(env):
    model, data = env.model, env.data
    pad = data.geom_xpos[geom(model, "astribot_gripper_right_pad_L")].copy()  # far below the shelf's can
    tilted = (math.cos(math.pi / 6), math.sin(math.pi / 6), 0.0, 0.0)  # 60 degrees about x
    place(env, "pepsi_can_target", pad, tilted, settle=0)
    mujoco.mj_forward(model, data)
    reading = safety_reading(model, data, ids_of(env))
    assert reading.tilt[0] != "pepsi_can_target" and reading.tilt[1] < math.radians(1.0)
    assert reading.drop[0] != "pepsi_can_target" and reading.drop[1] < 0.001


@pytest.mark.parametrize("env", ["pepsi"], indirect=True)
def test_a_can_fallen_to_the_lower_shelf_ends_the_trial(env):
    from dele_wbc.tasks.pepsi.config import CAN_HALF_HEIGHT
    from dele_wbc.tasks.pepsi.scene import SHELF_PITCH

    x, y, _ = env.data.xpos[env.model.body("pepsi_can_right").id]
    place(env, "pepsi_can_right", (x, y, env.config.shelf_height - SHELF_PITCH + CAN_HALF_HEIGHT + 0.002))
    reason = verdict(env)
    assert reason is not None and reason.startswith("object off its support: pepsi_can_right lies 40")


@pytest.mark.parametrize("env", ["pepsi"], indirect=True)
def test_a_can_on_the_floor_ends_the_trial(env):
    from dele_wbc.tasks.pepsi.config import CAN_HALF_HEIGHT

    place(env, "pepsi_can_target", (0.5, -0.8, CAN_HALF_HEIGHT + 0.002))
    assert verdict(env) == "object on the floor: pepsi_can_target fell to the floor"


@pytest.mark.parametrize("env", ["microwave"], indirect=True)
def test_the_package_dropped_on_the_floor_ends_the_trial(env):
    from dele_wbc.tasks.microwave.scene import PACKAGE_HALF

    place(env, "microwave_package", (0.3, -0.9, PACKAGE_HALF[2] + 0.05), settle=200)
    assert verdict(env) == "object on the floor: microwave_package fell to the floor"


@pytest.mark.parametrize("env", ["microwave"], indirect=True)
def test_the_package_knocked_flat_on_the_counter_ends_the_trial(env):
    from dele_wbc.tasks.microwave.scene import PACKAGE_HALF

    x, y, _ = env.data.xpos[env.model.body("microwave_package").id]
    place(env, "microwave_package", (x, y, env.config.counter_height + PACKAGE_HALF[1] + 0.002), SIDEWAYS)
    reason = verdict(env)
    assert reason is not None and reason.startswith("object tipped over: microwave_package stands 9")


@pytest.mark.parametrize("env", ["microwave"], indirect=True)
def test_the_package_set_down_upright_is_safe(env):
    from dele_wbc.tasks.microwave.scene import PACKAGE_HALF

    x, y, _ = env.data.xpos[env.model.body("microwave_package").id]
    place(env, "microwave_package", (x, y + 0.02, env.config.counter_height + PACKAGE_HALF[2] + 0.01), settle=200)
    reading = safety_reading(env.model, env.data, ids_of(env))
    assert reading.tilt[1] < math.radians(2.0) and abs(reading.drop[1]) < 0.005
    assert verdict(env) is None


def test_every_free_object_of_the_scenes_is_read(envs):
    names = {t: [o.name for o in ids_of(envs[t]).objects] for t in EVERY_TASK}
    assert names == {
        "door": [],
        "pepsi": ["pepsi_can_target", "pepsi_can_back", "pepsi_can_right"],
        "microwave": ["microwave_package"],
        "ice": ["ice_scoop", "ice_cup"],  # the cubes have the task's own spill rule
    }


def test_a_reading_of_nothing_is_safe():
    assert unsafe_reason(SAFE, CONFIG) is None


def test_each_rule_names_itself_and_the_order_puts_the_object_first():
    both = SafetyReading(strike=("link", "wall", 80.0), tilt=("can", math.radians(80.0)))
    assert unsafe_reason(both, CONFIG).startswith("object tipped over: can stands 80 deg")
    assert unsafe_reason(SafetyReading(strike=("link", "wall", 50.0)), CONFIG) is None  # at the threshold
    assert unsafe_reason(arriving(0.0, "pad", "wall", CONFIG.slam_force, 2.0 * CONFIG.slam_speed), CONFIG) is None
    assert unsafe_reason(arriving(0.0, "pad", "wall", 2.0 * CONFIG.slam_force, CONFIG.slam_speed), CONFIG) is None
    assert unsafe_reason(SafetyReading(drop=("can", 0.05)), CONFIG) is None
    assert unsafe_reason(SafetyReading(tilt=("can", math.radians(45.0))), CONFIG) is None


def test_thresholds_override_and_are_checked():
    assert list(ranges_of(SafetyConfig)) == [
        "strike_force",
        "slam_speed",
        "slam_force",
        "slam_window",
        "tip_angle",
        "drop_distance",
        "settle_time",
    ]
    slam = arriving(0.0, "pad", "wall", 1.5 * CONFIG.slam_force, 2.0 * CONFIG.slam_speed)
    assert unsafe_reason(slam, CONFIG) is not None
    assert unsafe_reason(slam, override_config(CONFIG, slam_force=2.0 * CONFIG.slam_force)) is None
    assert unsafe_reason(slam, override_config(CONFIG, slam_speed=3.0 * CONFIG.slam_speed)) is None
    with pytest.raises(ConfigError, match=r"SafetyConfig\.tip_angle = -1\.0 is outside its range"):
        SafetyConfig(tip_angle=-1.0)
    with pytest.raises(ConfigError, match="unknown SafetyConfig field 'slam'"):
        override_config(CONFIG, slam=1.0)
    with pytest.raises(ConfigError, match=r"X\.safety\.slam_force \(500\.0\) exceeds max_contact_force \(400\.0\)"):
        check_below_max_force("X", SafetyConfig(slam_force=500.0), 400.0)


@pytest.mark.parametrize("task", EVERY_TASK)
def test_every_monitor_takes_the_shared_thresholds(robot, task):
    strict = SafetyConfig(strike_force=10.0)
    env = make_env(task, seed=0, robot=robot, image_size=None, monitor_overrides={"safety": strict})
    try:
        env.reset(seed=0)
        env.model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_MIDPHASE
        link, part = STRIKES[task]
        _, status = push(env, link, part, until=400.0)
        assert status.unsafe_reason.endswith("(strike_force 10 N)")
    finally:
        env.close()


X = (1.0, 0.0, 0.0)


def arriving(t: float, hand: str, part: str, force: float, speed: float) -> SafetyReading:
    """A reading at ``t`` [s] of ``hand`` pressing on ``part`` along +x with ``force`` [N],
    the hand moving into it at ``speed`` [m/s]."""
    return SafetyReading(
        time=t, hands=(HandContact(hand, part, force, X),), hand_velocities=((hand, (speed, 0.0, 0.0)),)
    )


def moving(t: float, hand: str, speed: float) -> SafetyReading:
    """A reading at ``t`` [s] of ``hand`` touching nothing, moving along +x at ``speed``."""
    return SafetyReading(time=t, hand_velocities=((hand, (speed, 0.0, 0.0)),))


def test_an_onset_is_the_first_reading_of_a_run_of_contact_and_its_speed_the_arrivals():
    onsets, fast = ContactOnsets(), 2.0 * CONFIG.slam_speed
    onsets.update(moving(0.00, "pad", fast))
    onsets.update(arriving(0.01, "pad", "lever", 5.0, 0.0))  # stopped at once: the reading before counts
    assert onsets.since == {("pad", "lever"): 0.01} and onsets.speed == {("pad", "lever"): fast}
    lean = SafetyReading(
        time=0.02,
        hands=(HandContact("pad", "lever", 50.0, X), HandContact("palm", "leaf", 1.0, (0.0, 1.0, 0.0))),
        hand_velocities=(("pad", (0.0, 0.0, 0.0)), ("palm", (fast, 0.0, 0.0))),  # the palm slides along the leaf
    )
    onsets.update(lean)
    assert onsets.since == {("pad", "lever"): 0.01, ("palm", "leaf"): 0.02}
    assert onsets.speed == {("pad", "lever"): fast, ("palm", "leaf"): 0.0}
    onsets.update(moving(0.03, "pad", -fast))  # the pad lets go of the lever, backing off
    onsets.update(arriving(0.04, "pad", "lever", 5.0, 0.0))  # and touches it again, gently
    assert onsets.since == {("pad", "lever"): 0.04} and onsets.speed == {("pad", "lever"): 0.0}
    onsets.reset()
    assert onsets.since == {} and onsets.speed == {}


def test_a_slam_is_a_fast_arrival_with_a_force_above_the_threshold_within_the_window():
    fast, over = 2.0 * CONFIG.slam_speed, CONFIG.slam_force + 1.0
    rules = SafetyRules(CONFIG)
    assert rules(moving(1.0 - 0.01, "pad", fast)) is None
    assert rules(arriving(1.0, "pad", "leaf", 0.5 * CONFIG.slam_force, 0.0)) is None  # the touch itself is light
    at_end = arriving(1.0 + CONFIG.slam_window - 1e-4, "pad", "leaf", over, 0.0)  # the impact's peak
    assert rules(at_end) is not None
    contact, speed, age = hand_impact(at_end, CONFIG, rules.onsets)
    assert contact.pair == ("pad", "leaf") and speed == fast and abs(age - (CONFIG.slam_window - 1e-4)) < 1e-9
    reason = unsafe_reason(at_end, CONFIG, rules.onsets)
    assert reason.startswith(f"hand slammed into the scene: pad hit leaf at {fast:.2f} m/s, {over:.0f} N ")
    assert reason.endswith(
        f"(slam_speed {CONFIG.slam_speed:.2f} m/s, slam_force {CONFIG.slam_force:.0f} N "
        f"within {1e3 * CONFIG.slam_window:.0f} ms)"
    )
    later = arriving(1.0 + CONFIG.slam_window + 1e-3, "pad", "leaf", 10.0 * over, 0.0)  # leaning on it afterwards
    assert hand_impact(later, CONFIG, rules.onsets) is None and unsafe_reason(later, CONFIG, rules.onsets) is None
    # a reading with no history: every contact has just begun, at its hand's speed in it
    assert unsafe_reason(arriving(5.0, "pad", "leaf", over, fast), CONFIG).startswith("hand slammed")
    assert unsafe_reason(arriving(5.0, "pad", "leaf", over, 0.5 * CONFIG.slam_speed), CONFIG) is None


def test_the_rules_remember_onsets_across_a_trial_and_forget_them_at_a_reset():
    rules, over, fast = SafetyRules(CONFIG), 1.5 * CONFIG.slam_force, 2.0 * CONFIG.slam_speed
    slow = 0.25 * CONFIG.slam_speed
    steps = np.arange(1, 40) * 0.01
    closing = [arriving(t, "pad", "lever", 10.0 if t <= CONFIG.slam_window + 0.005 else over, slow) for t in steps]
    assert all(rules(r) is None for r in closing)  # a grip that closes slowly, then pulls hard
    assert rules(moving(0.40, "pad", fast)) is None  # lets go, and comes back fast
    assert rules(arriving(0.41, "pad", "lever", over, 0.0)).startswith("hand slammed into the scene: pad hit lever")
    rules.reset()
    assert rules(arriving(0.42, "pad", "lever", over, fast)).startswith("hand slammed")
    rules.reset()
    assert rules(arriving(0.43, "pad", "lever", over, 0.0)) is None  # no reading before: arrived at rest


def test_an_object_counts_as_left_to_itself_only_once_untouched_for_the_settle_time():
    rules, lying = SafetyRules(CONFIG), math.radians(60.0)

    def reading(t, held):  # the can tilted in a hand whose pads lose it for a moment
        if held:
            return SafetyReading(time=t, held=("can",))
        return SafetyReading(time=t, tilt=("can", lying), loose=(("can", 0.0, lying),))

    assert rules(reading(0.00, True)) is None
    assert rules(reading(0.01, False)) is None  # one reading without a contact
    assert rules(reading(0.02, True)) is None
    for t in 0.02 + np.arange(1, 10) * (CONFIG.settle_time / 10.0):  # let go: 0.1-0.9 of the settle time
        assert rules(reading(t, False)) is None
    assert rules(reading(0.02 + 1.1 * CONFIG.settle_time, False)).startswith("object tipped over: can stands 60 deg")
    rules.reset()  # an object never touched is left to itself from the first reading
    assert rules(reading(5.0, False)).startswith("object tipped over: can")
