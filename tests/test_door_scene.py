"""Tests of the door's physics: the latch blocks by contact until the lever turns, holds
1,000 N, re-latches on its bevel; the closer shuts every door of the ranges."""

from __future__ import annotations

import math
import time

import mujoco
import numpy as np
import pytest

from dele_wbc.tasks.contacts import contacts_with
from dele_wbc.tasks.door import DoorConfig, add_door, door_ids, door_scene_spec, door_state
from dele_wbc.tasks.physics import configure_physics

PUSH = 30.0  # [N], towards +x, at the handle
LATCH_SEEDS = [None, 0, 7, 19]  # None: the nominal door
NO_CLOSER = {"closer_torque": 0.0, "closer_rate": 0.0}


def _config(seed: int | None) -> DoorConfig:
    return DoorConfig() if seed is None else DoorConfig.sample(seed)


def _model(config: DoorConfig) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = door_scene_spec(config).compile()
    return model, mujoco.MjData(model)


def _simulate(model, data, seconds, push=0.0, lever=None):
    """Step ``seconds``; push the leaf at the handle; drive the lever.

    ``lever`` is None (untouched), ("torque", tau) or ("hold", angle), the latter
    a stiff PD on the lever joint through qfrc_applied. Returns the history of
    (door angle, lever angle, bolt position, bolt pushed in, bolt-keeper
    penetration), one row per step.
    """
    ids = door_ids(model)
    bolt = model.geom("door_bolt_tip").id
    keeper = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "door_keeper")
    mujoco.mj_forward(model, data)
    history = []
    for _ in range(round(seconds / model.opt.timestep)):
        # xfrc_applied acts at the leaf's CoM: add the moment of the push about it.
        force = np.array([push, 0.0, 0.0])
        arm = data.site_xpos[ids.handle_site] - data.xipos[ids.leaf_body]
        data.xfrc_applied[ids.leaf_body] = np.concatenate([force, np.cross(arm, force)])
        if lever is not None:
            mode, value = lever
            if mode == "torque":
                tau = value
            else:
                q, qd = data.qpos[ids.lever_qpos], data.qvel[ids.lever_dof]
                tau = 60.0 * (value - q) - 0.5 * qd + 1.5  # 1.5: the spring's feedforward
            data.qfrc_applied[ids.lever_dof] = tau
        mujoco.mj_step(model, data)
        state = door_state(model, data, ids)
        depth = max(
            (
                -data.contact[i].dist
                for i in range(data.ncon)
                if {int(g) for g in data.contact[i].geom} == {bolt, keeper}
            ),
            default=0.0,
        )
        history.append((state.door_angle, state.lever_angle, state.bolt_position, state.bolt_pushed, depth))
    data.xfrc_applied[:] = 0.0
    data.qfrc_applied[:] = 0.0
    return np.array(history)


def test_scene_options_and_names():
    model, _ = _model(DoorConfig())
    assert model.opt.timestep == pytest.approx(0.002)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert model.opt.impratio >= 10
    for kind, name in [
        (mujoco.mjtObj.mjOBJ_BODY, "door_leaf"),
        (mujoco.mjtObj.mjOBJ_BODY, "door_lever"),
        (mujoco.mjtObj.mjOBJ_BODY, "door_bolt"),
        (mujoco.mjtObj.mjOBJ_JOINT, "door_hinge"),
        (mujoco.mjtObj.mjOBJ_JOINT, "door_lever_hinge"),
        (mujoco.mjtObj.mjOBJ_JOINT, "door_bolt_slide"),
        (mujoco.mjtObj.mjOBJ_GEOM, "door_lever_grip"),
        (mujoco.mjtObj.mjOBJ_GEOM, "door_keeper"),
        (mujoco.mjtObj.mjOBJ_GEOM, "door_bolt_tip"),
        (mujoco.mjtObj.mjOBJ_GEOM, "door_leaf_panel"),
        (mujoco.mjtObj.mjOBJ_GEOM, "door_frame_latch_jamb"),
        (mujoco.mjtObj.mjOBJ_SITE, "door_handle_site"),
        (mujoco.mjtObj.mjOBJ_EQUALITY, "door_latch_coupling"),
        (mujoco.mjtObj.mjOBJ_LIGHT, "door_light"),
    ]:
        assert mujoco.mj_name2id(model, kind, name) >= 0, name
    names = [model.body(i).name for i in range(1, model.nbody)]
    names += [model.geom(i).name for i in range(model.ngeom) if model.geom(i).name != "floor"]
    assert all(n.startswith("door_") for n in names)


