"""The parallel gripper: speed, travel, grip force, pad penetration, release.

The scenes are the bare robot at home (from its own ``MjSpec``) plus one capsule of
the door grip's size and contact parameters between the left gripper's pads: fixed
in the world, or on a spring-loaded slide (a lever's return spring). The gripper is
driven the way every caller drives it, through ``MujocoRobot.command_gripper``.

Figures the model gives (``robots/astribot_s1/astribot_s1.toml``, docs/decisions.md):
no-load finger speed 0.075 m/s (stall force 60 N over 2 x 400 N s/m), stroke 45 mm in
0.63 s, 30 N per pad at stall, pad penetration on the grip at most 0.5 mm while
closing and 0.07 mm held; released, the spring-loaded grip presses the opening pad
with at most 25 N and 1 mm.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from dele_wbc.execution import MujocoRobot

# The door grip as the door scene builds it today (a capsule, restated here, not
# imported: these tests hold the gripper to it, whatever the door code does).
GRIP_RADIUS = 0.0105
GRIP_SOLREF = (0.01, 1.0)
GRIP_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)
GRIP_FRICTION = (1.2, 0.01, 0.0001)
GRIP_HALF_LENGTH = 0.04  # longer than the pads are wide (27 mm)

TRAVEL_TOL = 0.0005  # fingers within [0, stroke] to 0.5 mm at every step
SPEED_BOUND = 0.1  # m/s per finger, free (nominal 0.075)
STROKE_TIME = (0.3, 1.0)  # s, a parallel gripper of this size
PENETRATION_MAX = 0.002  # m
GRIP_FORCE = (20.0, 60.0)  # N per pad at stall: tens of newtons (the model gives 30)

# Spring-loaded object: a slide along the closing axis, pushing into the left pad
SPRING_K = 300.0  # N/m
SPRING_PRELOAD = 0.085  # m of spring compression at the grasp: 25.5 N into the pad
SPRING_MASS = 0.3  # kg (about a lever's effective mass at its grasp point)
RELEASE_SPEED_BOUND = 0.15  # m/s: opening, pushed by the spring as well as the drive
RELEASE_FORCE_MAX = 1.3 * SPRING_K * SPRING_PRELOAD  # 33 N: no impact beyond the spring's own


def _scene(robot, side="left", obj=None):
    """(model, data, sim): the robot at home, an optional grip capsule between ``side``'s pads."""
    spec = robot.build_mujoco_spec()
    if obj is not None:
        m0 = robot.build_mujoco_model()
        d0 = mujoco.MjData(m0)
        MujocoRobot(robot, m0, d0).reset()
        base = m0.body(f"astribot_gripper_{side}_base").id
        R = d0.xmat[base].reshape(3, 3)
        centre = d0.xpos[base] + R @ np.array([0.0, 0.0, robot.description.gripper.pad_depth])
        across = GRIP_HALF_LENGTH * R[:, 1]  # the grip lies across the pads' width
        body = spec.worldbody.add_body(name="grip", pos=centre)
        if obj == "spring":
            # the gripper's x axis points from the right finger to the left one
            body.add_joint(
                name="grip_slide",
                type=mujoco.mjtJoint.mjJNT_SLIDE,
                axis=R[:, 0],
                range=[-0.01, 0.06],
                stiffness=[SPRING_K, 0.0, 0.0],
                springref=0.0,
                damping=[0.5, 0.0, 0.0],
            )
        body.add_geom(
            name="grip",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=np.r_[-across, across],
            size=[GRIP_RADIUS, 0.0, 0.0],
            mass=SPRING_MASS,
            friction=GRIP_FRICTION,
            solref=GRIP_SOLREF,
            solimp=GRIP_SOLIMP,
        )
    model = spec.compile()
    data = mujoco.MjData(model)
    sim = MujocoRobot(robot, model, data)
    sim.reset()
    return model, data, sim


class _Probe:
    """Finger positions, speeds and pad contacts of one gripper, step by step."""

    def __init__(self, robot, model, data, side):
        self.model, self.data = model, data
        lead, mirror = robot.description.gripper.finger_joints(side)
        self.qpos = [model.joint(n).qposadr[0] for n in (lead, mirror)]
        self.dof = [model.joint(n).dofadr[0] for n in (lead, mirror)]
        self.pads = [model.geom(f"astribot_gripper_{side}_pad_{s}").id for s in "LR"]
        self.actuator = model.actuator(lead).id
        grip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "grip")
        self.grip = grip
        self._f = np.zeros(6)

    def fingers(self):
        return self.data.qpos[self.qpos].copy(), self.data.qvel[self.dof].copy()

    def pad_contacts(self):
        """(penetration [m], normal force [N]) of each pad (L, R) on the grip."""
        pen, force = np.zeros(2), np.zeros(2)
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            for k, pad in enumerate(self.pads):
                if {c.geom1, c.geom2} == {pad, self.grip}:
                    mujoco.mj_contactForce(self.model, self.data, i, self._f)
                    pen[k] = max(pen[k], -c.dist)
                    force[k] += self._f[0]
        return pen, force


def _bits(side, close):
    bits = np.zeros(2)
    bits[0 if side == "left" else 1] = float(close)
    return bits


def _first_time(t, mask):
    assert mask.any(), "never reached"
    return float(t[np.argmax(mask)])


