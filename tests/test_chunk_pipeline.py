"""The chunk pipeline on the bare robot: joins, gripper bits per step, holds, callbacks."""

from __future__ import annotations

import numpy as np
import pytest
from config_helpers import ANY_VALUES, NOTHING_VALID, TYPICAL_BAD, anything, assert_named
from hypothesis import given
from hypothesis import strategies as st

import dele_wbc.chunk_pipeline as pipeline_module
from dele_wbc.actions import ActionSpec
from dele_wbc.chunk_pipeline import ChunkPipeline
from dele_wbc.controller import WholeBodyController
from dele_wbc.errors import ConfigError
from dele_wbc.execution import MujocoRobot

RATE = 30.0


class RecordingRobot:
    """A MujocoRobot that records every commanded velocity and gripper command."""

    def __init__(self, sim: MujocoRobot):
        self.sim = sim
        self.servo_dt = sim.servo_dt
        self.qd_cmd: list[np.ndarray] = []
        self.gripper_cmd: list[tuple[int, np.ndarray]] = []  # (physics step index, bits)
        self.steps = 0

    def read_state(self):
        return self.sim.read_state()

    def ee_poses(self):
        return self.sim.ee_poses()

    def command(self, q, qd, qdd=None):
        self.qd_cmd.append(np.array(qd))
        self.sim.command(q, qd, qdd)

    def command_gripper(self, bits):
        self.gripper_cmd.append((self.steps, np.array(bits)))
        self.sim.command_gripper(bits)

    def advance(self):
        self.steps += 1
        self.sim.advance()


@pytest.fixture(scope="module")
def controller(robot):
    return WholeBodyController(robot)


def make(robot, controller, n_exec=15):
    sim = MujocoRobot(robot)
    sim.reset()
    rec = RecordingRobot(sim)
    pipe = ChunkPipeline(robot, controller, rec, action_spec=ActionSpec(), horizon=60, n_exec=n_exec, action_rate=RATE)
    return pipe, rec


def moving_chunk():
    a = np.zeros((60, 14))
    a[:, 7] = 0.004  # right hand forward 4 mm per step: 0.12 m/s
    a[:, 9] = 0.002  # and up
    return a


def test_consecutive_chunks_join_with_continuous_commanded_velocity(robot, controller, monkeypatch):
    """The end velocity of one chunk is the next retiming's start velocity, so the commanded
    joint velocity does not jump at the boundary (a restart from rest would jump by |qd_end|)."""
    starts, trajectories = [], []
    real_retime = pipeline_module.retime

    def spy(plan, limits, rate, start_velocity=None):
        starts.append(np.array(start_velocity))
        trajectories.append(real_retime(plan, limits, rate, start_velocity=start_velocity))
        return trajectories[-1]

    monkeypatch.setattr(pipeline_module, "retime", spy)
    pipe, rec = make(robot, controller)
    first = pipe.run(moving_chunk())
    n1 = len(rec.qd_cmd)
    second = pipe.run(moving_chunk())
    assert first.fault is None and second.fault is None
    assert np.all(starts[0] == 0.0)  # from rest after the reset
    end1 = trajectories[0].cut(15).end_velocity
    assert np.linalg.norm(end1) > 0.05, "the first chunk ends while moving"
    np.testing.assert_array_equal(starts[1], first.end_velocity)
    np.testing.assert_allclose(first.end_velocity, end1, atol=1e-12)
    # the commanded velocity across the boundary changes by at most a_max dt per joint (x 1.5)
    jump = np.abs(rec.qd_cmd[n1] - rec.qd_cmd[n1 - 1])
    bound = 1.5 * robot.limits.acceleration * rec.servo_dt + 1e-6
    assert np.all(jump <= bound), (jump / bound).max()
    assert np.abs(rec.qd_cmd[n1]).max() > 0.5 * np.abs(end1).max()


def test_a_gripper_bit_that_changes_mid_chunk_is_seen_at_its_step(robot, controller):
    pipe, rec = make(robot, controller, n_exec=30)
    a = moving_chunk()
    a[10:, 13] = 1.0  # the right gripper closes from action step 10
    seen = []
    pipe.run(a, on_step=lambda t, bits: seen.append((t, bits.copy())) or False)
    bits = np.array([b for _, b in seen])
    first = int(np.argmax(bits[:, 1] == 1))
    assert bits[:first, 1].max() == 0 and bits[first:, 1].min() == 1 and np.all(bits[:, 0] == 0)
    # the step the pipeline reports is the step the robot was commanded to close
    step, cmd = next((s, b) for s, b in rec.gripper_cmd if b[1] == 1)
    assert step == first
    # that is when the trajectory reaches waypoint 11: about 11 action steps in, not a chunk later
    t_first = seen[first][0]
    assert 10.5 / RATE <= t_first <= 12.5 / RATE, t_first
    # one call per physics step of the 30 executed action steps (TOPP-RA may slow them a little)
    assert len(seen) == rec.steps and 500 <= len(seen) <= 525


@pytest.mark.parametrize("bad", ["nan", "shape"])
def test_a_rejected_chunk_holds_for_the_nominal_time(robot, controller, bad):
    pipe, rec = make(robot, controller)
    moving = pipe.run(moving_chunk())  # moving, gripper open
    q0 = rec.read_state().q
    a = moving_chunk()
    if bad == "nan":
        a[5, 3] = np.nan
    else:
        a = a[:, :13]
    out = pipe.run(a)
    assert out.fault is not None and out.fault.startswith("rejected chunk, holding")
    assert out.plan is not None  # the hold chunk is planned and executed
    # the hold's targets are the chunk-start poses: the robot brakes from its carried velocity
    # there (at least the nominal 15 steps, longer while it decelerates)
    assert 250 <= out.physics_steps <= 400
    assert np.linalg.norm(rec.read_state().q - q0) < 0.05
    assert np.abs(out.end_velocity).max() < 0.1 * np.abs(moving.end_velocity).max()
    assert np.all(out.gripper_bits == 0)


