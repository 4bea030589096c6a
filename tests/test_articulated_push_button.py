"""The spring-return push button: its force curve, travel stops and spring-back."""

import mujoco
import numpy as np
import pytest

from dele_wbc.errors import ConfigError
from dele_wbc.tasks.articulated.push_button import PushButtonParams, add_push_button, button_travel

PARAMS = PushButtonParams(stiffness=400.0)


def _panel():
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.002
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    panel = spec.worldbody.add_body(name="panel")
    panel.add_geom(name="panel_box", type=mujoco.mjtGeom.mjGEOM_BOX, pos=[0.05, 0, 0], size=[0.05, 0.1, 0.1])
    # face at x = 0, outward normal -x: the button frame's z = -x
    rot = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.ravel())
    add_push_button(spec, panel, "b", [0.0, 0.0, 0.0], quat, PARAMS)
    model = spec.compile()
    return model, mujoco.MjData(model)


def _press(model, data, force, seconds):
    body = model.body("b").id
    travel = []
    for _ in range(int(seconds / model.opt.timestep)):
        data.xfrc_applied[body, :3] = [force, 0.0, 0.0]  # along +x: into the panel
        mujoco.mj_step(model, data)
        travel.append(button_travel(model, data, "b"))
    data.xfrc_applied[body] = 0.0
    return np.array(travel)


def test_force_curve():
    assert PARAMS.force(0.0) == pytest.approx(1.6)  # 400 N/m x 4 mm preload
    assert PARAMS.force(PARAMS.press_threshold) == pytest.approx(3.2)


def test_rests_on_its_stop_without_rattling_the_panel():
    model, data = _panel()
    travel = _press(model, data, 0.0, 0.5)
    assert np.abs(travel).max() < 0.0005
    assert data.ncon == 0  # the cap's contact with its own panel is excluded


def test_press_reaches_threshold_and_stops_at_travel():
    model, data = _panel()
    assert _press(model, data, 2.4, 0.5)[-1] == pytest.approx(2.4 / 400 - 0.004, abs=3e-4)  # 2 mm
    travel = _press(model, data, 3.6, 0.5)
    assert travel[-1] >= PARAMS.press_threshold  # 3.6 N > 3.2 N closes the switch
    travel = _press(model, data, 10.0, 0.5)
    assert travel.max() < PARAMS.travel + 0.001  # the bottom stop holds a 10 N press within 1 mm


def test_button_springs_back():
    model, data = _panel()
    _press(model, data, 10.0, 0.3)
    assert button_travel(model, data, "b") > PARAMS.press_threshold
    travel = _press(model, data, 0.0, 0.2)
    assert travel[-1] < 0.0003  # back on its stop within 0.2 s
    assert travel.min() > -0.0005  # without bouncing off it


def test_bad_params_raise():
    with pytest.raises(ConfigError, match="press_threshold"):
        PushButtonParams(press_threshold=0.007)
    with pytest.raises(ConfigError, match="stiffness"):
        PushButtonParams(stiffness=float("nan"))
    model, data = _panel()
    with pytest.raises(ConfigError, match="no push button"):
        button_travel(model, data, "nope")
