"""``ThreadedRunner`` against a MujocoRobot advanced on the wall clock: the servo thread runs on
while the policy thinks, and the joins are continuous. A short real-time run (a few seconds)."""

from __future__ import annotations

import time

import numpy as np
import pytest
from float_helpers import float_tol

from dele_wbc.controller import WholeBodyController
from dele_wbc.execution import MujocoRobot
from dele_wbc.realtime import ThreadedRunner, WallClockRobot

THINK_S = 0.1


class SlowPolicy:
    """Moves the right hand forward; each chunk (``rows`` steps) takes ``think_s`` of wall-clock
    time; the requests in ``bad`` get a chunk of NaN."""

    name = "slow"
    privileged = False

    def __init__(self, think_s=THINK_S, rows=60, bad=()):
        self.prefixes = []
        self.think_s, self.rows, self.bad, self.calls = think_s, rows, set(bad), 0

    def reset(self, seed):
        pass

    def act(self, obs, info):
        time.sleep(self.think_s)
        self.calls += 1
        a = np.zeros((self.rows, 14))
        a[:, 7] = 0.002
        a[:, 9] = 0.001
        return np.full_like(a, np.nan) if self.calls in self.bad else a

    def act_with_prefix(self, obs, info, prefix):
        self.prefixes.append(prefix)
        return self.act(obs, info)


def wall_clock_robot(robot) -> WallClockRobot:
    sim = MujocoRobot(robot)
    sim.reset()
    return WallClockRobot(sim)


def observe(wall: WallClockRobot):
    def read():
        state = wall.read_state()
        return {"q": state.q, "qd": state.qd, "ee_poses": wall.ee_poses()}, None

    return read


@pytest.mark.slow
def test_the_servo_loop_never_waits_for_the_policy_and_the_joins_are_continuous(robot):
    wall = wall_clock_robot(robot)
    policy = SlowPolicy()

    runner = ThreadedRunner(robot, WholeBodyController(robot), wall, policy, observe(wall), latency_ms=150.0)
    t0 = time.perf_counter()
    report = runner.run(n_chunks=4, timeout_s=60.0)
    elapsed = time.perf_counter() - t0
    assert report.chunks == 4
    # the simulation kept to the wall clock (it never ran ahead of it)
    assert report.ticks * wall.servo_dt <= elapsed + wall.servo_dt
    # while the policy slept the servo thread went on commanding (a quarter of the ticks at
    # least: the two threads share a loaded CPU with whatever else runs)
    assert all(ticks >= 0.25 * THINK_S / wall.servo_dt for ticks in report.policy_ticks)
    # the policy was told the rows still to run, and how many would run before its chunk
    assert len(policy.prefixes) >= 3 and all(p.delay >= 1 for p in policy.prefixes)
    if report.late == 0:
        assert report.idle_ticks == 0  # every chunk arrived before the one it follows ended
    assert len(report.joins) == report.chunks - 1
    for join in report.joins:
        assert join.position_jump == 0.0
        assert join.velocity_jump <= float_tol(np.array(report.qd_cmd), terms=32)
    qd = np.array(report.qd_cmd)
    bound = 1.5 * robot.limits.acceleration * wall.servo_dt + float_tol(qd, terms=32)
    for tick in report.switch_ticks[1:]:
        assert np.all(np.abs(qd[tick - 1] - qd[tick - 2]) <= bound)


@pytest.mark.slow
def test_a_bad_chunk_or_a_chunk_too_late_never_stops_the_robot(robot):
    """Chunks of 20 steps (two thirds of a second) that take half a second each, first expected
    at once: a successor comes late (dropped, or after the old trajectory came to rest, and then
    starts from there); the third request's chunk is NaN and the robot goes on with the one it has."""
    wall = wall_clock_robot(robot)
    policy = SlowPolicy(think_s=0.5, rows=20, bad={3})
    controller = WholeBodyController(robot)
    runner = ThreadedRunner(robot, controller, wall, policy, observe(wall), horizon=20, latency_ms=0.0)
    report = runner.run(n_chunks=4, timeout_s=60.0)
    assert report.chunks == 4
    assert any(f.startswith("ActionError: step 0") for f in report.faults)
    assert report.idle_ticks > 0, "the robot waited at rest for the late chunk's successor"
    qd = np.array(report.qd_cmd)
    for join in report.joins:
        assert join.position_jump == 0.0 and join.velocity_jump <= float_tol(qd, terms=32)
