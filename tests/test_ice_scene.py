"""The add-ice scene's physics without the robot: ice at rest, a carried and a tipped scoop,
the lid's over-centre, the cup standing, no tunnelling through the walls."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from dele_wbc.tasks.ice.config import RANGES, IceConfig
from dele_wbc.tasks.ice.scene import (
    BOWL_INNER,
    BOWL_SIDE,
    BOWL_WALL,
    CUBE_COUNT,
    CUP_INNER,
    cube_name,
    cube_starts,
    ice_scene_spec,
)

SEEDS = (0, 3, 7)


def _scene(seed: int | None):
    config = IceConfig() if seed is None else IceConfig.sample(seed)
    model = ice_scene_spec(config).compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return config, model, data


def _cubes(model) -> np.ndarray:
    return np.array([model.body(cube_name(i)).id for i in range(CUBE_COUNT)])


def _free_adr(model, body: str) -> tuple[int, int]:
    joint = model.body_jntadr[model.body(body).id]
    return int(model.jnt_qposadr[joint]), int(model.jnt_dofadr[joint])


def _place(model, data, body: str, position, quat=(1.0, 0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.0)) -> None:
    a, v = _free_adr(model, body)
    data.qpos[a : a + 3] = position
    data.qpos[a + 3 : a + 7] = quat
    data.qvel[v : v + 6] = [*velocity, 0.0, 0.0, 0.0]


def _run(model, data, seconds: float) -> None:
    for _ in range(int(round(seconds / model.opt.timestep))):
        mujoco.mj_step(model, data)


class KinematicScoop:
    """The scoop moved along a path, as a hand that holds it firmly would: its free joint's
    pose and velocity set before every step (the cubes feel its motion; it feels nothing)."""

    def __init__(self, model, data):
        self.model, self.data = model, data
        self.adr, self.dof = _free_adr(model, "ice_scoop")
        self.pos = data.qpos[self.adr : self.adr + 3].copy()
        self.quat = data.qpos[self.adr + 3 : self.adr + 7].copy()

    def move(self, delta, duration: float, pitch: float = 0.0) -> None:
        """Translate by ``delta`` [m] and turn nose down by ``pitch`` [rad] about the scoop's y
        over ``duration`` [s] on the cubic ease ``3u^2 - 2u^3`` (peak speed ``1.5 |delta| / duration``)."""
        p0, q0 = self.pos.copy(), self.quat.copy()
        n = int(round(duration / self.model.opt.timestep))
        for k in range(n):
            u = (k + 1) / n
            s, ds = 3 * u * u - 2 * u**3, (6 * u - 6 * u * u) / duration
            self.pos = p0 + s * np.asarray(delta)
            turn = np.zeros(4)
            mujoco.mju_axisAngle2Quat(turn, np.array([0.0, 1.0, 0.0]), pitch * s)
            mujoco.mju_mulQuat(self.quat, q0, turn)
            self._set(ds * np.asarray(delta), pitch * ds)
            mujoco.mj_step(self.model, self.data)
        self._set(np.zeros(3), 0.0)

    def _set(self, velocity, pitch_rate: float) -> None:
        d = self.data
        d.qpos[self.adr : self.adr + 3] = self.pos
        d.qpos[self.adr + 3 : self.adr + 7] = self.quat
        d.qvel[self.dof : self.dof + 3] = velocity
        d.qvel[self.dof + 3 : self.dof + 6] = [0.0, pitch_rate, 0.0]  # body frame


def _in_bowl(model, data, cubes) -> int:
    scoop = model.body("ice_scoop").id
    local = (data.xpos[cubes] - data.xpos[scoop]) @ data.xmat[scoop].reshape(3, 3)
    half = np.asarray(BOWL_INNER) / 2
    inside = (np.abs(local[:, :2]) < half).all(axis=1) & (local[:, 2] > BOWL_WALL) & (local[:, 2] < BOWL_SIDE)
    return int(inside.sum())


def _load_bowl(model, data, config, n: int = 6) -> np.ndarray:
    """Put ``n`` (<= 6) cubes on the bowl's floor, a 3 x 2 layer; return their body ids."""
    scoop = model.body("ice_scoop").id
    R, o = data.xmat[scoop].reshape(3, 3), data.xpos[scoop]
    s = config.cube_size
    spots = [(i, j) for i in (-1, 0, 1) for j in (-1, 1)][:n]
    for k, (i, j) in enumerate(spots):
        local = [i * (s + 0.002), j * (s / 2 + 0.002), BOWL_WALL + s / 2 + 0.001]
        _place(model, data, cube_name(k), o + R @ np.asarray(local))
    mujoco.mj_forward(model, data)
    return _cubes(model)[:n]


def test_the_cubes_start_inside_the_bin_and_apart():
    config = IceConfig.sample(1)
    starts = cube_starts(config)
    assert starts.shape == (CUBE_COUNT, 3) and 20 <= CUBE_COUNT <= 40
    gaps = np.abs(starts[:, None, :] - starts[None, :, :]).max(axis=2) + np.eye(CUBE_COUNT)
    assert gaps.min() >= config.cube_size, "no two cubes overlap at the start"


