"""Tests of the door state reader and the contact helper."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from dele_wbc.tasks.contacts import contacts_with, geoms_with_prefix
from dele_wbc.tasks.door import LATCH_ENGAGEMENT, DoorConfig, DoorModelError, door_ids, door_scene_spec, door_state

CONFIG = DoorConfig()


@pytest.fixture
def scene():
    model = door_scene_spec(CONFIG).compile()
    return model, mujoco.MjData(model), door_ids(model)


def _set(model, data, ids, door=0.0, lever=0.0, bolt=0.0):
    data.qpos[ids.hinge_qpos] = door
    data.qpos[ids.lever_qpos] = lever
    data.qpos[ids.bolt_qpos] = bolt
    mujoco.mj_forward(model, data)
    return door_state(model, data, ids)


def _rz(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_door_ids_reject_a_model_without_a_door():
    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
    with pytest.raises(DoorModelError, match="door_hinge"):
        door_ids(model)


def test_state_reads_hand_set_joints(scene):
    model, data, ids = scene
    data.qvel[ids.hinge_dof] = 0.3
    data.qvel[ids.lever_dof] = -0.2
    state = _set(model, data, ids, door=0.5, lever=0.3, bolt=0.0084)
    assert state.door_angle == pytest.approx(0.5)
    assert state.lever_angle == pytest.approx(0.3)
    assert state.bolt_position == pytest.approx(0.0084)
    assert state.door_velocity == pytest.approx(0.3)
    assert state.lever_velocity == pytest.approx(-0.2)
    assert not state.latched  # the door is open
    assert door_state(model, data).door_angle == state.door_angle  # ids are optional


@pytest.mark.parametrize(
    "door, bolt, latched",
    [
        (0.0, 0.0, True),
        (0.005, 0.5 * LATCH_ENGAGEMENT, True),
        (0.0, 1.2 * LATCH_ENGAGEMENT, False),  # bolt retracted past the keeper
        (0.05, 0.0, False),  # door open, bolt out (past the keeper)
    ],
)
def test_latched(scene, door, bolt, latched):
    model, data, ids = scene
    assert _set(model, data, ids, door=door, bolt=bolt).latched is latched


def test_handle_pose_at_rest(scene):
    model, data, ids = scene
    pose = _set(model, data, ids).handle_pose
    assert pose.shape == (4, 4)
    assert pose[:3, 3] == pytest.approx([CONFIG.wall_x - 0.06, -0.35, CONFIG.handle_height], abs=2e-3)
    assert pose[:3, 0] == pytest.approx([0.0, 1.0, 0.0])  # along the grip, towards the hinge
    assert pose[:3, 1] == pytest.approx([0.0, 0.0, -1.0])  # the way the grip turns
    assert pose[:3, 2] == pytest.approx([-1.0, 0.0, 0.0])  # door normal, towards the robot
    assert pose[3] == pytest.approx([0.0, 0.0, 0.0, 1.0])


@pytest.mark.parametrize("angle", [0.3, 0.9, 1.6])
def test_handle_pose_rotates_about_the_hinge_axis(scene, angle):
    model, data, ids = scene
    closed = _set(model, data, ids).handle_pose
    hinge = model.joint("door_hinge").id
    axis_point = data.xanchor[hinge].copy()
    assert data.xaxis[hinge] == pytest.approx([0.0, 0.0, 1.0])
    opened = _set(model, data, ids, door=angle).handle_pose
    rot = _rz(angle)
    assert opened[:3, 3] == pytest.approx(axis_point + rot @ (closed[:3, 3] - axis_point), abs=1e-9)
    assert opened[:3, :3] == pytest.approx(rot @ closed[:3, :3], abs=1e-9)
    # Positive angles open away from the robot.
    assert opened[0, 3] > closed[0, 3]


def test_turning_the_lever_moves_the_grip_down(scene):
    model, data, ids = scene
    closed = _set(model, data, ids).handle_pose
    turned = _set(model, data, ids, lever=0.5).handle_pose
    lever_arm = 0.065
    assert turned[2, 3] == pytest.approx(closed[2, 3] - lever_arm * np.sin(0.5), abs=1e-6)
    assert turned[:3, 0] == pytest.approx([0.0, np.cos(0.5), -np.sin(0.5)], abs=1e-9)
    assert turned[:3, 2] == pytest.approx(closed[:3, 2], abs=1e-9)  # the normal is the axis


def _scene_with_probe(probe_z_offset):
    """The door scene plus a static box above the lever grip, named like a robot link."""
    spec = door_scene_spec(CONFIG)
    probe = spec.worldbody.add_body(name="astribot_probe")
    half = 0.02
    grip_top = CONFIG.handle_height + 0.0105
    probe.add_geom(
        name="astribot_probe_box",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[half, half, half],
        pos=[CONFIG.wall_x - 0.06, -0.35, grip_top + half + probe_z_offset],
    )
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def test_contacts_with_finds_a_box_touching_the_lever():
    model, data = _scene_with_probe(-0.002)  # 2 mm into the grip
    found = contacts_with(model, data, "astribot_", "door_")
    assert found, "no contact found"
    assert {c.geom1 for c in found} == {"astribot_probe_box"}
    assert {c.geom2 for c in found} == {"door_lever_grip"}
    # A line contact: the solver may load one of its points only.
    assert all(c.normal_force >= 0.0 for c in found)
    assert sum(c.normal_force for c in found) > 1.0
    assert found[0].pos[2] == pytest.approx(CONFIG.handle_height + 0.0105, abs=3e-3)
    # The order of the arguments orients the pairs; id sets work like prefixes.
    swapped = contacts_with(model, data, "door_", "astribot_")
    assert [(c.geom1, c.geom2) for c in swapped] == [(c.geom2, c.geom1) for c in found]
    by_ids = contacts_with(model, data, geoms_with_prefix(model, "astribot_"), [model.geom("door_lever_grip").id])
    assert [c.normal_force for c in by_ids] == pytest.approx([c.normal_force for c in found])
    assert contacts_with(model, data, "astribot_", "floor") == []


def test_contacts_with_ignores_a_box_clear_of_the_lever():
    model, data = _scene_with_probe(+0.01)
    assert contacts_with(model, data, "astribot_", "door_") == []


def test_door_prefix_covers_static_door_geoms():
    model = door_scene_spec(CONFIG).compile()
    door = geoms_with_prefix(model, "door_")
    names = {model.geom(g).name for g in door}
    assert {"door_keeper", "door_frame_latch_jamb", "door_lever_grip", "door_bolt_tip"} <= names
    assert "floor" not in names