def test_physical_parameters_reach_the_model():
    config = DoorConfig.sample(5)
    model, _ = _model(config)
    hinge = model.joint("door_hinge")
    assert model.body("door_leaf").mass[0] == pytest.approx(config.leaf_mass, rel=0.02)
    assert model.dof_damping[hinge.dofadr[0]] == pytest.approx(config.hinge_damping)
    assert model.dof_frictionloss[hinge.dofadr[0]] == pytest.approx(config.hinge_frictionloss)
    assert model.dof_armature[hinge.dofadr[0]] > 0
    closer = model.actuator("door_closer")
    assert closer.biasprm[:3] == pytest.approx([-config.closer_torque, -config.closer_rate, 0.0])
    assert closer.gainprm[0] == 0.0
    assert closer.forcelimited[0] and closer.forcerange == pytest.approx([-config.closer_torque, 0.0])
    assert model.jnt_range[hinge.id] == pytest.approx([0.0, 1.7])
    assert model.jnt_stiffness[model.joint("door_lever_hinge").id] == pytest.approx(config.lever_spring)
    assert model.jnt_stiffness[model.joint("door_bolt_slide").id] == pytest.approx(config.latch_spring)
    grip = model.geom("door_lever_grip")
    assert grip.condim[0] in (4, 6) and 1.0 <= grip.friction[0] <= 1.5


@pytest.mark.parametrize("seed", LATCH_SEEDS)
@pytest.mark.parametrize("push", [PUSH, 150.0, 600.0, 1000.0])
def test_latch_holds_a_push_by_contact(seed, push):
    """Up to 1,000 N at the handle for 2 s: the door stays below 1 degree, the bolt sinks
    less than 2 mm into the keeper and is not driven into the leaf."""
    model, data = _model(_config(seed))
    history = _simulate(model, data, 2.0, push=push)
    assert history[:, 0].max() < math.radians(1.0)
    assert history[:, 4].max() < 2e-3  # penetration, impact of the step push included
    assert np.abs(history[:, 3]).max() < 1e-3  # not pushed in
    assert np.abs(history[:, 2]).max() < 1e-3  # the bolt stayed out
    assert door_state(model, data).latched


def test_bolt_is_beveled_on_its_closing_side():
    """The bolt's keeper-side (+x) face is flat over the engagement; its -x tip edge is cut."""
    model, data = _model(DoorConfig())
    mujoco.mj_forward(model, data)
    g = model.geom("door_bolt_tip").id
    mesh = model.geom_dataid[g]
    verts = model.mesh_vert[model.mesh_vertadr[mesh] : model.mesh_vertadr[mesh] + model.mesh_vertnum[mesh]]
    world = data.geom_xpos[g] + verts @ data.geom_xmat[g].reshape(3, 3).T
    tip_y = world[:, 1].min()
    at_tip = world[np.abs(world[:, 1] - tip_y) < 1e-6]
    assert np.ptp(at_tip[:, 0]) < 1e-6  # the tip is an edge on the +x face: fully beveled
    assert at_tip[0, 0] == pytest.approx(world[:, 0].max())


def test_bolt_can_collide_with_the_keeper_only():
    model, _ = _model(DoorConfig())
    bolt = model.geom("door_bolt_tip").id

    def can_collide(a, b):
        return bool(
            model.geom_contype[a] & model.geom_conaffinity[b] or model.geom_contype[b] & model.geom_conaffinity[a]
        )

    partners = {model.geom(g).name for g in range(model.ngeom) if g != bolt and can_collide(bolt, g)}
    assert partners == {"door_keeper"}


def test_without_the_keeper_the_push_opens_the_door():
    """The keeper is what holds the door: remove it and the same push opens it."""
    spec = door_scene_spec(DoorConfig())
    spec.delete(spec.geom("door_keeper"))
    model = spec.compile()
    history = _simulate(model, mujoco.MjData(model), 2.0, push=PUSH)
    assert history[-1, 0] > math.radians(20.0)


