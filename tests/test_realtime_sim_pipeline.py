"""``AsyncChunkPipeline`` on the bare robot: d = 0 is the synchronous pipeline, a late chunk
joins from the executed pose and velocity, the switch and the prefix lie where they should."""

from __future__ import annotations

import numpy as np
import pytest
from float_helpers import float_tol

import dele_wbc.realtime.sim_pipeline as sim_pipeline
from dele_wbc.actions import ActionChunk, ActionSpec
from dele_wbc.chunk_pipeline import ChunkPipeline
from dele_wbc.controller import WholeBodyController
from dele_wbc.errors import ConfigError
from dele_wbc.execution import MujocoRobot
from dele_wbc.realtime import AsyncChunkPipeline, AsyncExecution, LatencyModel

RATE = 30.0
N_EXEC = 15
RETIMER_TERMS = 32
"""Rounded operations between the start velocity handed to the retimer and the trajectory's
velocity at t = 0 (the tangent v0 / sigma, the path speed sigma, the cubic's derivative and the
start blend's, each a few products and sums)."""


class RecordingRobot:
    """A MujocoRobot that records every command it is given."""

    def __init__(self, sim: MujocoRobot):
        self.sim = sim
        self.servo_dt = sim.servo_dt
        self.commands: list[tuple] = []

    def read_state(self):
        return self.sim.read_state()

    def ee_poses(self):
        return self.sim.ee_poses()

    def command(self, q, qd, qdd=None):
        self.commands.append(("joint", np.array(q), np.array(qd), None if qdd is None else np.array(qdd)))
        self.sim.command(q, qd, qdd)

    def command_gripper(self, bits):
        self.commands.append(("gripper", np.array(bits)))
        self.sim.command_gripper(bits)

    def advance(self):
        self.sim.advance()


@pytest.fixture(scope="module")
def controller(robot):
    return WholeBodyController(robot)


def moving_chunk(speed: float = 0.004, close: bool = False) -> np.ndarray:
    a = np.zeros((60, 14))
    a[:, 7] = speed  # the right hand forward 4 mm per step
    a[:, 9] = 0.5 * speed  # and up
    if close:
        a[20:, 13] = 1.0
    return a


def make(robot, controller, latency: LatencyModel | None, seed: int = 0):
    sim = MujocoRobot(robot)
    sim.reset()
    rec = RecordingRobot(sim)
    options = dict(action_spec=ActionSpec(), horizon=60, n_exec=N_EXEC, action_rate=RATE)
    if latency is None:
        return ChunkPipeline(robot, controller, rec, **options), rec
    return AsyncChunkPipeline(robot, controller, rec, **options, execution=AsyncExecution(latency), seed=seed), rec


def assert_same_commands(a: list, b: list) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x[0] == y[0]
        for u, v in zip(x[1:], y[1:], strict=True):
            if u is None or v is None:
                assert u is None and v is None
            else:
                np.testing.assert_array_equal(u, v)


def test_zero_delay_reproduces_the_synchronous_pipeline_command_for_command(robot, controller):
    bad = np.full((60, 14), np.nan)
    chunks = [moving_chunk(close=True), moving_chunk(-0.003), bad, moving_chunk()]
    (sync, sync_rec), (lazy, lazy_rec) = make(robot, controller, None), make(robot, controller, LatencyModel(0.0))
    for chunk in chunks:
        a, b = sync.run(chunk), lazy.run(chunk)
        assert (a.fault, a.plan, a.physics_steps, a.stopped) == (b.fault, b.plan, b.physics_steps, b.stopped)
        np.testing.assert_array_equal(a.end_velocity, b.end_velocity)
        np.testing.assert_array_equal(a.gripper_bits, b.gripper_bits)
        assert b.delay_steps == 0 and b.switch_step == 0 and b.prefix.delay == 0
    assert_same_commands(sync_rec.commands, lazy_rec.commands)
    np.testing.assert_array_equal(sync_rec.sim.data.qpos, lazy_rec.sim.data.qpos)
    np.testing.assert_array_equal(sync_rec.sim.data.qvel, lazy_rec.sim.data.qvel)


def spy_on(monkeypatch, controller):
    """Record every plan's start state and every retimed trajectory."""
    starts, trajectories = [], []
    real_retime, real_plan = sim_pipeline.retime, controller.plan

    def retime(plan, limits, rate, start_velocity=None):
        trajectories.append((np.array(start_velocity), real_retime(plan, limits, rate, start_velocity=start_velocity)))
        return trajectories[-1][1]

    def plan(chunk, state, scene=None):
        starts.append(state)
        return real_plan(chunk, state, scene)

    monkeypatch.setattr(sim_pipeline, "retime", retime)
    monkeypatch.setattr(controller, "plan", plan)
    return starts, trajectories


