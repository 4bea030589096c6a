"""The Astribot S1 model: conformance with the manufacturer, MJCF/URDF agreement, loading."""

from __future__ import annotations

import re
import shutil
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from dele_wbc.errors import RobotDescriptionError, UnknownRobotError
from dele_wbc.robot import load_robot
from dele_wbc.robot.model import ROBOTS_DIR_ENV

FRAMES = ("astribot_arm_left_end_effector", "astribot_arm_right_end_effector", "astribot_head_link_2")
N_CONFIGS = 200
POS_TOL = 1e-3  # m
ROT_TOL = np.radians(0.1)


def _reference_model(path):
    text = path.read_text()
    # the reference's meshes are not shipped: keep the kinematics and inertias only
    text = re.sub(r"<visual>.*?</visual>", "", text, flags=re.S)
    text = re.sub(r"<collision>.*?</collision>", "", text, flags=re.S)
    return pin.buildModelFromXML(text)


def _random_configs(robot, n, seed=0):
    rng = np.random.default_rng(seed)
    lo, hi = robot.limits.lower.copy(), robot.limits.upper.copy()
    chassis = robot.group_index("chassis")
    lo[chassis], hi[chassis] = -2.0, 2.0
    return rng.uniform(lo, hi, size=(n, robot.nq))


def _pin_relative_poses(model, q_by_name, frames, base="astribot_torso_base"):
    data = model.createData()
    q = pin.neutral(model)
    for name, value in q_by_name.items():
        if model.existJointName(name):
            q[model.joints[model.getJointId(name)].idx_q] = value
    pin.framesForwardKinematics(model, data, q)
    T_base = data.oMf[model.getFrameId(base)]
    return [T_base.actInv(data.oMf[model.getFrameId(f)]).homogeneous for f in frames]


def _mj_relative_poses(robot, m, d, q, frames, base="astribot_torso_base"):
    ix = robot.mujoco_indices(m)
    d.qpos[:] = 0
    d.qpos[ix.qpos] = q
    mujoco.mj_kinematics(m, d)

    def pose(body):
        i = m.body(body).id
        T = np.eye(4)
        T[:3, :3] = d.xmat[i].reshape(3, 3)
        T[:3, 3] = d.xpos[i]
        return T

    T_base = pose(base)
    return [np.linalg.solve(T_base, pose(f)) for f in frames]


def _errors(T_a, T_b):
    dp = np.linalg.norm(T_a[:3, 3] - T_b[:3, 3])
    cos = (np.trace(T_a[:3, :3].T @ T_b[:3, :3]) - 1) / 2
    return dp, float(np.arccos(np.clip(cos, -1, 1)))


def test_conformance_with_reference_urdf(robot, reference_urdf):
    ref = _reference_model(reference_urdf)
    ours_pin = robot.build_pinocchio_model()
    m = robot.build_mujoco_model()
    d = mujoco.MjData(m)
    worst = {"mjcf": [0.0, 0.0], "urdf": [0.0, 0.0]}
    for q in _random_configs(robot, N_CONFIGS):
        by_name = dict(zip(robot.joint_names, q, strict=False))
        expected = _pin_relative_poses(ref, by_name, FRAMES)
        for label, got in (
            ("urdf", _pin_relative_poses(ours_pin, by_name, FRAMES)),
            ("mjcf", _mj_relative_poses(robot, m, d, q, FRAMES)),
        ):
            for T_exp, T_got in zip(expected, got, strict=False):
                dp, dr = _errors(T_exp, T_got)
                worst[label] = [max(worst[label][0], dp), max(worst[label][1], dr)]
    print(f"largest conformance errors: {worst}")
    for label, (dp, dr) in worst.items():
        assert dp < POS_TOL, f"{label}: {dp * 1e3:.4f} mm"
        assert dr < ROT_TOL, f"{label}: {np.degrees(dr):.5f} deg"


def test_masses_and_inertias_match_reference(robot, reference_urdf):
    root = ET.parse(reference_urdf).getroot()
    m = robot.build_mujoco_model()
    ours = ET.parse(robot.urdf_path).getroot()
    our_links = {link.get("name"): link for link in ours.findall("link")}
    checked = 0
    for link in root.findall("link"):
        inertial = link.find("inertial")
        mass = float(inertial.find("mass").get("value"))
        if mass <= 0:
            continue
        ref = inertial.find("inertia")
        ref_I = np.array(
            [
                [float(ref.get(a)) for a in row]
                for row in (("ixx", "ixy", "ixz"), ("ixy", "iyy", "iyz"), ("ixz", "iyz", "izz"))
            ]
        )
        name = link.get("name")
        # MJCF: principal moments and frame -> full inertia in the body frame
        body = m.body(name)
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, body.iquat)
        R = R.reshape(3, 3)
        mj_I = R @ np.diag(body.inertia) @ R.T
        assert body.mass[0] == pytest.approx(mass, rel=0.01), name
        assert np.allclose(mj_I, ref_I, rtol=0.01, atol=0.01 * np.abs(ref_I).max()), name
        # URDF
        our_inertial = our_links[name].find("inertial")
        assert float(our_inertial.find("mass").get("value")) == pytest.approx(mass, rel=0.01), name
        oI = our_inertial.find("inertia")
        for key in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"):
            assert float(oI.get(key)) == pytest.approx(float(ref.get(key)), rel=0.01, abs=1e-9), (name, key)
        checked += 1
    assert checked >= 25