@pytest.mark.parametrize("seed", LATCH_SEEDS)
def test_bolt_keeper_contact_carries_the_push(seed):
    model, data = _model(_config(seed))
    ids = door_ids(model)
    bolt, keeper = [model.geom("door_bolt_tip").id], [model.geom("door_keeper").id]
    _simulate(model, data, 1.0, push=PUSH)
    # Re-apply the push for one forward pass so the contact force reflects it.
    force = np.array([PUSH, 0.0, 0.0])
    arm = data.site_xpos[ids.handle_site] - data.xipos[ids.leaf_body]
    data.xfrc_applied[ids.leaf_body] = np.concatenate([force, np.cross(arm, force)])
    mujoco.mj_forward(model, data)
    total = sum(c.normal_force for c in contacts_with(model, data, bolt, keeper))
    # Moment balance about the hinge: the push's moment less the closer's, over the bolt's arm.
    config = _config(seed)
    hinge_y = -0.48 + config.door_width
    moment = PUSH * (hinge_y - data.site_xpos[ids.handle_site][1]) - config.closer_torque
    assert total == pytest.approx(moment / config.door_width, rel=0.15)


@pytest.mark.parametrize("seed", LATCH_SEEDS)
def test_turned_lever_releases_the_door(seed):
    model, data = _model(_config(seed))
    history = _simulate(model, data, 2.0, push=PUSH, lever=("torque", 3.0))
    assert history[-1, 0] > math.radians(20.0)
    assert not door_state(model, data).latched


def test_release_threshold():
    config = DoorConfig()
    release = config.lever_release_angle
    model, data = _model(config)
    below = _simulate(model, data, 1.5, push=PUSH, lever=("hold", 0.7 * release))
    assert below[-200:, 1].max() < 0.8 * release  # the hold really stayed below
    assert below[:, 0].max() < math.radians(1.0)

    model, data = _model(config)
    above = _simulate(model, data, 1.5, push=PUSH, lever=("hold", 1.4 * release))
    assert above[-200:, 1].min() > 1.2 * release
    assert above[-1, 0] > math.radians(10.0)


def test_bolt_follows_the_lever_through_the_equality():
    config = DoorConfig(latch_travel=0.03)
    model, data = _model(config)
    for angle in (0.2, 0.4, 0.6):
        history = _simulate(model, data, 0.5, lever=("hold", angle))
        door, lever, bolt, _, _ = history[-1]
        assert lever == pytest.approx(angle, abs=0.03)
        assert bolt == pytest.approx(config.latch_travel * lever, abs=2e-4)


def test_lever_springs_back_when_released():
    model, data = _model(DoorConfig(lever_spring=0.5))  # the weakest spring
    turned = _simulate(model, data, 0.5, lever=("torque", 3.0))
    assert turned[-1, 1] > 0.75
    back = _simulate(model, data, 1.0)
    assert abs(back[-1, 1]) < 0.01
    assert abs(back[-1, 2]) < 5e-4
    assert door_state(model, data).latched


def test_closed_door_stays_at_rest_under_gravity():
    model, data = _model(DoorConfig())
    history = _simulate(model, data, 5.0)
    assert np.abs(history[:, 0]).max() < 1e-4
    assert np.abs(history[:, 1]).max() < 0.01
    assert np.abs(history[:, 2]).max() < 1e-3
    assert np.abs(data.qvel).max() < 1e-4


def _relatch_time(history, dt=0.002):
    """First time the door is shut with the bolt back in the keeper's pocket, or None."""
    shut = np.flatnonzero((history[:, 0] < 0.002) & (history[:, 2] < 1e-3))
    return None if shut.size == 0 else (shut[0] + 1) * dt


@pytest.mark.parametrize("seed", range(20))
def test_closer_returns_the_door_from_90_degrees_and_relatches(seed):
    """Released at rest from 90 degrees, every seed's door is shut and latched within 5 s."""
    model, data = _model(DoorConfig.sample(seed))
    data.qpos[door_ids(model).hinge_qpos] = math.radians(90.0)
    history = _simulate(model, data, 5.0)
    assert _relatch_time(history) is not None and _relatch_time(history) < 5.0
    assert door_state(model, data).latched
    assert history[-1, 3] < 1e-3  # the spring snapped the bolt back out


