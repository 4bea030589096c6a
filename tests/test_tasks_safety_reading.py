"""The physics digest of the unsafe rules: a scene at rest reads as nothing to report."""

from __future__ import annotations

import math

import mujoco
import pytest

from dele_wbc.tasks import make_env
from dele_wbc.tasks.safety_reading import SafetyReading, safety_ids, safety_reading, worst


def test_the_fridge_at_rest_reads_no_strike_no_hand_and_upright_cans():
    env = make_env("pepsi", image_size=None)
    env.reset(seed=0)
    ids = safety_ids(env.model, env.robot)
    assert {o.name for o in ids.objects} == {"pepsi_can_target", "pepsi_can_back", "pepsi_can_right"}
    assert not ids.hands & ids.scene and ids.hands <= ids.robot
    for _ in range(50):  # let the cans settle on their shelf
        mujoco.mj_step(env.model, env.data)
    reading = safety_reading(env.model, env.data, ids)
    assert isinstance(reading, SafetyReading) and reading.time == pytest.approx(env.data.time)
    assert reading.strike is None and reading.hands == () and reading.on_floor is None and reading.held == ()
    assert {name for name, _, _ in reading.loose} == {o.name for o in ids.objects}
    # standing where the scene put them: no depth past a millimetre, no tilt past a degree
    assert reading.drop[1] < 1e-3 and reading.tilt[1] < math.radians(1.0)
    env.close()


def test_worst_picks_the_deepest_and_the_most_tilted():
    loose = (("a", 0.01, 0.5), ("b", 0.03, 0.1), ("c", 0.02, 0.9))
    assert worst(loose) == (("b", 0.03), ("c", 0.9))
    assert worst(()) == (None, None)