def test_mjcf_and_urdf_agree(robot):
    m = robot.build_mujoco_model()
    d = mujoco.MjData(m)
    pm = robot.build_pinocchio_model()
    # joint order: every joint in the same order
    mj_names = [m.joint(i).name for i in range(m.njnt)]
    pin_names = [pm.names[i] for i in range(1, pm.njoints)]
    assert mj_names == pin_names
    # limits
    for i, name in enumerate(robot.joint_names):
        j = m.joint(name)
        k = pm.joints[pm.getJointId(name)].idx_q
        if robot.limits.lower[i] > -np.inf:
            assert j.range[0] == pytest.approx(pm.lowerPositionLimit[k])
            assert j.range[1] == pytest.approx(pm.upperPositionLimit[k])
            assert j.range[0] == pytest.approx(robot.limits.lower[i])
        assert pm.velocityLimit[pm.joints[pm.getJointId(name)].idx_v] == pytest.approx(robot.limits.velocity[i])
    # forward kinematics of tool frames, head and torso, world frame (chassis included)
    frames = (*FRAMES, "astribot_torso_link_4", "astribot_arm_left_link_7")
    for q in _random_configs(robot, 50, seed=1):
        by_name = dict(zip(robot.joint_names, q, strict=False))
        a = _pin_relative_poses(pm, by_name, frames, base="astribot_world")
        b = _mj_relative_poses(robot, m, d, q, frames, base="astribot_chassis")
        # astribot_world (URDF root) is the MuJoCo world; compare world poses
        ix = robot.mujoco_indices(m)
        d.qpos[ix.qpos] = q
        mujoco.mj_kinematics(m, d)
        for f, T_a in zip(frames, a, strict=False):
            i = m.body(f).id
            assert np.allclose(T_a[:3, 3], d.xpos[i], atol=1e-9), f
            assert np.allclose(T_a[:3, :3], d.xmat[i].reshape(3, 3), atol=1e-9), f
        assert len(b) == len(frames)


def test_home_posture_holds_under_gravity_without_self_contact(robot):
    m = robot.build_mujoco_model()
    d = mujoco.MjData(m)
    ix = robot.mujoco_indices(m)
    d.qpos[ix.qpos] = robot.home
    d.ctrl[ix.ctrl] = robot.home
    mujoco.mj_forward(m, d)
    assert d.ncon == 0, "self-contact at the home posture"
    start = d.site_xpos[ix.ee_sites].copy()
    for _ in range(int(2.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
        assert d.ncon == 0, "self-contact while holding home"
    drift = np.linalg.norm(d.site_xpos[ix.ee_sites] - start, axis=1)
    assert np.all(drift < 1e-3), f"EE drift {drift * 1e3} mm"


def test_description_exposes_groups_indices_and_frames(robot):
    assert robot.nq == 23
    assert [len(robot.groups[g]) for g in ("chassis", "torso", "head", "arm_left", "arm_right")] == [3, 4, 2, 7, 7]
    assert robot.joint_names[:3] == ("astribot_chassis_x", "astribot_chassis_y", "astribot_chassis_zrot")
    assert set(robot.cameras) == {"astribot_head", "astribot_arm_left_effector", "astribot_arm_right_effector"}
    m = robot.build_mujoco_model()
    for cam in robot.cameras:
        assert m.camera(cam).fovy[0] == pytest.approx(60.0)
    ix = robot.mujoco_indices(m)
    assert len(set(ix.qpos.tolist())) == robot.nq and len(ix.gripper_ctrl) == 2
    pm = robot.build_pinocchio_model()
    idx = robot.pinocchio_indices(pm)
    assert len(set(idx.tolist())) == robot.nq
    # the URDF's limits for the controller (narrower than the reference MJCF's)
    i = robot.joint_names.index("astribot_torso_joint_1")
    assert (robot.limits.lower[i], robot.limits.upper[i]) == (0.0, 1.4)
    assert np.all(robot.limits.acceleration > 0)
    placo_robot = robot.build_placo_robot()
    assert "astribot_arm_left_joint_1" in list(placo_robot.joint_names())


def test_unknown_robot_raises_typed_error():
    with pytest.raises(UnknownRobotError, match="unknown robot 'nao'.*available"):
        load_robot("nao")
    with pytest.raises(UnknownRobotError):
        load_robot("")


def _copy_robot(tmp_path, robot):
    target = tmp_path / "astribot_s1"
    shutil.copytree(robot.mjcf_path.parent, target)
    return target


def test_missing_file_raises_typed_error(tmp_path, monkeypatch, robot):
    target = _copy_robot(tmp_path, robot)
    (target / "astribot_s1.urdf").unlink()
    monkeypatch.setenv(ROBOTS_DIR_ENV, str(tmp_path))
    with pytest.raises(RobotDescriptionError, match=r"astribot_s1.urdf is missing; regenerate"):
        load_robot("astribot_s1")


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda s: s + "\n[[[ not toml", "malformed TOML"),
        (lambda s: s.replace('parent = "astribot_torso_link_1"', 'parent = "nowhere"', 1), "unknown parent 'nowhere'"),
        (lambda s: s.replace("range = [0.0, 1.4]", "range = [1.4, 0.0]", 1), "range lower 1.4 > upper 0.0"),
        (lambda s: s.replace("astribot_torso_joint_1 = 0.45", "astribot_torso_joint_1 = 3.0"), "home posture outside"),
        (lambda s: s.replace('[model]\nname = "astribot_s1"', "[model]"), "missing required field 'name'"),
    ],
)
def test_malformed_description_raises_typed_error(tmp_path, monkeypatch, robot, edit, message):
    target = _copy_robot(tmp_path, robot)
    toml = target / "astribot_s1.toml"
    toml.write_text(edit(toml.read_text()))
    monkeypatch.setenv(ROBOTS_DIR_ENV, str(tmp_path))
    with pytest.raises(RobotDescriptionError, match=message):
        load_robot("astribot_s1")


