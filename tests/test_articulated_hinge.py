"""The shared hinge and closer: a leaf that closes from any angle, friction that holds it."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from dele_wbc.errors import ConfigError
from dele_wbc.tasks.articulated.hinge import CloserParams, HingeParams, add_closer, add_hinge


def leaf_model(closer: CloserParams | None, hinge: HingeParams | None = None):
    hinge = HingeParams() if hinge is None else hinge
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.option.timestep = 0.002
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    leaf = spec.worldbody.add_body(name="leaf")
    add_hinge(leaf, "hinge", hinge, degree=False)
    leaf.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, pos=[0.0, -0.4, 1.0], size=[0.02, 0.4, 1.0], mass=15.0)
    if closer is not None:
        add_closer(spec, "hinge", "closer", closer)
    model = spec.compile()
    return model, mujoco.MjData(model)


def test_closer_moment_and_closing_from_open():
    closer = CloserParams(torque=8.5, rate=-1.25)
    model, data = leaf_model(closer)
    data.qpos[0] = 1.5
    mujoco.mj_forward(model, data)
    assert data.actuator_force[0] == pytest.approx(-closer.moment(1.5)) == pytest.approx(-6.625)
    for _ in range(int(8.0 / 0.002)):
        mujoco.mj_step(model, data)
    assert data.qpos[0] < 0.01, "the closer shut the leaf within 8 s"


def test_friction_holds_a_leaf_without_a_closer_and_the_closer_only_closes():
    model, data = leaf_model(None, HingeParams(frictionloss=0.8))
    data.qpos[0] = 0.7
    for _ in range(1000):
        mujoco.mj_step(model, data)
    assert data.qpos[0] == pytest.approx(0.7, abs=1e-3)
    model, data = leaf_model(CloserParams(torque=2.0, rate=-5.0))  # would push open past 0.4 rad
    data.qpos[0] = 1.0
    mujoco.mj_forward(model, data)
    assert data.actuator_force[0] == 0.0


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: HingeParams(damping=-1.0), "damping"),
        (lambda: HingeParams(range=(1.0, 0.5)), "range"),
        (lambda: CloserParams(torque=0.0), "torque"),
        (lambda: CloserParams(torque=1.0, rate=np.nan), "rate"),
    ],
)
def test_bad_params(make, field):
    with pytest.raises(ConfigError, match=field):
        make()