@pytest.mark.parametrize("seed", SEEDS)
def test_cubes_at_rest_stay_put_for_5_s(seed):
    _, model, data = _scene(seed)
    cubes = _cubes(model)
    _run(model, data, 0.5)  # they settle onto the floor and each other (their start gaps are 0.2-0.7 mm)
    before = data.xpos[cubes].copy()
    _run(model, data, 5.0)
    assert np.abs(data.xpos[cubes] - before).max() < 1e-3  # [m]: still; a creep would show in 5 s


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("direction", [(0.0, -1.0, 0.0), (-1.0, 0.0, 0.0), (1.0, 0.0, 0.0)])
def test_a_level_scoop_carried_half_a_metre_at_0_3_m_s_keeps_its_cubes(seed, direction):
    config, model, data = _scene(seed)
    cubes = _load_bowl(model, data, config)
    scoop = KinematicScoop(model, data)
    scoop.move([0.0, 0.0, 0.15], 1.0)  # lifted clear of the counter
    assert _in_bowl(model, data, cubes) == len(cubes)
    scoop.move(0.5 * np.asarray(direction), 2.5)  # the ease's peak speed: 1.5 * 0.5 / 2.5 = 0.3 m/s
    scoop.move([0.0, 0.0, 0.0], 1.0)
    assert _in_bowl(model, data, cubes) == len(cubes)


@pytest.mark.parametrize("seed", SEEDS)
def test_a_tipped_scoop_pours_and_a_tilted_one_holds(seed):
    config, model, data = _scene(seed)
    cubes = _load_bowl(model, data, config)
    scoop = KinematicScoop(model, data)
    scoop.move([0.0, 0.0, 0.25], 1.0)
    scoop.move([0.0, 0.0, 0.0], 1.0, pitch=math.radians(20.0))  # nose down 20 degrees: they rest on the lip
    assert _in_bowl(model, data, cubes) == len(cubes)
    scoop.move([0.0, 0.0, 0.0], 1.0, pitch=math.radians(60.0))  # 80 degrees: over the lip
    scoop.move([0.0, 0.0, 0.0], 1.0)
    assert _in_bowl(model, data, cubes) == 0


# the lids at the ends of their ranges: the heaviest on the weakest stay, the lightest on the strongest
LIDS = (
    {"lid_mass": RANGES["lid_mass"].high, "lid_frictionloss": RANGES["lid_frictionloss"].low},
    {"lid_mass": RANGES["lid_mass"].low, "lid_frictionloss": RANGES["lid_frictionloss"].high},
    {},
)


@pytest.mark.parametrize("lid", LIDS)
def test_the_lid_stays_where_it_is_let_go_when_open_and_falls_shut_below_its_stay(lid):
    """The expert lets go at 80 degrees and pulls the lid back to 37 before it lets it fall."""
    config = IceConfig.sample(0, **lid)
    model = ice_scene_spec(config).compile()
    data = mujoco.MjData(model)
    hinge = model.joint("ice_lid_hinge")
    for start, end in ((95.0, 95.0), (80.0, 80.0), (40.0, 0.0)):
        data.qpos[:] = model.qpos0
        data.qvel[:] = 0.0
        data.qpos[hinge.qposadr[0]] = math.radians(start)
        _run(model, data, 3.0)
        assert data.qpos[hinge.qposadr[0]] == pytest.approx(math.radians(end), abs=math.radians(1.0)), start


@pytest.mark.parametrize("seed", SEEDS)
def test_the_cup_stands_by_itself_and_holds_its_ice(seed):
    config, model, data = _scene(seed)
    cup = model.body("ice_cup").id
    o = data.xpos[cup].copy()
    s = config.cube_size
    inside = [(-1, -1), (1, 1), (-1, 1)]
    for k, (i, j) in enumerate(inside):
        _place(model, data, cube_name(k), o + [i * 0.017, j * 0.017, CUP_INNER[1] + s / 2 + 0.01 + k * s])
    _run(model, data, 2.0)
    assert data.xmat[cup][8] > math.cos(math.radians(1.0))  # upright
    assert np.linalg.norm(data.xpos[cup] - o) < 2e-3
    local = (data.xpos[_cubes(model)[:3]] - data.xpos[cup]) @ data.xmat[cup].reshape(3, 3)
    assert (np.abs(local[:, :2]) < CUP_INNER[0]).all() and (local[:, 2] < CUP_INNER[2]).all()


def _penetration(model, data, a: int, b: int) -> float:
    """How deep geom ``a`` lies in geom ``b`` [m] (0 when apart)."""
    return max(0.0, -mujoco.mj_geomDistance(model, data, a, b, 0.05, None))


@pytest.mark.parametrize(
    ("wall", "where"),
    [("ice_bin_front", "bin"), ("ice_scoop_left", "bowl"), ("ice_cup_left", "cup")],
)
def test_a_cube_thrown_at_a_wall_does_not_pass_through_it(wall, where):
    """A cube at 1.5 m/s (a fall of 11 cm, more than any in the task) stops at the wall, sinking
    into it less than half its thickness (the contact acts within one 2 ms step: 3 mm at that speed)."""
    config, model, data = _scene(1)
    g = model.geom(wall).id
    mujoco.mj_forward(model, data)
    centre, R, half = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3), model.geom_size[g]
    # the wall's thin axis and the side the cube comes from (the inside of the bin, bowl or cup)
    thin = int(np.argmin(half))
    inward = {"bin": 1.0, "bowl": -1.0, "cup": -1.0}[where]
    normal = inward * R[:, thin]
    start = centre + normal * (half[thin] + config.cube_size / 2 + 0.02) + [0.0, 0.0, 0.01]
    cube = model.geom(cube_name(0)).id
    _place(model, data, cube_name(0), start, velocity=-1.5 * normal)
    side = []
    deepest = 0.0
    for _ in range(200):
        mujoco.mj_step(model, data)
        deepest = max(deepest, _penetration(model, data, cube, g))
        side.append(float((data.geom_xpos[cube] - centre) @ normal))
    assert min(side) > 0.0, "the cube's centre never crosses the wall's mid-plane"
    assert deepest < half[thin], f"it sinks {1e3 * deepest:.1f} mm into the {half[thin] * 2e3:.0f} mm wall at most"
