"""dele_wbc.controller.qp_kernels: the compiled pose errors match their definition."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from dele_wbc.controller.qp_kernels import site_pose_errors


def test_site_pose_errors_are_distance_and_rotation_angle():
    rng = np.random.default_rng(0)
    R = Rotation.random(4, random_state=1).as_matrix()
    xpos = rng.normal(size=(3, 3))
    xmat = np.stack([R[0], R[1], R[2]]).reshape(3, 9)
    targets = np.tile(np.eye(4), (2, 1, 1))
    targets[:, :3, 3] = rng.normal(size=(2, 3))
    targets[0, :3, :3] = R[3]
    sites = np.array([2, 0])
    dp, dr = site_pose_errors(xpos, xmat, sites, targets)
    for a, s in enumerate(sites):
        assert dp[a] == pytest.approx(np.linalg.norm(xpos[s] - targets[a, :3, 3]))
        expected = (Rotation.from_matrix(targets[a, :3, :3]).inv() * Rotation.from_matrix(R[s])).magnitude()
        assert dr[a] == pytest.approx(expected, abs=1e-7)