def test_closer_corners_of_the_ranges_relatch():
    """The slowest corner (weak closer, heavy wide leaf, most damping and friction, stiffest
    latch spring) still closes from 90 degrees in 5 s; the fastest closes under 2.5 rad/s."""
    slow = DoorConfig(
        closer_torque=7.0,
        closer_rate=-2.0,
        hinge_damping=5.5,
        leaf_mass=20.0,
        door_width=0.9,
        hinge_frictionloss=1.5,
        latch_spring=400.0,
    )
    fast = DoorConfig(
        closer_torque=10.0,
        closer_rate=-0.5,
        hinge_damping=4.0,
        leaf_mass=10.0,
        door_width=0.8,
        hinge_frictionloss=0.3,
        latch_spring=100.0,
    )
    for config, limit in ((slow, 5.0), (fast, 2.0)):
        model, data = _model(config)
        data.qpos[door_ids(model).hinge_qpos] = math.radians(90.0)
        history = _simulate(model, data, 5.0)
        assert _relatch_time(history) < limit
    assert np.diff(history[:, 0]).min() / 0.002 > -2.5


def test_door_pushed_shut_relatches_and_then_holds():
    """Without a closer, a 20 N pull shuts the door from 20 degrees: the bevel drives the bolt in,
    the spring snaps it into the keeper, and the door then holds a 60 N push."""
    model, data = _model(DoorConfig(**NO_CLOSER))
    data.qpos[door_ids(model).hinge_qpos] = math.radians(20.0)
    shut = _simulate(model, data, 3.0, push=-20.0)
    assert shut[:, 3].max() > 0.008  # the keeper pushed the bolt in on its bevel
    # without turning the lever (it twitches as the bolt's damper drags the retractor)
    assert shut[:, 1].max() < 0.1 < DoorConfig().lever_release_angle
    assert _relatch_time(shut) is not None
    assert door_state(model, data).latched
    held = _simulate(model, data, 2.0, push=60.0)
    assert held[:, 0].max() < math.radians(1.0)
    assert door_state(model, data).latched


def test_door_without_a_closer_stays_open():
    model, data = _model(DoorConfig(**NO_CLOSER))
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, "door_closer") < 0
    data.qpos[door_ids(model).hinge_qpos] = math.radians(30.0)
    history = _simulate(model, data, 2.0)
    assert history[-1, 0] == pytest.approx(math.radians(30.0), abs=1e-3)


@pytest.mark.parametrize("seed", range(20))
def test_scene_compiles_and_steps_for_seeds(seed):
    config = DoorConfig.sample(seed)
    model, data = _model(config)
    history = _simulate(model, data, 0.2)
    assert np.all(np.isfinite(history))
    assert not np.any(data.warning.number)
    state = door_state(model, data)
    assert state.handle_pose[2, 3] == pytest.approx(config.handle_height, abs=2e-3)
    assert state.handle_pose[0, 3] == pytest.approx(config.wall_x - 0.06, abs=1e-3)


def test_add_door_to_a_spec_in_degrees():
    """A robot's spec (MJCF default: degrees) takes the door with radian limits."""
    spec = mujoco.MjSpec()
    assert spec.compiler.degree
    robot = spec.worldbody.add_body(name="astribot_base", pos=[0, 0, 0.3])
    robot.add_joint(name="astribot_dummy", type=mujoco.mjtJoint.mjJNT_HINGE, range=[-90, 90])
    robot.add_geom(name="astribot_base_geom", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.2, 0.2, 0.2])
    add_door(spec, DoorConfig())
    configure_physics(spec)
    model = spec.compile()
    assert model.jnt_range[model.joint("door_hinge").id] == pytest.approx([0.0, 1.7])
    assert model.jnt_range[model.joint("door_lever_hinge").id] == pytest.approx([0.0, 0.8])
    assert model.qpos_spring[model.joint("door_lever_hinge").qposadr[0]] == pytest.approx(-0.4)
    assert model.jnt_range[model.joint("astribot_dummy").id] == pytest.approx([-np.pi / 2, np.pi / 2])
    assert model.opt.timestep == pytest.approx(0.002)
    data = mujoco.MjData(model)
    history = _simulate(model, data, 1.0, push=PUSH)
    assert history[:, 0].max() < math.radians(1.0)


def test_physics_runs_faster_than_real_time():
    model, data = _model(DoorConfig())
    _simulate(model, data, 0.2, push=PUSH)
    start = time.perf_counter()
    steps = 2000
    for _ in range(steps):
        mujoco.mj_step(model, data)
    elapsed = time.perf_counter() - start
    assert steps * model.opt.timestep / elapsed > 1.0
