"""dele_wbc.tasks.lighting: the room light aims from its source at its target."""

import mujoco
import numpy as np
import pytest

from dele_wbc.tasks.lighting import add_room_light


def test_the_light_points_from_source_to_target():
    spec = mujoco.MjSpec()
    add_room_light(spec, "room", [-2.0, 0.0, 2.6], [0.0, 0.0, 1.0], 0.7, ambient=0.2)
    model = spec.compile()
    light = model.light("room")
    aim = np.array([2.0, 0.0, -1.6]) / np.linalg.norm([2.0, 0.0, -1.6])
    assert light.pos == pytest.approx([-2.0, 0.0, 2.6]) and light.dir == pytest.approx(aim)
    assert light.diffuse == pytest.approx([0.7] * 3) and light.ambient == pytest.approx([0.2] * 3)
    assert bool(light.castshadow) and light.cutoff.item() == pytest.approx(60.0)
