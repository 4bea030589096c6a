"""Tests of dele.normalize: round trips, constant dimensions, gripper bits, serialisation."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from dele.errors import DatasetError
from dele.normalize import Normalizer, PolicyStats, decode_actions
from float_helpers import float_tol


def test_round_trip_numpy_and_torch():
    rng = np.random.default_rng(0)
    x = rng.normal(3.0, 2.5, size=(500, 6))
    norm = Normalizer.from_data(x)
    y = norm.normalize(x)
    assert np.allclose(y.mean(0), 0, atol=1e-12) and np.allclose(y.std(0), 1, atol=1e-12)
    assert np.allclose(norm.unnormalize(y), x, atol=1e-12)
    xt = torch.as_tensor(x, dtype=torch.float32)
    yt = norm.normalize(xt)
    assert isinstance(yt, torch.Tensor) and yt.dtype == torch.float32
    # mean and std rounded to float32, then a subtraction, a division, a product and a sum
    tol = float_tol(xt, norm.mean, terms=6, dtype=np.float32)
    assert torch.allclose(norm.unnormalize(yt), xt, atol=tol, rtol=0)


def test_constant_dimension_does_not_divide_by_zero():
    x = np.ones((100, 3))
    x[:, 1] = np.linspace(-1, 1, 100)
    x[:, 2] = 7.25
    norm = Normalizer.from_data(x)
    assert norm.std[0] == 0.0 and norm.scale[0] == 1.0
    with np.errstate(all="raise"):
        y = norm.normalize(x)
        back = norm.unnormalize(y)
    assert np.all(np.isfinite(y)) and np.all(y[:, [0, 2]] == 0.0)
    assert np.array_equal(back[:, [0, 2]], x[:, [0, 2]])


def test_identity_dims_and_mask():
    rng = np.random.default_rng(1)
    a = rng.normal(0, 0.01, size=(10, 4, 3))
    a[..., 2] = rng.integers(0, 2, size=(10, 4))
    mask = np.ones((10, 4), bool)
    mask[:, -1] = False
    a[:, -1, 0] = 1e6  # padded steps must not enter the statistics
    norm = Normalizer.from_data(a, mask, identity=(2,))
    assert norm.count == 30 and norm.max[0] < 1.0
    y = norm.normalize(a)
    assert np.array_equal(y[..., 2], a[..., 2])


def test_serialisation_and_errors():
    stats = PolicyStats(
        *(Normalizer.from_data(np.random.default_rng(i).normal(size=(20, d))) for i, d in enumerate((14, 5, 16)))
    )
    back = PolicyStats.from_dict(stats.to_dict())
    for name in ("actions", "state", "vision"):
        for field in ("mean", "std", "min", "max", "scale"):
            assert np.array_equal(getattr(getattr(back, name), field), getattr(getattr(stats, name), field))
    with pytest.raises(DatasetError, match="no valid samples"):
        Normalizer.from_data(np.zeros((3, 2)), np.zeros(3, bool))
    with pytest.raises(DatasetError, match="non-finite"):
        Normalizer.from_data(np.array([[np.nan, 1.0]]))
    with pytest.raises(DatasetError, match="dimensions"):
        stats.state.normalize(np.zeros((2, 4)))
    with pytest.raises(DatasetError, match="keys"):
        PolicyStats.from_dict({"actions": {}})


def test_decode_thresholds_gripper_and_clamps():
    x = np.random.default_rng(2).normal(0, 0.01, size=(50, 14))
    x[:, [6, 13]] = np.random.default_rng(3).integers(0, 2, size=(50, 2))
    norm = Normalizer.from_data(x, identity=(6, 13))
    y = np.zeros((5, 14))
    y[:, 0] = 100.0  # far outside the data: clamped to its max
    y[:, 6] = [0.49, 0.5, 0.51, -3.0, 2.0]
    out = decode_actions(torch.as_tensor(y), norm, (6, 13), threshold=0.5)
    assert np.array_equal(out[:, 6], [0.0, 1.0, 1.0, 0.0, 1.0]) and np.all(out[:, 13] == 0.0)
    assert np.allclose(out[:, 0], norm.max[0])
    assert np.allclose(decode_actions(y, norm, (6, 13), clamp=False)[:, 0], 100.0 * norm.std[0] + norm.mean[0])
