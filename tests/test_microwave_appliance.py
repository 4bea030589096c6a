"""The microwave's electronics: heating starts from the button only with the door latched, and shows."""

import math

import mujoco
import numpy as np
import pytest

from dele_wbc.tasks.articulated.catch import catch_engaged
from dele_wbc.tasks.microwave.appliance import MicrowaveElectronics, appliance_ids, apply_outputs
from dele_wbc.tasks.microwave.config import MicrowaveConfig
from dele_wbc.tasks.microwave.scene import (
    LAMP_OFF_RGBA,
    LAMP_ON_RGBA,
    TURNTABLE_SPEED,
    button_params,
    catch_params,
    microwave_scene_spec,
)

CONFIG = MicrowaveConfig()


def _scene():
    model = microwave_scene_spec(CONFIG).compile()
    return model, mujoco.MjData(model)


def _run(model, data, electronics, seconds, press_force):
    """Step the scene with ``press_force`` [N] on the button (along +x) and the electronics every 10 ms."""
    ids = appliance_ids(model)
    button = model.body("microwave_button").id
    hinge = model.joint("microwave_door_hinge").qposadr[0]
    plunger = model.joint("microwave_catch_plunger").qposadr[0]
    travel = model.joint("microwave_button_slide").qposadr[0]
    catch = catch_params(CONFIG)
    strike_radius = float(np.hypot(*model.geom("microwave_catch_strike").pos[:2]))
    heating = []
    for i in range(int(seconds / 0.002)):
        data.xfrc_applied[button, :3] = [press_force, 0.0, 0.0]
        mujoco.mj_step(model, data)
        if i % 5 == 4:
            closed = catch_engaged(data.qpos[plunger], data.qpos[hinge] * strike_radius, catch)
            on = electronics.update(data.time, data.qpos[travel], closed)
            apply_outputs(model, data, ids, on)
            heating.append(on)
    data.xfrc_applied[button] = 0.0
    return heating


def test_press_with_the_door_closed_starts_heating_visibly():
    model, data = _scene()
    ids = appliance_ids(model)
    electronics = MicrowaveElectronics(button_params(CONFIG).press_threshold)
    assert not any(_run(model, data, electronics, 0.3, 0.0))
    assert model.light_active[ids.light] == 0
    assert _run(model, data, electronics, 0.3, 5.0)[-1]  # 5 N > 3.2 N closes the switch
    _run(model, data, electronics, 1.0, 0.0)  # let go: the button springs back, heating goes on
    assert electronics.heating and electronics.starts == 1
    assert model.light_active[ids.light] == 1
    assert model.geom_rgba[ids.lamp] == pytest.approx(LAMP_ON_RGBA)
    speed = data.qvel[model.joint("microwave_turntable_hinge").dofadr[0]]
    assert speed == pytest.approx(TURNTABLE_SPEED, rel=0.05)  # the turntable turns


def test_heating_does_not_start_with_the_door_open():
    model, data = _scene()
    ids = appliance_ids(model)
    data.qpos[model.joint("microwave_door_hinge").qposadr[0]] = math.radians(30.0)
    electronics = MicrowaveElectronics(button_params(CONFIG).press_threshold)
    travel = model.joint("microwave_button_slide").qposadr[0]
    assert not any(_run(model, data, electronics, 0.5, 8.0))
    assert data.qpos[travel] > button_params(CONFIG).press_threshold  # the button was pressed
    assert not any(_run(model, data, electronics, 0.5, 0.0))  # nor after: a press is not remembered
    assert model.light_active[ids.light] == 0
    assert model.geom_rgba[ids.lamp] == pytest.approx(LAMP_OFF_RGBA)
    assert abs(data.qvel[model.joint("microwave_turntable_hinge").dofadr[0]]) < 1e-3


def test_state_machine_rules():
    e = MicrowaveElectronics(press_threshold=0.004, cook_time_s=10.0)
    assert not e.update(0.1, 0.0039, door_closed=True)  # below the switch's travel
    assert e.update(0.2, 0.004, door_closed=True)  # the switch closes: start
    assert e.update(0.3, 0.0, door_closed=True)
    assert e.update(5.0, 0.006, door_closed=True)  # a press while heating changes nothing
    assert e.starts == 1
    assert not e.update(5.1, 0.0, door_closed=False)  # the door opens: stop
    assert not e.update(5.2, 0.005, door_closed=False)
    assert not e.update(5.3, 0.0, door_closed=True)  # closing it does not resume
    assert e.update(6.0, 0.005, door_closed=True)
    assert not e.update(16.0, 0.0, door_closed=True)  # the cook time ran out
    e.reset()
    assert not e.heating and e.starts == 0


def test_a_press_is_the_switch_closing_not_the_button_held():
    """Only the switch's closing starts heating: a button held in through the door's closing, or
    through the end of the cook time, starts nothing until it is released and pressed again."""
    e = MicrowaveElectronics(press_threshold=0.004, cook_time_s=10.0)
    assert not e.update(0.1, 0.005, door_closed=False)  # pressed with the door open: ignored
    assert not e.update(0.2, 0.005, door_closed=True)  # the door latches, the button still held
    assert not e.update(0.3, 0.006, door_closed=True) and e.starts == 0
    assert not e.update(0.4, 0.0, door_closed=True)  # released
    assert e.update(0.5, 0.005, door_closed=True) and e.starts == 1  # pressed again: start
    assert e.update(5.0, 0.005, door_closed=True)  # held through the heating
    assert not e.update(10.5, 0.005, door_closed=True)  # the cook time runs out, still held
    assert not e.update(10.6, 0.005, door_closed=True) and not e.update(20.0, 0.006, door_closed=True)
    assert e.starts == 1
    assert not e.update(20.1, 0.0, door_closed=True)
    assert e.update(20.2, 0.005, door_closed=True) and e.starts == 2  # a new press after the release
