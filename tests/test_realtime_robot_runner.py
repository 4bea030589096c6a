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
    """Moves the right hand forward; each chunk takes ``THINK_S`` of wall-clock time."""

    name = "slow"
    privileged = False

    def __init__(self):
        self.prefixes = []

    def reset(self, seed):
        pass

    def act(self, obs, info):
        time.sleep(THINK_S)
        a = np.zeros((60, 14))
        a[:, 7] = 0.002
        a[:, 9] = 0.001
        return a

    def act_with_prefix(self, obs, info, prefix):
        self.prefixes.append(prefix)
        return self.act(obs, info)


@pytest.mark.slow
def test_the_servo_loop_never_waits_for_the_policy_and_the_joins_are_continuous(robot):
    sim = MujocoRobot(robot)
    sim.reset()
    wall = WallClockRobot(sim)
    policy = SlowPolicy()

    def observe():
        state = wall.read_state()
        return {"q": state.q, "qd": state.qd, "ee_poses": wall.ee_poses()}, None

    runner = ThreadedRunner(robot, WholeBodyController(robot), wall, policy, observe, latency_ms=150.0)
    t0 = time.perf_counter()
    report = runner.run(n_chunks=4, timeout_s=60.0)
    elapsed = time.perf_counter() - t0
    assert report.chunks == 4
    # the simulation kept to the wall clock (it never ran ahead of it)
    assert report.ticks * wall.servo_dt <= elapsed + wall.servo_dt
    # while the policy slept the servo thread went on commanding: at least half the ticks passed
    assert all(ticks >= 0.5 * THINK_S / wall.servo_dt for ticks in report.policy_ticks)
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
