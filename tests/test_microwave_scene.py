"""The microwave scene: it compiles, the package rests on the counter, the door stays put, the catch holds."""

import math

import mujoco
import numpy as np
import pytest

from dele_wbc.tasks.microwave.config import MicrowaveConfig
from dele_wbc.tasks.microwave.scene import (
    CAVITY,
    DOOR_WIDTH,
    GRIP,
    HAND_CONTACTS,
    OBSTACLE_PREFIXES,
    PACKAGE_HALF,
    STATIC_PREFIXES,
    TURNTABLE_SPEED,
    TURNTABLE_TOP,
    microwave_scene_spec,
)
from dele_wbc.tasks.physics import FREE_OBJECT_SOLIMP, FREE_OBJECT_SOLREF, configure_physics


def _scene(**overrides):
    config = MicrowaveConfig(**overrides)
    model = microwave_scene_spec(config).compile()
    return config, model, mujoco.MjData(model)


def test_every_element_is_prefixed_and_the_static_ones_are_welded():
    """Every geom is ``microwave_*``; the counter, shell, panel and slab are welded to the
    world (the strike rule's static scene); the obstacles cover the door, the button, the
    turntable and the package too, and the hands may touch only the parts they work."""
    _, model, _ = _scene()
    moving = set()
    for g in range(model.ngeom):
        name = model.geom(g).name
        assert name == "floor" or name.startswith("microwave_"), name
        if name.startswith(STATIC_PREFIXES):
            assert model.body_weldid[model.geom_bodyid[g]] == 0, name
        elif name.startswith(OBSTACLE_PREFIXES):
            moving.add(model.body(model.geom_bodyid[g]).name)
    assert {"microwave_door", "microwave_button", "microwave_turntable", "microwave_package"} <= moving
    assert set(HAND_CONTACTS) <= set(OBSTACLE_PREFIXES)
    assert not any(p.startswith(("microwave_counter", "microwave_shell", "microwave_panel")) for p in HAND_CONTACTS)


def test_package_rests_stably_on_the_counter_for_5_s():
    config, model, data = _scene(package_yaw=0.2)
    body = model.body("microwave_package").id
    mujoco.mj_forward(model, data)
    start = data.xpos[body].copy()
    for _ in range(2500):  # 5 s
        mujoco.mj_step(model, data)
    moved = np.linalg.norm(data.xpos[body] - start)
    tilt = math.degrees(math.acos(np.clip(data.xmat[body].reshape(3, 3)[2, 2], -1.0, 1.0)))
    assert moved < 0.001  # it settles less than 1 mm
    assert tilt < 0.2
    assert data.xpos[body][2] == pytest.approx(config.counter_height + PACKAGE_HALF[2], abs=5e-4)
    assert np.linalg.norm(data.qvel[:6]) < 1e-3


def test_open_door_stays_where_it_is_let_go():
    _, model, data = _scene(hinge_frictionloss=0.05)
    hinge = model.joint("microwave_door_hinge")
    data.qpos[hinge.qposadr[0]] = 1.4
    for _ in range(1000):
        mujoco.mj_step(model, data)
    assert data.qpos[hinge.qposadr[0]] == pytest.approx(1.4, abs=1e-4)


def test_open_door_leaves_the_cavity_opening_clear():
    # at 80 degrees no part of the door lies in front of the cavity's opening (its
    # y span, less 10 % on the hinge side) within 0.3 m of the front face
    _, model, data = _scene()
    data.qpos[model.joint("microwave_door_hinge").qposadr[0]] = math.radians(80.0)
    mujoco.mj_forward(model, data)
    cab = data.xpos[model.body("microwave_cabinet").id]
    door = model.body("microwave_door").id
    signs = np.array([(a, b, c) for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)])
    y_clear = CAVITY[1][1] - 0.1 * (CAVITY[1][1] - CAVITY[1][0])
    for g in np.flatnonzero(model.geom_bodyid == door):
        corners = data.geom_xpos[g] + (signs * model.geom_size[g]) @ data.geom_xmat[g].reshape(3, 3).T - cab
        in_front = corners[:, 0] > -0.3
        assert np.all(corners[in_front, 1] > y_clear), model.geom(g).name
    assert DOOR_WIDTH > CAVITY[1][1] - CAVITY[1][0]  # the door covers the opening


def test_door_mass_is_the_configured_one():
    config, model, _ = _scene(door_mass=1.3)
    # the leaf's boxes (the catch's strike adds 10 g)
    assert model.body("microwave_door").mass[0] == pytest.approx(
        1.3 - GRIP.pocket_depth * GRIP.pocket_width * GRIP.pocket_height * 1.3 / (0.045 * 0.27 * DOOR_WIDTH) + 0.01,
        rel=1e-6,
    )


def test_turntable_turns_at_its_speed_when_driven():
    _, model, data = _scene()
    free = model.joint("microwave_package_free")
    q, v = free.qposadr[0], free.dofadr[0]
    data.qpos[q : q + 3] = [0.70 + 0.155, 0.07, 0.86 + TURNTABLE_TOP + PACKAGE_HALF[2] + 0.001]  # on it
    data.ctrl[model.actuator("microwave_turntable_motor").id] = TURNTABLE_SPEED
    for _ in range(1000):
        mujoco.mj_step(model, data)
    speed = data.qvel[model.joint("microwave_turntable_hinge").dofadr[0]]
    assert speed == pytest.approx(TURNTABLE_SPEED, rel=0.05)
    assert data.qvel[v + 5] == pytest.approx(TURNTABLE_SPEED, rel=0.1)  # the package turns with it


def _deepest_sink(package: mujoco.MjModel, solref, solimp, speed: float = 2.5) -> float:
    """How deep [m] the package (its box, mass and friction from ``package``'s model, the given
    contact parameters) sinks into a 30 mm wall of MuJoCo's default contact, thrown at it
    face first at ``speed`` [m/s], without gravity."""
    box = package.geom("microwave_package_box")
    spec = mujoco.MjSpec()
    configure_physics(spec)
    spec.option.gravity = [0.0, 0.0, 0.0]
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.015, 0.5, 0.5], pos=[0.2, 0.0, 0.0])
    body = spec.worldbody.add_body()
    body.add_freejoint()
    body.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=list(PACKAGE_HALF),
        mass=float(package.body_mass[box.bodyid[0]]),
        friction=list(box.friction),
        condim=4,
        solref=list(solref),
        solimp=list(solimp),
    )
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qvel[0] = speed
    deepest = 0.0
    for _ in range(250):
        mujoco.mj_step(model, data)
        deepest = max([deepest, *(-data.contact[i].dist for i in range(data.ncon))])
    return deepest


def test_package_contacts_are_as_stiff_as_every_free_objects():
    _, model, _ = _scene()
    box = model.geom("microwave_package_box")
    np.testing.assert_array_equal(box.solref, FREE_OBJECT_SOLREF)
    np.testing.assert_array_equal(box.solimp, FREE_OBJECT_SOLIMP)
    default = mujoco.MjSpec().worldbody.add_geom()
    soft = _deepest_sink(model, default.solref, default.solimp)
    stiff = _deepest_sink(model, box.solref, box.solimp)
    assert soft > 0.012  # MuJoCo's default contact: well over a centimetre into the wall
    assert stiff < 0.6 * soft and stiff < 0.009