def test_a_failed_plan_holds_at_rest(robot, controller, monkeypatch):
    from dele_wbc.errors import RetimingError

    def broken(*args, **kwargs):
        raise RetimingError("no timing")

    pipe, rec = make(robot, controller)
    pipe.run(moving_chunk())
    monkeypatch.setattr(pipeline_module, "retime", broken)
    n0 = len(rec.qd_cmd)
    out = pipe.run(moving_chunk())
    assert out.fault == "planning failed, holding: no timing" and out.plan is None
    assert out.physics_steps == round(15 / RATE / rec.servo_dt) == len(rec.qd_cmd) - n0
    assert all(np.all(qd == 0.0) for qd in rec.qd_cmd[n0:])
    assert np.all(out.end_velocity == 0.0) and np.all(pipe.carry_velocity == 0.0)


def test_a_hold_after_a_failed_plan_keeps_the_closed_gripper(robot, controller, monkeypatch):
    """The hold reports the bits commanded before it at every physics step, not the failed
    chunk's (open) bits nor zeros, and the robot is never commanded to open."""
    from dele_wbc.errors import RetimingError

    pipe, rec = make(robot, controller)
    closing = moving_chunk()
    closing[:, 13] = 1.0  # the right gripper closed from the first step
    assert pipe.run(closing).fault is None
    np.testing.assert_array_equal(pipe.gripper_bits, [0, 1])

    def broken(*args, **kwargs):
        raise RetimingError("no timing")

    monkeypatch.setattr(pipeline_module, "retime", broken)
    n_cmd = len(rec.gripper_cmd)
    seen = []
    out = pipe.run(moving_chunk(), on_step=lambda t, bits: seen.append(bits.copy()) or False)  # asks to open
    assert out.fault == "planning failed, holding: no timing"
    assert len(seen) == out.physics_steps == round(15 / RATE / rec.servo_dt)
    assert all(bits.dtype == np.int8 and bits.tolist() == [0, 1] for bits in seen), "the held bit at every step"
    np.testing.assert_array_equal(out.gripper_bits, [0, 1])
    np.testing.assert_array_equal(pipe.gripper_bits, [0, 1])
    assert all(bits[1] == 1 for _, bits in rec.gripper_cmd[n_cmd:]), "never commanded open during the hold"


def test_on_step_stops_and_on_waypoint_sees_every_action_step(robot, controller):
    pipe, rec = make(robot, controller)
    out = pipe.run(moving_chunk(), on_step=lambda t, bits: t >= 0.1)
    assert out.stopped and out.physics_steps == round(0.1 / rec.servo_dt)
    pipe.reset()
    got = []
    out = pipe.run(moving_chunk(), on_waypoint=lambda k, poses, bits: got.append((k, poses, bits)))
    assert [k for k, _, _ in got] == list(range(15))
    assert got[0][1].shape == (2, 4, 4) and got[0][2].shape == (2,)
    # incremental targets: waypoint k's right hand is k + 1 steps of 4 mm ahead of the start
    ahead = got[14][1][1, :3, 3] - got[0][1][1, :3, 3]
    assert np.linalg.norm(ahead) == pytest.approx(14 * np.hypot(0.004, 0.002), rel=0.05)


def test_bad_construction(robot, controller):
    sim = MujocoRobot(robot)
    with pytest.raises(ConfigError, match="n_exec"):
        ChunkPipeline(robot, controller, sim, action_spec=ActionSpec(), horizon=60, n_exec=61, action_rate=RATE)
    with pytest.raises(ConfigError, match="action_rate"):
        ChunkPipeline(robot, controller, sim, action_spec=ActionSpec(), horizon=60, n_exec=15, action_rate=0.0)


PIPELINE_ARGS = {"action_spec": ActionSpec(), "horizon": 60, "n_exec": 15, "action_rate": RATE}


def build_pipeline(robot, controller, name):
    sim = MujocoRobot(robot)
    return lambda value: ChunkPipeline(robot, controller, sim, **{**PIPELINE_ARGS, name: value})


@pytest.mark.parametrize("name", PIPELINE_ARGS)
def test_every_argument_is_checked_and_named(robot, controller, name):
    build = build_pipeline(robot, controller, name)
    assert assert_named(build, "ChunkPipeline", name, NOTHING_VALID)
    for value in TYPICAL_BAD:
        assert_named(build, "ChunkPipeline", name, value)


@ANY_VALUES
@given(name=st.sampled_from(tuple(PIPELINE_ARGS)), value=anything())
def test_any_value_of_any_argument_is_accepted_or_a_config_error_naming_it(robot, controller, name, value):
    assert_named(build_pipeline(robot, controller, name), "ChunkPipeline", name, value)


def test_arguments_keep_their_values(robot, controller):
    sim = MujocoRobot(robot)
    pipeline = ChunkPipeline(
        robot, controller, sim, action_spec=ActionSpec(), horizon=np.int64(60), n_exec=15, action_rate=30
    )
    assert type(pipeline.horizon) is int and pipeline.horizon == 60 and pipeline.n_exec == 15
    assert type(pipeline.action_rate) is float and pipeline.action_rate == 30.0
    with pytest.raises(ConfigError, match=r"^ChunkPipeline\.n_exec = 61 exceeds horizon = 60$"):
        ChunkPipeline(robot, controller, sim, action_spec=ActionSpec(), horizon=60, n_exec=61, action_rate=RATE)
