"""The committed MJCF and URDF are exactly what the TOML source exports."""

from __future__ import annotations

import numpy as np

from dele_wbc.robot.export import rpy_to_matrix, rpy_to_quat, to_collision_pairs_json, to_mjcf, to_urdf


def test_committed_files_match_a_fresh_export(robot):
    assert robot.mjcf_path.read_text() == to_mjcf(robot.description), (
        "astribot_s1.xml is stale: run `python -m dele_wbc.robot.export astribot_s1`"
    )
    assert robot.urdf_path.read_text() == to_urdf(robot.description), (
        "astribot_s1.urdf is stale: run `python -m dele_wbc.robot.export astribot_s1`"
    )
    pairs = robot.urdf_path.parent / "collisions.json"
    assert pairs.read_text() == to_collision_pairs_json(robot.description), "collisions.json is stale"


def test_rpy_quaternion_matches_matrix():
    import mujoco

    rng = np.random.default_rng(0)
    for rpy in rng.uniform(-np.pi, np.pi, size=(50, 3)):
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, rpy_to_quat(rpy))
        assert np.allclose(R.reshape(3, 3), rpy_to_matrix(rpy), atol=1e-12)


def test_capsules_become_cylinder_and_spheres_in_urdf(robot):
    text = to_urdf(robot.description)
    assert "<cylinder" in text and "<capsule" not in text
