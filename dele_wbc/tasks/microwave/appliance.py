"""The microwave's electronics: the heating state, driven by physical inputs only.

Heating is the appliance's own state, as on a real oven: a small controller
that reads two switches, the start button's (its physical travel past
``press_threshold``) and the door switch (the catch engaged), and drives two
outputs that the physics and the cameras see, the turntable's motor and the
cavity light. It is the one non-physical state of the task, and nothing sets
it but those switches.

State machine, updated at every monitored physics step (:meth:`MicrowaveElectronics.update`):

- ``idle -> heating`` on a *press* (the button switch closing: travel goes from
  below ``press_threshold`` to at or above it) while the door switch is closed;
- a press with the door open does nothing, and is not remembered (the door
  interlock: a real oven ignores the start key with the door open);
- ``heating -> idle`` when the door switch opens (the door pulled open) or
  after ``cook_time_s``.

Outputs (:func:`apply_outputs`): while heating, the turntable servo's target is
``TURNTABLE_SPEED`` (else 0, and the servo holds the disc still), the lamp geom
glows (``LAMP_ON_RGBA``), the cavity light is on (``model.light_active``) and
the panel's display lights (``DISPLAY_ON_RGBA``); the door's glass shows the
inside.
The outputs are written into the compiled model and data of one environment,
which builds its model anew at every reset.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from .scene import DISPLAY_OFF_RGBA, DISPLAY_ON_RGBA, LAMP_OFF_RGBA, LAMP_ON_RGBA, TURNTABLE_SPEED

__all__ = ["COOK_TIME_S", "ApplianceIds", "MicrowaveElectronics", "apply_outputs", "appliance_ids"]

COOK_TIME_S = 90.0
"""How long a start runs [s] (a bag of popcorn: 1.5-3 min); longer than a trial needs after the start."""


@dataclass(frozen=True)
class ApplianceIds:
    """The actuator, light, lamp and display geoms the electronics drive."""

    motor: int
    light: int
    lamp: int
    display: int


def appliance_ids(model: mujoco.MjModel) -> ApplianceIds:
    """Resolve the outputs' ids (the scene of :func:`~.scene.add_microwave`)."""
    return ApplianceIds(
        motor=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, "microwave_turntable_motor"),
        light=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_LIGHT, "microwave_cavity_light"),
        lamp=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "microwave_lamp"),
        display=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "microwave_display"),
    )


class MicrowaveElectronics:
    """The heating state machine (module docstring). ``press_threshold`` [m]: the
    button travel at which its switch closes."""

    def __init__(self, press_threshold: float, cook_time_s: float = COOK_TIME_S) -> None:
        self.press_threshold = float(press_threshold)
        self.cook_time_s = float(cook_time_s)
        self.reset()

    def reset(self) -> None:
        """Idle, the button switch open."""
        self.heating = False
        self.started_at: float | None = None
        self.starts = 0
        self._pressed = False

    def update(self, t: float, button_travel: float, door_closed: bool) -> bool:
        """Advance to time ``t`` [s] with the button's travel [m] and the door switch; return heating."""
        pressed = button_travel >= self.press_threshold
        press = pressed and not self._pressed
        self._pressed = pressed
        if self.heating and (not door_closed or t - self.started_at >= self.cook_time_s):
            self.heating = False
        elif not self.heating and press and door_closed:
            self.heating = True
            self.started_at = float(t)
            self.starts += 1
        return self.heating


def apply_outputs(model: mujoco.MjModel, data: mujoco.MjData, ids: ApplianceIds, heating: bool) -> None:
    """Drive the turntable motor, the cavity light and the lamp's colour for ``heating``."""
    data.ctrl[ids.motor] = TURNTABLE_SPEED if heating else 0.0
    model.light_active[ids.light] = 1 if heating else 0
    model.geom_rgba[ids.lamp] = np.asarray(LAMP_ON_RGBA if heating else LAMP_OFF_RGBA)
    model.geom_rgba[ids.display] = np.asarray(DISPLAY_ON_RGBA if heating else DISPLAY_OFF_RGBA)