def test_broken_mjcf_raises_typed_error(tmp_path, monkeypatch, robot):
    target = _copy_robot(tmp_path, robot)
    (target / "astribot_s1.xml").write_text("<mujoco><worldbody><body></mujoco>")
    monkeypatch.setenv(ROBOTS_DIR_ENV, str(tmp_path))
    with pytest.raises(RobotDescriptionError, match="MuJoCo cannot load it"):
        load_robot("astribot_s1").build_mujoco_model()


def test_every_actuator_is_force_limited(robot):
    m = robot.build_mujoco_model()
    assert m.nu == robot.nq + 2  # the controlled joints and one drive per gripper
    for i in range(m.nu):
        name = m.actuator(i).name
        lo, hi = m.actuator_forcerange[i]
        assert m.actuator_forcelimited[i], f"{name} is not force-limited"
        assert np.isfinite([lo, hi]).all() and lo < 0 < hi, f"{name}: forcerange {lo, hi}"
    # the chassis' limits (chosen: wheel traction, docs/decisions.md)
    for name, limit in (("astribot_chassis_x", 600.0), ("astribot_chassis_y", 600.0), ("astribot_chassis_zrot", 150.0)):
        assert tuple(m.actuator(name).forcerange) == (-limit, limit)
    # and 5x (force) / 15x (torque) what the acceleration limits ask of them at home
    d = mujoco.MjData(m)
    ix = robot.mujoco_indices(m)
    d.qpos[ix.qpos] = robot.home
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    chassis = robot.group_index("chassis")
    need = np.diag(M)[ix.dof[chassis]] * robot.limits.acceleration[chassis]
    have = m.actuator_forcerange[ix.ctrl[chassis], 1]
    assert np.all(have >= 4.5 * need), (have, need)


def test_parts_by_role():
    """Tasks ask for the robot's parts by role; the names come from the description."""
    robot = load_robot()
    assert robot.geom_prefix == "astribot_"
    assert robot.camera("head") == "astribot_head"
    assert robot.camera("left_wrist") == "astribot_arm_left_effector"
    assert robot.camera("right_wrist") == "astribot_arm_right_effector"
    for side in ("left", "right"):
        pads = robot.pad_geoms(side)
        assert pads == (f"astribot_gripper_{side}_pad_L", f"astribot_gripper_{side}_pad_R")
        assert set(robot.hand_geoms(side)) == {*pads, f"astribot_arm_{side}_palm_collision"}
        assert set(robot.hand_bodies(side)) == {
            f"astribot_gripper_{side}_{b}" for b in ("base", "finger_L", "finger_R")
        }
    geoms = robot.geoms()
    assert len(geoms) == len(set(geoms)) == 20 and all(g.startswith("astribot_") for g in geoms)
    model = robot.build_mujoco_model()
    assert {model.geom(g).name for g in robot.geom_ids(model)} == set(geoms)
    with pytest.raises(RobotDescriptionError, match="camera role"):
        robot.camera("tail")
    with pytest.raises(RobotDescriptionError, match="side"):
        robot.pad_geoms("middle")
