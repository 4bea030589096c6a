"""dele_wbc.tasks.contacts: the active contacts with their forces and normals."""

import mujoco
import numpy as np
import pytest

from dele_wbc.tasks.contacts import active_contacts, contacts_with, watched_pairs

XML = """<mujoco><option timestep="0.002"/><worldbody>
  <geom name="floor" type="plane" size="1 1 0.1"/>
  <body name="box" pos="0 0 0.1"><freejoint/><geom name="box" type="box" size="0.1 0.1 0.1" mass="2"/></body>
</worldbody></mujoco>"""


def settled(xml: str) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The scene of ``xml`` after 1 s of physics (its boxes at rest)."""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    for _ in range(500):
        mujoco.mj_step(model, data)
    return model, data


def test_a_resting_box_bears_its_weight_along_the_floor_normal():
    model, data = settled(XML)
    found = list(active_contacts(model, data))
    floor, box = model.geom("floor").id, model.geom("box").id
    assert found and all({g1, g2} == {floor, box} for g1, g2, _, _ in found)
    assert sum(f for _, _, f, _ in found) == pytest.approx(2 * 9.81, rel=1e-3)
    for g1, _, _, normal in found:  # from geom1 into geom2: up when the floor comes first
        assert normal == pytest.approx([0, 0, 1.0 if g1 == floor else -1.0], abs=1e-6)
    # the same forces as contacts_with reports for the pair
    assert sum(c.normal_force for c in contacts_with(model, data, [box], [floor])) == pytest.approx(
        sum(f for _, _, f, _ in found)
    )
    assert np.isfinite([f for _, _, f, _ in found]).all()


STACK = """<mujoco><option timestep="0.002"/><worldbody>
  <geom name="floor" type="plane" size="1 1 0.1"/>
  <body pos="0 0 0.1"><freejoint/><geom name="low" type="box" size="0.1 0.1 0.1" mass="2"/></body>
  <body pos="0 0 0.3"><freejoint/><geom name="high" type="box" size="0.1 0.1 0.1" mass="1"/></body>
</worldbody></mujoco>"""


def test_watched_pairs_select_exactly_their_contacts():
    model, data = settled(STACK)
    floor, low, high = (model.geom(n).id for n in ("floor", "low", "high"))
    every = list(active_contacts(model, data))
    watched = watched_pairs(model, ([high], [low]))
    assert watched[high, low] and watched[low, high] and not watched[floor, low]
    chosen = list(active_contacts(model, data, watched))
    expected = [c for c in every if {c[0], c[1]} == {high, low}]
    assert chosen and [c[:3] for c in chosen] == [c[:3] for c in expected]
    assert sum(f for _, _, f, _ in chosen) == pytest.approx(9.81, rel=1e-3)  # the high box's weight
    assert list(active_contacts(model, data, watched_pairs(model, ([high], [floor])))) == []
