"""Tests of the door seal: its moment profile, its typed errors, and that it holds a
closed refrigerator door against a pull below its breakaway force and lets go above."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from dele_wbc.errors import ConfigError
from dele_wbc.tasks.articulated.seal import ENGAGED_ANGLE, SealParams, breakaway_force, seal_engaged
from dele_wbc.tasks.pepsi import PepsiConfig, fridge_scene_spec
from dele_wbc.tasks.pepsi.scene import handle_radius, seal_params


def test_moment_profile_full_then_ramp_then_none():
    seal = SealParams(holding_moment=12.0)  # full to 1 degree, none beyond 2
    assert seal.stiffness == pytest.approx(12.0 / math.radians(1.0))
    assert seal.moment(0.0) == 12.0
    assert seal.moment(math.radians(1.0)) == pytest.approx(12.0)
    assert seal.moment(math.radians(1.5)) == pytest.approx(6.0)
    assert seal.moment(math.radians(2.0)) == pytest.approx(0.0)
    assert seal.moment(math.radians(30.0)) == 0.0


def test_breakaway_force_is_moment_plus_friction_over_radius():
    assert breakaway_force(SealParams(11.0), 0.49, 0.5) == pytest.approx(11.5 / 0.49)
    with pytest.raises(ConfigError, match="radius"):
        breakaway_force(SealParams(11.0), 0.0)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"holding_moment": 0.0}, "holding_moment"),
        ({"holding_moment": float("nan")}, "holding_moment"),
        ({"holding_moment": 5.0, "full_angle": 0.05, "reach_angle": 0.04}, "angles"),
    ],
)
def test_bad_parameters_raise_config_error(kwargs, field):
    with pytest.raises(ConfigError, match=field):
        SealParams(**kwargs)


def test_engaged_within_half_a_degree():
    assert seal_engaged(0.0) and seal_engaged(math.radians(0.4))
    assert not seal_engaged(ENGAGED_ANGLE) and not seal_engaged(math.radians(3.0))


def _pull_at_handle(config: PepsiConfig, force: float, seconds: float) -> tuple[float, float]:
    """Pull the closed door's bar with ``force`` [N] perpendicular to the door, outwards;
    return (largest, final) door angle [rad]."""
    model = fridge_scene_spec(config).compile()
    data = mujoco.MjData(model)
    door = model.body("pepsi_door").id
    site = model.site("pepsi_handle_site").id
    q = model.joint("pepsi_door_hinge").qposadr[0]
    peak = 0.0
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_forward(model, data)
        angle = data.qpos[q]
        pull = force * np.array([-math.cos(angle), -math.sin(angle), 0.0])
        data.qfrc_applied[:] = 0.0
        mujoco.mj_applyFT(model, data, pull, np.zeros(3), data.site_xpos[site], door, data.qfrc_applied)
        mujoco.mj_step(model, data)
        peak = max(peak, float(data.qpos[q]))
    return peak, float(data.qpos[q])


def test_seal_holds_below_its_threshold_and_opens_above():
    config = PepsiConfig(seal_moment=11.0, hinge_frictionloss=0.5)
    threshold = breakaway_force(seal_params(config), handle_radius(config), config.hinge_frictionloss)
    assert 20.0 < threshold < 26.0  # (11 + 0.5) N m at 0.49 m: 23.5 N
    peak, final = _pull_at_handle(config, 0.85 * threshold, 2.0)  # 20 N for 2 s
    assert peak < ENGAGED_ANGLE and seal_engaged(final)
    peak, final = _pull_at_handle(config, 1.15 * threshold, 1.0)  # 27 N for 1 s
    assert final > math.radians(20.0)
