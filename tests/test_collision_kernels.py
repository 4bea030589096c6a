"""dele_wbc.controller.collision_kernels: the broadphase's point-to-solid bound."""

import mujoco
import numpy as np
import pytest

from dele_wbc.controller.collision_kernels import solid_distance

SHAPES = """
<mujoco><worldbody>
  <geom name="box" type="box" size="0.1 0.2 0.05" pos="0.1 0 0" euler="20 30 40"/>
  <geom name="capsule" type="capsule" size="0.04 0.15" pos="0 0.3 0.1" euler="50 0 10"/>
  <geom name="cylinder" type="cylinder" size="0.05 0.1" pos="-0.2 0 0" euler="0 70 0"/>
  <geom name="sphere" type="sphere" size="0.07" pos="0 -0.3 0"/>
  <geom name="ellipsoid" type="ellipsoid" size="0.05 0.08 0.12" pos="0.3 0.3 0.3"/>
  <body name="probe" mocap="true"><geom name="probe" type="sphere" size="1e-4"/></body>
</worldbody></mujoco>
"""


@pytest.mark.parametrize("shape", ["box", "capsule", "cylinder", "sphere", "ellipsoid"])
def test_solid_distance_is_a_lower_bound(shape):
    """The broadphase's point-to-solid bound never exceeds the true distance; it is the
    true distance for boxes, capsules and spheres."""
    model = mujoco.MjModel.from_xml_string(SHAPES)
    data = mujoco.MjData(model)
    g, probe = model.geom(shape).id, model.geom("probe").id
    kind, size, rbound = model.geom_type.astype(np.int64), model.geom_size.copy(), model.geom_rbound.copy()
    rng = np.random.default_rng(5)
    fromto = np.zeros(6)
    for _ in range(300):
        point = model.geom_pos[g] + rng.uniform(-0.4, 0.4, 3)
        data.mocap_pos[0] = point
        mujoco.mj_kinematics(model, data)
        true = mujoco.mj_geomDistance(model, data, g, probe, 10.0, fromto) + model.geom_size[probe, 0]
        bound = solid_distance(kind, size, rbound, data.geom_xpos, data.geom_xmat, g, *point)
        assert bound <= max(true, 0.0) + 1e-6  # a lower bound (inside: not positive)
        if true > 1e-3 and shape in ("box", "capsule", "sphere"):
            assert bound == pytest.approx(true, abs=1e-6)  # exact for these
