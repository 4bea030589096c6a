"""Tests of dele_wbc.actions.euler: the Euler convention (extrinsic x-y-z), its inverse and gimbal lock."""

from __future__ import annotations

import math

import numpy as np
import pytest
from actions_helpers import assert_pose_close, rx, ry, rz
from scipy.spatial.transform import Rotation

from dele_wbc.actions import (
    euler_to_matrix,
    matrix_to_euler,
)
from dele_wbc.errors import ActionError


def test_roll_maps_y_to_z():
    assert_pose_close(euler_to_matrix([math.pi / 2, 0, 0]) @ [0, 1, 0], [0, 0, 1])


def test_pitch_maps_z_to_x():
    assert_pose_close(euler_to_matrix([0, math.pi / 2, 0]) @ [0, 0, 1], [1, 0, 0])


def test_yaw_maps_x_to_y():
    assert_pose_close(euler_to_matrix([0, 0, math.pi / 2]) @ [1, 0, 0], [0, 1, 0])


def test_composition_order_is_rz_ry_rx():
    r, p, y = 0.3, -0.7, 1.1
    expected = rz(y) @ ry(p) @ rx(r)
    assert_pose_close(euler_to_matrix([r, p, y]), expected)
    assert not np.allclose(euler_to_matrix([r, p, y]), rx(r) @ ry(p) @ rz(y), atol=1e-3)
    # Non-commuting example by hand: roll first (y -> z), then yaw (z stays z).
    assert_pose_close(euler_to_matrix([math.pi / 2, 0, math.pi / 2]) @ [0, 1, 0], [0, 0, 1])
    # scipy's lowercase 'xyz' is the same extrinsic convention.
    assert_pose_close(euler_to_matrix([r, p, y]), Rotation.from_euler("xyz", [r, p, y]).as_matrix())


def test_matrix_to_euler_inverts_and_vectorises():
    rng = np.random.default_rng(0)
    rpy = np.stack(
        [
            rng.uniform(-3.1, 3.1, (5, 7)),
            rng.uniform(-1.5, 1.5, (5, 7)),
            rng.uniform(-3.1, 3.1, (5, 7)),
        ],
        axis=-1,
    )
    R = euler_to_matrix(rpy)
    assert R.shape == (5, 7, 3, 3)
    np.testing.assert_allclose(matrix_to_euler(R), rpy, atol=1e-12)
    assert_pose_close(matrix_to_euler(rx(0.4)), [0.4, 0, 0])
    assert_pose_close(matrix_to_euler(ry(-0.4)), [0, -0.4, 0])
    assert_pose_close(matrix_to_euler(rz(2.0)), [0, 0, 2.0])


@pytest.mark.parametrize("pitch", [math.pi / 2, -math.pi / 2])
def test_matrix_to_euler_at_gimbal_lock(pitch):
    R = euler_to_matrix([0.3, pitch, -0.2])
    rpy = matrix_to_euler(R)
    assert rpy[0] == 0.0
    np.testing.assert_allclose(rpy[1], pitch, atol=1e-12)
    np.testing.assert_allclose(euler_to_matrix(rpy), R, atol=1e-12)


def test_euler_shape_errors():
    with pytest.raises(ActionError):
        euler_to_matrix([1.0, 2.0])
    with pytest.raises(ActionError):
        matrix_to_euler(np.eye(4))