@pytest.mark.parametrize("side", ["left", "right"])
def test_free_close_and_open_bounded_speed_stroke_time_and_travel(robot, side):
    model, data, sim = _scene(robot, side)
    probe = _Probe(robot, model, data, side)
    stroke = robot.gripper_stroke
    dt = model.opt.timestep
    t, q, qd = [], [], []
    for close, duration in ((True, 1.5), (False, 1.5)):
        sim.command_gripper(_bits(side, close))
        start = data.time
        for _ in range(int(round(duration / dt))):
            sim.advance()
            qi, vi = probe.fingers()
            t.append(data.time - start)
            q.append(qi)
            qd.append(vi)
    t, q, qd = np.array(t), np.array(q), np.array(qd)
    n = len(t) // 2
    # never beyond the travel, either finger, at any step
    assert q.min() >= -TRAVEL_TOL and q.max() <= stroke + TRAVEL_TOL, (q.min(), q.max())
    # the mirrored finger follows the driven one
    assert np.abs(q[:, 0] - q[:, 1]).max() < 0.0005
    # speed bounded, and the stroke takes a real gripper's time
    assert np.abs(qd).max() <= SPEED_BOUND, np.abs(qd).max()
    t_close = _first_time(t[:n], q[:n, 0] >= stroke - TRAVEL_TOL)
    t_open = _first_time(t[n:], q[n:, 0] <= TRAVEL_TOL)
    assert STROKE_TIME[0] <= t_close <= STROKE_TIME[1], t_close
    assert STROKE_TIME[0] <= t_open <= STROKE_TIME[1], t_open
    # mid-stroke the fingers move at the description's no-load speed
    mid = (q[:n, 0] > 0.01) & (q[:n, 0] < stroke - 0.01)
    assert np.median(qd[:n][mid, 0]) == pytest.approx(robot.description.gripper.velocity, rel=0.1)
    assert q[n - 1, 0] == pytest.approx(stroke, abs=TRAVEL_TOL) and q[-1, 0] == pytest.approx(0.0, abs=TRAVEL_TOL)


def test_closing_on_the_door_grip_penetrates_below_2_mm_at_full_force(robot):
    model, data, sim = _scene(robot, "left", obj="fixed")
    probe = _Probe(robot, model, data, "left")
    stroke = robot.gripper_stroke
    limit = model.actuator_forcerange[probe.actuator, 1]
    sim.command_gripper(_bits("left", True))
    pen_max, held = 0.0, []
    for _ in range(int(round(1.5 / model.opt.timestep))):
        sim.advance()
        q, _ = probe.fingers()
        assert q.min() >= -TRAVEL_TOL and q.max() <= stroke + TRAVEL_TOL
        pen, force = probe.pad_contacts()
        pen_max = max(pen_max, pen.max())
        if data.time >= 1.0:
            held.append((pen.max(), *force, data.actuator_force[probe.actuator]))
    held = np.array(held)
    # MuJoCo averages the two geoms' solref (solmix 1:1): the pads' 0.004 s and the grip's
    for i in range(data.ncon):
        c = data.contact[i]
        if probe.grip in (c.geom1, c.geom2):
            pad = c.geom1 if c.geom2 == probe.grip else c.geom2
            expected = (model.geom_solref[pad, 0] + GRIP_SOLREF[0]) / 2
            assert c.solref[0] == pytest.approx(expected)
    assert pen_max < PENETRATION_MAX, f"pad penetration {pen_max * 1e3:.2f} mm while closing"
    # held: the drive at its stall force, both pads squeezing with tens of newtons
    assert np.all(np.abs(held[:, 3]) >= limit - 1e-6), "the drive is not at full force"
    assert held[:, 0].max() < PENETRATION_MAX
    assert np.all((held[:, 1:3] >= GRIP_FORCE[0]) & (held[:, 1:3] <= GRIP_FORCE[1])), held[:, 1:3].min()
    # a steady grip, not a chattering one
    assert np.ptp(held[:, 1:3], axis=0).max() < 1.0
    assert held[-1, 1] == pytest.approx(robot.description.gripper.grip_force, rel=0.05)


def test_releasing_a_spring_loaded_grip_does_not_snap(robot):
    model, data, sim = _scene(robot, "left", obj="spring")
    probe = _Probe(robot, model, data, "left")
    slide = model.joint("grip_slide").qposadr[0]
    dt = model.opt.timestep
    sim.command_gripper(_bits("left", True))
    for _ in range(int(round(1.0 / dt))):
        sim.advance()
    # load the spring while held (a hand turning a lever against its return spring)
    ramp = int(round(0.2 / dt))
    for k in range(int(round(0.5 / dt))):
        model.qpos_spring[slide] = SPRING_PRELOAD * min(1.0, (k + 1) / ramp)
        sim.advance()
    pen, force = probe.pad_contacts()
    assert force[0] > force[1] + 0.6 * SPRING_K * SPRING_PRELOAD, "the spring presses the grip into pad L"
    sim.command_gripper(_bits("left", False))
    pen_max, force_max, speed_max = 0.0, 0.0, 0.0
    for _ in range(int(round(1.5 / dt))):
        sim.advance()
        pen, force = probe.pad_contacts()
        _, qd = probe.fingers()
        pen_max, force_max = max(pen_max, pen.max()), max(force_max, force.max())
        speed_max = max(speed_max, np.abs(qd).max())
    assert pen_max < PENETRATION_MAX, f"penetration {pen_max * 1e3:.2f} mm on release"
    assert force_max <= RELEASE_FORCE_MAX, f"contact force {force_max:.1f} N on release"
    assert speed_max <= RELEASE_SPEED_BOUND, speed_max
    # the grip followed the opening pad to the fully open finger and rests on it
    q, _ = probe.fingers()
    assert q[0] == pytest.approx(0.0, abs=TRAVEL_TOL)
    assert force[0] > 1.0 and pen[0] < PENETRATION_MAX
