"""The push-to-close, pull-to-open catch: geometry, the release pull, engagement on a push shut."""

import math

import mujoco
import numpy as np
import pytest

from dele_wbc.errors import ConfigError
from dele_wbc.tasks.articulated.catch import (
    CatchParams,
    add_catch,
    catch_engaged,
    plunger_vertices,
    release_force,
)

RADIUS = 0.35  # hinge to strike [m]
PARAMS = CatchParams(stiffness=1100.0, close_bevel=math.radians(35.0), open_bevel=math.radians(55.0))


def _leaf_scene(params=PARAMS, frictionloss=0.1):
    """A 1.2 kg leaf on a vertical hinge (positive opens towards -x) with the catch at RADIUS."""
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.option.timestep = 0.002
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    frame = spec.worldbody.add_body(name="frame")
    frame.add_geom(name="frame_box", type=mujoco.mjtGeom.mjGEOM_BOX, pos=[0.2, 0, 0], size=[0.1, 0.1, 0.1])
    leaf_pos = np.array([0.0, RADIUS, 0.0])
    leaf = frame.add_body(name="leaf", pos=leaf_pos.tolist())
    leaf.add_joint(
        name="hinge",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[0, 0, -1],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        range=[0.0, 2.0],
        damping=[0.1, 0, 0],
        frictionloss=frictionloss,
        armature=0.01,
    )
    leaf.add_geom(
        name="leaf_panel",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[-0.02, -RADIUS / 2, 0.0],
        size=[0.02, RADIUS / 2, 0.1],
        mass=1.2,
        contype=0,
        conaffinity=0,
    )
    rot = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])  # plunger pushed back upwards
    add_catch(spec, frame, leaf, "c", [0.012 - params.gap - params.half_width - 0.006, 0.0, 0.0], rot, leaf_pos, params)
    model = spec.compile()
    return model, mujoco.MjData(model)


def _run(model, data, seconds, force_at_edge):
    """Step with ``force_at_edge(t)`` [N] applied at the leaf's free edge along its opening direction."""
    leaf = model.body("leaf").id
    hinge = model.joint("hinge").qposadr[0]
    plunger = model.joint("c_plunger").qposadr[0]
    angles, plungers = [], []
    t0 = data.time
    while data.time - t0 < seconds:
        data.qfrc_applied[:] = 0.0
        R = data.xmat[leaf].reshape(3, 3)
        edge = data.xpos[leaf] + R @ np.array([-0.02, -RADIUS, 0.0])
        mujoco.mj_applyFT(
            model, data, -R[:, 0] * force_at_edge(data.time - t0), np.zeros(3), edge, leaf, data.qfrc_applied
        )
        mujoco.mj_step(model, data)
        angles.append(data.qpos[hinge])
        plungers.append(data.qpos[plunger])
    return np.array(angles), np.array(plungers)


def test_plunger_section_has_both_bevels_and_a_tip():
    v = plunger_vertices(PARAMS)
    tip = v[(v[:, 1] == 0.0) & (v[:, 2] > 0)]
    assert tip[:, 0].max() - tip[:, 0].min() == pytest.approx(PARAMS.tip_width)
    assert PARAMS.tip_width > 0.0005
    # closing flank at 35 degrees, opening flank at 55 degrees from x
    d = PARAMS.bevel_depth
    assert PARAMS.half_width - tip[:, 0].max() == pytest.approx(d / math.tan(math.radians(55.0)))
    assert tip[:, 0].min() + PARAMS.half_width == pytest.approx(d / math.tan(math.radians(35.0)))


def test_release_force_formula():
    # S = 1100 * 7 mm = 7.7 N; (tan 55 + 0.15) / (1 - 0.15 tan 55) = 2.01
    assert release_force(PARAMS) == pytest.approx(
        7.7 * (math.tan(math.radians(55)) + 0.15) / (1 - 0.15 * math.tan(math.radians(55)))
    )
    assert 15.0 < release_force(PARAMS) < 16.0
    assert release_force(PARAMS, friction=0.9) == math.inf


def test_bad_params_raise():
    with pytest.raises(ConfigError, match="stiffness"):
        CatchParams(stiffness=-1.0)
    with pytest.raises(ConfigError, match="travel"):
        CatchParams(travel=0.003)
    with pytest.raises(ConfigError, match="open_bevel"):
        CatchParams(open_bevel=math.radians(85.0))
    with pytest.raises(ConfigError, match="tip"):
        CatchParams(half_width=0.003)


def test_engagement_predicate():
    assert catch_engaged(0.0, 0.0, PARAMS)
    assert not catch_engaged(0.0, PARAMS.release_travel + 1e-4, PARAMS)
    assert not catch_engaged(PARAMS.engagement, 0.001, PARAMS)  # the strike under a pushed-back plunger


def test_closed_catch_holds_a_small_pull():
    model, data = _leaf_scene()
    angles, plungers = _run(model, data, 1.5, lambda t: 5.0)  # 5 N at the edge for 1.5 s
    assert angles.max() * RADIUS < PARAMS.release_travel  # the strike never cleared the plunger
    assert angles.max() < 0.011
    assert catch_engaged(plungers[-1], angles[-1] * RADIUS, PARAMS)


def test_catch_releases_under_a_pull_above_its_threshold():
    model, data = _leaf_scene()
    angles, _ = _run(model, data, 4.0, lambda t: 10.0 * t)  # ramp 10 N/s
    opened = np.argmax(angles > PARAMS.release_travel / RADIUS)
    assert angles.max() > 0.05
    pull_at_release = 10.0 * opened * 0.002
    # the strike's release force, plus the hinge friction (0.1 N m at 0.35 m)
    assert pull_at_release == pytest.approx(release_force(PARAMS) + 0.1 / RADIUS, abs=2.0)


def test_catch_engages_on_a_push_shut():
    model, data = _leaf_scene()
    hinge = model.joint("hinge").qposadr[0]
    data.qpos[hinge] = 0.2
    mujoco.mj_forward(model, data)
    angles, plungers = _run(model, data, 2.0, lambda t: -3.0)  # a 3 N push towards closed
    assert plungers.max() > PARAMS.engagement * 0.9  # the strike drove the plunger back
    _, plungers = _run(model, data, 0.5, lambda t: 0.0)  # let go
    assert abs(data.qpos[hinge]) < 1e-3
    assert plungers[-1] < 0.0005
    assert catch_engaged(plungers[-1], data.qpos[hinge] * RADIUS, PARAMS)
    # and it now holds a 5 N pull
    angles, _ = _run(model, data, 1.0, lambda t: 5.0)
    assert angles.max() * RADIUS < PARAMS.release_travel
