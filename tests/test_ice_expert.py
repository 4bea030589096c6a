"""The scripted add-ice expert: strict-valid chunks, a closed loop that adds ice and
restores the scene, and cubes thrown at the gripper that squeezes the scoop's handle."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from dele_wbc.actions import ActionChunk, ActionSpec
from dele_wbc.experts.ice import LEFT_PHASES, RIGHT_PHASES, IceExpert
from dele_wbc.tasks import make_env
from dele_wbc.tasks.ice.scene import cube_name


def test_the_first_chunk_reaches_for_the_scoop_and_the_lid(robot):
    env = make_env("ice", robot=robot, image_size=None)
    obs, info = env.reset(seed=0)
    expert = IceExpert()
    chunk = expert.act(obs, info)
    assert isinstance(chunk, ActionChunk) and chunk.horizon == 60 and not chunk.violations()
    ActionChunk.from_array(chunk.to_array(), ActionSpec(on_violation="reject", strict_gripper=True))
    assert (expert.left, expert.right) == (LEFT_PHASES[0], RIGHT_PHASES[0])
    raw = chunk.to_array()
    env.close()
    # both hands move: the left towards the lid's lip, the right towards the handle, both open
    assert np.abs(raw[:, 0:3]).sum() > 0.0 and np.abs(raw[:, 7:10]).sum() > 0.0
    assert not raw[:, 13].any()


@pytest.mark.slow
def test_closed_loop_adds_ice_and_restores_the_scene(robot):
    """Seed 0 through the real controller, as ``run_task.py`` runs it (``n_exec`` 15): scoop,
    lid, cup, a scoopful, ice in the cup, everything put back and the lid closed."""
    env = make_env("ice", robot=robot, image_size=None, n_exec=15)
    obs, info = env.reset(seed=0)
    expert = IceExpert()
    for _ in range(250):
        chunk = expert.act(obs, info)
        assert not chunk.violations(), chunk.violations()
        obs, _, terminated, truncated, info = env.step(chunk)
        assert info["fault"] is None
        if terminated or truncated:
            break
    status = env.status
    env.close()
    assert not status.unsafe, status.unsafe_reason
    assert status.success, (status.stage, expert.left, expert.right)
    assert info["ice"].lid_angle < math.radians(3.0) and info["ice"].cubes_in_cup >= 2


def _penetration(model, data, a: int, b: int) -> float:
    return max(0.0, -mujoco.mj_geomDistance(model, data, a, b, 0.05, None))


def _robot_touched(data, cubes, robot_geoms) -> set[int]:
    """The cubes of ``cubes`` a robot geom touches now."""
    pairs = data.contact.geom[: data.ncon]
    return {int(c) for g1, g2 in pairs for c, o in ((g1, g2), (g2, g1)) if c in cubes and o in robot_geoms}


@pytest.mark.slow
def test_cubes_thrown_at_the_closed_gripper_squeezing_the_handle_do_not_pass_through_it(robot):
    env = make_env("ice", robot=robot, image_size=None)
    obs, info = env.reset(seed=1)
    expert = IceExpert()
    for _ in range(20):  # until the handle is held
        obs, _, _, _, info = env.step(expert.act(obs, info))
        if info["ice"].scoop_held[1]:
            break
    assert info["ice"].scoop_held[1], expert.right
    model, data = env.model, env.data
    pads = [model.geom(g).id for g in robot.pad_geoms("right")]
    cubes = [model.geom(cube_name(k)).id for k in range(4)]
    robot_geoms = robot.geom_ids(model)
    # four cubes thrown at 1 m/s at the fingers: onto the outer faces of both (across the grip)
    # and at their sides
    left, right = (np.array(data.geom_xpos[p]) for p in pads)
    centre = (left + right) / 2
    tool = np.asarray(obs["ee_poses"][1])
    across, side = tool[:3, 0], tool[:3, 2]  # the closing axis; the pads' width
    starts = [centre + 0.05 * across, centre - 0.05 * across, centre + 0.05 * side, centre - 0.05 * side]
    for g, start in zip(cubes, starts, strict=True):
        joint = model.body_jntadr[model.geom_bodyid[g]]
        a, v = model.jnt_qposadr[joint], model.jnt_dofadr[joint]
        data.qpos[a : a + 3] = start
        data.qpos[a + 3 : a + 7] = [1.0, 0.0, 0.0, 0.0]
        data.qvel[v : v + 3] = (centre - start) / np.linalg.norm(centre - start)
        data.qvel[v + 3 : v + 6] = 0.0
    mujoco.mj_forward(model, data)
    deepest, hits = 0.0, set()
    for _ in range(500):  # 1 s, the arm holding its last targets and the gripper closed
        mujoco.mj_step(model, data)
        deepest = max(deepest, *(_penetration(model, data, c, p) for c in cubes for p in pads))
        hits |= _robot_touched(data, cubes, robot_geoms)
    state = env.task.monitor_state(env)
    env.close()
    pad_half = float(robot.build_mujoco_spec().compile().geom(robot.pad_geoms("right")[0]).size[0])
    assert len(hits) == len(cubes), "every cube hit the hand"
    assert deepest < pad_half, f"a cube sank {1e3 * deepest:.1f} mm into a pad"
    assert state.scoop_held[1], "the grip still holds the handle after the hits"