def test_a_late_chunk_starts_from_the_executed_pose_and_velocity(robot, controller, monkeypatch):
    starts, trajectories = spy_on(monkeypatch, controller)
    pipe, rec = make(robot, controller, LatencyModel(100.0))  # d = 3 steps
    outcomes = [pipe.run(moving_chunk(s)) for s in (0.004, 0.002, -0.002)]
    assert all(o.fault is None for o in outcomes)
    assert [o.delay_steps for o in outcomes] == [0, 3, 3]
    for k in (1, 2):
        old = trajectories[k - 1][1].cut(N_EXEC)  # r = d: every window is n_exec steps
        q_end, qd_end = old.sample(old.duration)
        assert np.linalg.norm(qd_end) > 0.05, "the join is made while moving"
        np.testing.assert_array_equal(starts[k].q, q_end)
        np.testing.assert_array_equal(starts[k].qd, qd_end)
        start_velocity, new = trajectories[k]
        np.testing.assert_array_equal(start_velocity, qd_end)
        q0, qd0 = new.sample(0.0)
        np.testing.assert_allclose(q0, q_end, rtol=0, atol=float_tol(q_end, terms=RETIMER_TERMS))
        np.testing.assert_allclose(qd0, qd_end, rtol=0, atol=float_tol(qd_end, terms=RETIMER_TERMS))
        join = outcomes[k].join
        assert join.velocity_jump <= float_tol(qd_end, terms=RETIMER_TERMS)
        assert join.acceleration_ratio <= 1.0 + 1e-9
    # servo by servo: across each switch the commanded velocity changes by at most a_max dt (x 1.5)
    qd = np.array([c[2] for c in rec.commands if c[0] == "joint"])
    bound = 1.5 * robot.limits.acceleration * rec.servo_dt + float_tol(qd, terms=RETIMER_TERMS)
    assert np.all(np.abs(np.diff(qd, axis=0)) <= bound)


def test_the_switch_comes_d_steps_after_the_observation_and_the_prefix_holds_the_rest(robot, controller, monkeypatch):
    _, trajectories = spy_on(monkeypatch, controller)
    pipe, _ = make(robot, controller, LatencyModel(200.0))  # d = 6 steps
    anchor = controller.anchor(pipe.sim.read_state())
    first = pipe.run(moving_chunk())
    dt = pipe.sim.servo_dt
    times = trajectories[0][1].waypoint_times
    request, switch = N_EXEC - 6, N_EXEC
    assert first.physics_steps == int(round(times[request] / dt))
    prefix = first.prefix
    assert prefix.delay == 6 and prefix.actions.shape == (60 - request, 14)
    observed = controller.anchor(pipe.sim.read_state())
    steps = prefix.actions.reshape(-1, 2, 7)
    again = ActionChunk(deltas=steps[..., :6], gripper=steps[..., 6], spec=ActionSpec()).to_targets(observed)
    asked = ActionChunk.from_array(moving_chunk()).to_targets(anchor)[request:]
    np.testing.assert_allclose(again, asked, rtol=0, atol=float_tol(asked, terms=60 * 24))
    second = pipe.run(moving_chunk())
    assert second.switch_step == int(round(times[switch] / dt)) - int(round(times[request] / dt))


def test_a_rejected_late_chunk_holds_the_pose_reached(robot, controller):
    pipe, _ = make(robot, controller, LatencyModel(100.0))
    pipe.run(moving_chunk())
    held = pipe.run(np.full((60, 14), np.nan))
    assert held.fault.startswith("rejected chunk, holding") and held.join.position_jump == 0.0
    assert held.join.velocity_jump <= float_tol(pipe.carry_velocity, held.end_velocity, 1.0, terms=RETIMER_TERMS)


def test_seeded_delays_vary_from_chunk_to_chunk_and_repeat_with_the_seed(robot, controller):
    latency = LatencyModel(fixed_ms=50.0, jitter_ms=150.0)
    runs = []
    for _ in range(2):
        pipe, rec = make(robot, controller, latency, seed=11)
        delays = [pipe.run(moving_chunk()).delay_steps for _ in range(4)]
        runs.append((delays, rec.commands))
    assert runs[0][0] == runs[1][0] and len(set(runs[0][0][1:])) > 1
    assert_same_commands(runs[0][1], runs[1][1])


def test_a_latency_that_does_not_fit_the_chunks_is_a_config_error(robot, controller):
    with pytest.raises(ConfigError, match=r"^AsyncExecution\.latency = "):
        make(robot, controller, LatencyModel(fixed_ms=600.0))


def test_the_measured_latency_follows_the_requests_wall_clock_time(robot, controller):
    pipe, _ = make(robot, controller, LatencyModel(fixed_ms=10.0, measured=True))
    pipe.note_policy_time(250.0)  # the policy's time for the chunk about to run
    first = pipe.run(moving_chunk())
    # 10 ms + 250 ms + the controller's and the retimer's own: 8 steps at least at 30 Hz
    assert 8 <= first.prefix.delay <= N_EXEC
    pipe.note_policy_time(5_000.0)  # longer than a window: clipped to it
    second = pipe.run(moving_chunk())
    assert second.prefix.delay == N_EXEC and second.fault is None
