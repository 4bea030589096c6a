"""dele_wbc.tasks.rendering: a camera's view at each size, renderers reused and closed."""

import mujoco
import numpy as np

from dele_wbc.tasks.rendering import SceneRenderer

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
