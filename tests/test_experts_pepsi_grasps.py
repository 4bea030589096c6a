"""The Pepsi expert's pure grasp poses: rigid, horizontal closing, on the part they name."""

from __future__ import annotations

import math

import numpy as np

from dele_wbc.experts.pepsi import backed, bar_pose, can_pose, door_point, edge_waypoint, grasp_pose, rail_pose, rot_z
from dele_wbc.tasks.pepsi import PepsiConfig
from dele_wbc.tasks.pepsi.scene import hinge_axis_point


def _rigid(T: np.ndarray) -> None:
    np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
    assert np.linalg.det(T[:3, :3]) > 0.0
    np.testing.assert_allclose(T[3], [0, 0, 0, 1])


def test_rot_z_turns_x_to_its_angle():
    np.testing.assert_allclose(rot_z(math.pi / 2) @ [1.0, 0.0, 0.0], [0, 1, 0], atol=1e-12)


def test_flip_rolls_the_hand_half_a_turn_about_the_same_approach():
    T, F = grasp_pose(np.zeros(3), 0.4), grasp_pose(np.zeros(3), 0.4, flip=True)
    _rigid(F)
    np.testing.assert_allclose(F[:3, 1], T[:3, 1], atol=1e-12)
    np.testing.assert_allclose(F[:3, 0], -T[:3, 0], atol=1e-12)


def test_backed_moves_against_the_approach():
    T = grasp_pose(np.array([1.0, 0.0, 1.0]), 0.0)
    np.testing.assert_allclose(backed(T, 0.1)[:3, 3], [0.9, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(backed(T, 0.1)[:3, :3], T[:3, :3])


def test_door_points_turn_about_the_hinge_axis():
    fridge = PepsiConfig()
    local = (0.0, fridge.door_width, fridge.handle_height)
    hinge = hinge_axis_point(fridge)
    for angle in (0.0, 0.6):
        p = door_point(fridge, local, angle)
        assert math.isclose(np.linalg.norm((p - hinge)[:2]), fridge.door_width, rel_tol=1e-12)


def test_bar_and_rail_headings_follow_the_door():
    fridge = PepsiConfig()
    angle = math.radians(30.0)
    bar, rail = bar_pose(fridge, angle, flip=True), rail_pose(fridge, angle)
    for T in (bar, rail):
        _rigid(T)
        assert abs(T[2, 0]) < 1e-12  # horizontal closing
    np.testing.assert_allclose(-bar[:3, 1], [math.cos(angle), math.sin(angle), 0.0], atol=1e-12)
    np.testing.assert_allclose(-rail[:3, 1], [math.sin(angle), -math.cos(angle), 0.0], atol=1e-12)


def test_edge_waypoints_lie_beyond_the_free_edge_on_either_face():
    fridge = PepsiConfig()
    out = edge_waypoint(fridge, 0.0, "out", 0.0, 0.08, 0.06)[:3, 3]
    inner = edge_waypoint(fridge, 0.0, "in", 0.0, 0.08, 0.10)[:3, 3]
    hinge = hinge_axis_point(fridge)
    assert out[1] - hinge[1] > fridge.door_width and inner[1] - hinge[1] > fridge.door_width
    assert out[0] < hinge[0] < inner[0]  # door closed: outer face towards -x


def test_can_pose_is_dz_above_the_centre():
    T = can_pose(np.array([0.8, 0.1, 1.0]), 0.044, -math.pi / 2)
    np.testing.assert_allclose(T[:3, 3], [0.8, 0.1, 1.044])
    np.testing.assert_allclose(-T[:3, 1], [0.0, -1.0, 0.0], atol=1e-12)
