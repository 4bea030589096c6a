"""dele_wbc.tasks.rendering: a camera's view at each size, renderers reused and closed."""

import os
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from dele_wbc.eval.worker import WORKER_ENV
from dele_wbc.tasks.rendering import SceneRenderer, use_egl_if_headless

XML = """<mujoco><visual><global offwidth="64" offheight="64"/></visual><worldbody>
  <light pos="0 0 3"/><geom type="plane" size="1 1 0.1" rgba="1 0 0 1"/>
  <camera name="top" pos="0 0 2"/>
</worldbody></mujoco>"""


def test_views_have_the_asked_size_and_show_the_scene():
    model = mujoco.MjModel.from_xml_string(XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    views = SceneRenderer(model)
    a = views.render(data, "top", (16, 24))
    b = views.render(data, "top", (32, 32))
    assert a.shape == (16, 24, 3) and b.shape == (32, 32, 3) and a.dtype == np.uint8
    assert a[..., 0].mean() > a[..., 1].mean()  # the red floor fills the view
    assert len(views._renderers) == 2
    views.close()
    assert views._renderers == {}


CHOSEN_BY_CALLER = ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY", "WAYLAND_DISPLAY", *WORKER_ENV)


def bare_environment() -> dict[str, str]:
    """This process's environment without a display, a GL choice or thread settings."""
    return {k: v for k, v in os.environ.items() if k not in CHOSEN_BY_CALLER}


HEADLESS_RENDER = """
import os
before = dict(os.environ)
import dele_wbc
changed = sorted(k for k in set(before) | set(os.environ) if before.get(k) != os.environ.get(k))
assert changed == [], f"importing dele_wbc changed {changed}"
from dele_wbc.tasks import make_env
env = make_env("door", image_size=(32, 32))
obs, _ = env.reset(seed=0)
image = obs["images"]["head"]
assert image.shape == (32, 32, 3), image.shape
print(os.environ.get("MUJOCO_GL"), int(image.max()) - int(image.min()), len({tuple(p) for p in image.reshape(-1, 3)}))
env.close()
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the headless EGL choice is Linux's")
def test_import_sets_nothing_and_a_headless_process_still_renders():
    done = subprocess.run(
        [sys.executable, "-c", HEADLESS_RENDER], env=bare_environment(), capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    backend, spread, colours = done.stdout.split()
    assert backend == "egl"  # chosen by the first renderer, not by the import
    assert int(spread) > 50 and int(colours) > 20, "the head view is blank"


def test_egl_is_chosen_only_without_a_choice_and_a_display(monkeypatch):
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    assert not use_egl_if_headless() and os.environ["MUJOCO_GL"] == "osmesa"
    monkeypatch.delenv("MUJOCO_GL")
    monkeypatch.setenv("DISPLAY", ":0")
    assert not use_egl_if_headless() and "MUJOCO_GL" not in os.environ
    monkeypatch.setattr(sys, "platform", "darwin")
    monkeypatch.delenv("DISPLAY")
    assert not use_egl_if_headless() and "MUJOCO_GL" not in os.environ
