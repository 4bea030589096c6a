"""``AsyncChunkPipeline``: chunks switched in while the robot moves, in simulated time.

The asynchronous counterpart of :class:`~dele_wbc.chunk_pipeline.ChunkPipeline`
(validation, plan, retiming and execution are the same steps). One
:meth:`~AsyncChunkPipeline.run` takes the chunk requested at the last
observation and

1. plans it: with delay ``d > 0`` the chunk's rows after the first ``d`` (their
   targets, from the observation's anchor) are re-anchored at the state ``S``
   the running trajectory reaches at the switch (:mod:`~dele_wbc.realtime.join`), planned from ``S`` (commanded joint
   positions, the velocity the next retiming starts from) and retimed from
   ``qd(S)``; with ``d = 0`` the switch is at the observation and the chunk is
   planned from the measured state, exactly as the synchronous pipeline does;
2. executes the running trajectory's last ``d`` action steps (what the robot
   does while the chunk is computed), then switches in the new trajectory;
3. draws the next delay ``d'`` (:class:`~dele_wbc.realtime.latency.LatencyStream`)
   and executes the new trajectory until ``r`` steps of its ``n_exec``-step
   window remain (``r = d'`` by default), where it takes the next observation and
   returns the :class:`~dele_wbc.actions.ChunkPrefix` for the next request.

The new trajectory is cut at its switch waypoint ``n_exec - r + d'``, so at the
switch the new trajectory starts where the old one ends, ``q_new(0) = q_old(T)``,
``qd_new(0) = qd_old(T)`` (the retimer's start velocity). The simulation runs
sequentially: a delay only decides where the switch is, and a run depends on
nothing but the seed (the measured latency mode aside). With every delay 0 the
record is the synchronous pipeline's, physics step for physics step.

A chunk that fails validation is replaced by a hold (the pose reached at the
switch); a plan that fails holds the switch posture at zero velocity, as the
synchronous pipeline does. Neither ends the control loop.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..actions import ActionChunk, ActionSpec, ChunkAnchor, ChunkPrefix
from ..chunk_pipeline import ChunkOutcome, Latency, OnStep, check_chunking
from ..errors import ActionError, DeleWbcError
from ..execution import RobotInterface
from ..retiming import retime
from ..robot import RobotModel
from ..state import RobotState
from .config import AsyncExecution
from .join import JoinFigures, prefix_at, reanchor
from .latency import LatencyStream

__all__ = ["AsyncChunkPipeline", "AsyncOutcome"]


@dataclass(frozen=True)
class AsyncOutcome(ChunkOutcome):
    """A :class:`~dele_wbc.chunk_pipeline.ChunkOutcome` and the join it made.

    Attributes:
        delay_steps: ``d``, the steps the previous trajectory ran after the observation.
        switch_step: physics steps of this run before the switch (the delay's).
        join: the jumps at the switch, None for the first chunk of an episode.
        prefix: what the next request is told (None when the run stopped).
    """

    delay_steps: int = 0
    switch_step: int = 0
    join: JoinFigures | None = None
    prefix: ChunkPrefix | None = None


class _Hold:
    """A posture held at rest for ``rows`` action steps (the stand-in for a failed plan)."""

    def __init__(self, q: np.ndarray, rows: int, action_rate: float, bits: np.ndarray) -> None:
        self.q = np.asarray(q, dtype=float).copy()
        self.action_rate = float(action_rate)
        self.waypoint_times = np.arange(rows + 1) / action_rate
        self.duration = float(self.waypoint_times[-1])
        self.horizon = rows
        self.bits = np.asarray(bits, dtype=np.int8).copy()
        self.end_velocity = np.zeros_like(self.q)

    def cut(self, rows: int) -> _Hold:
        return _Hold(self.q, rows, self.action_rate, self.bits)

    def state_at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        zero = np.zeros_like(self.q)
        return self.q.copy(), zero, zero


def _state_at(trajectory, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(q, qd, qdd)`` of a trajectory (or a hold) at ``t``."""
    if isinstance(trajectory, _Hold):
        return trajectory.state_at(t)
    q, qd = trajectory.sample(t)
    return q, qd, trajectory.sample_qdd(t)


class _Run:
    """One trajectory on the robot, physics step by physics step, commanded as
    :func:`~dele_wbc.execution.execute` commands it (a hold as the synchronous
    pipeline holds); it can pause at any step and go on later."""

    def __init__(self, sim: RobotInterface, trajectory) -> None:
        self.sim = sim
        self.trajectory = trajectory
        dt = sim.servo_dt
        self.hold = isinstance(trajectory, _Hold)
        self.n = int(round(trajectory.duration / dt)) if self.hold else max(1, int(round(trajectory.duration / dt)))
        self.times = np.arange(1, self.n + 1) * dt
        if not self.hold:
            self.q, self.qd = trajectory.sample(self.times)
            self.qdd = trajectory.sample_qdd(self.times)
        self.i = 0
        self._last_bits = None

    def step_of(self, waypoint: int) -> int:
        """The physics step at which waypoint ``waypoint`` is reached (the run's end for the last)."""
        if waypoint >= self.trajectory.horizon:
            return self.n
        return min(self.n, int(round(self.trajectory.waypoint_times[waypoint] / self.sim.servo_dt)))

    def run_to(self, stop: int, on_step: OnStep | None) -> bool:
        """Execute up to physics step ``stop``; True when ``on_step`` stopped it."""
        sim = self.sim
        zero = None
        while self.i < stop:
            i = self.i
            t = float(self.times[i])
            if self.hold:
                zero = np.zeros_like(self.trajectory.q) if zero is None else zero
                sim.command(self.trajectory.q, zero)
                bits = self.trajectory.bits.copy()
            else:
                bits = np.asarray(self.trajectory.gripper_at(self.times[i]))
                if self._last_bits is None or np.any(bits != self._last_bits):
                    sim.command_gripper(bits)
                    self._last_bits = bits
                sim.command(self.q[i], self.qd[i], self.qdd[i])
            sim.advance()
            self.i += 1
            if on_step is not None and on_step(t, np.asarray(bits, dtype=np.int8)):
                return True
        return False


@dataclass
class _Current:
    """The trajectory that runs, what it realises and where it will be left."""

    run: _Run
    targets: np.ndarray  # (rows, 2, 4, 4) world targets of the trajectory's waypoints 1..
    gripper: np.ndarray  # (rows, 2)
    request_waypoint: int


class AsyncChunkPipeline:
    """Validate, plan, retime and execute chunks asynchronously; see the module docstring.

    Args:
        robot, controller, sim, action_spec, horizon, n_exec, action_rate: as for
            :class:`~dele_wbc.chunk_pipeline.ChunkPipeline`.
        execution: the request point and the latency model.
        seed: the latency stream's seed (:meth:`reset` takes the episode's).

    Raises:
        ConfigError: a bad argument (``ChunkPipeline``'s), or an ``execution`` whose
            delays do not fit the chunks (:meth:`AsyncExecution.check`).
    """

    def __init__(
        self,
        robot: RobotModel,
        controller,
        sim: RobotInterface,
        *,
        action_spec: ActionSpec,
        horizon: int,
        n_exec: int,
        action_rate: float,
        execution: AsyncExecution,
        seed: int = 0,
    ) -> None:
        action_spec, horizon, n_exec, action_rate = check_chunking(action_spec, horizon, n_exec, action_rate)
        execution.check(n_exec, horizon, action_rate)
        self.robot = robot
        self.controller = controller
        self.sim = sim
        self.action_spec = action_spec
        self.horizon = horizon
        self.n_exec = n_exec
        self.action_rate = float(action_rate)
        self.execution = execution
        self.reset(seed)

    def reset(self, seed: int = 0) -> None:
        """A new episode: at rest, grippers open, the latency stream seeded with ``seed``."""
        self._carry = np.zeros(self.robot.nq)
        self._bits = np.zeros(2, dtype=np.int8)
        self._stream = LatencyStream(self.execution.latency, seed, self.action_rate)
        self._current: _Current | None = None
        self._request: tuple[ChunkAnchor, ChunkPrefix] | None = None
        self._policy_ms = 0.0

    def note_policy_time(self, ms: float) -> None:
        """The wall-clock time the policy took for the chunk about to run (the measured mode's)."""
        self._policy_ms = float(ms)

    @property
    def carry_velocity(self) -> np.ndarray:
        """(nq,) the joint velocity the next chunk's retiming starts from (a copy)."""
        return self._carry.copy()

    @property
    def gripper_bits(self) -> np.ndarray:
        """(2,) int8 gripper bits commanded at the last switch (a copy)."""
        return self._bits.copy()

    def run(self, action, on_step: OnStep | None = None) -> AsyncOutcome:
        """Run one chunk; see the module docstring. Never raises for a bad chunk or plan."""
        fault = None
        try:
            chunk = action if isinstance(action, ActionChunk) else ActionChunk.from_array(action, self.action_spec)
        except ActionError as exc:
            fault, chunk = f"rejected chunk, holding: {exc}", None
        current, request = self._current, self._request
        delay = request[1].delay if request is not None else 0
        measured = self.sim.read_state()
        if current is None or delay == 0:  # the switch is now: as the synchronous pipeline plans
            start = measured
            planned = chunk if chunk is not None else ActionChunk.hold(self.horizon, gripper=tuple(self._bits))
            targets = planned.to_targets(self.controller.anchor(start))
            gripper = np.asarray(planned.gripper)
            old_end = None if current is None else _state_at(current.run.trajectory, current.run.trajectory.duration)
        else:
            old_end = _state_at(current.run.trajectory, current.run.trajectory.duration)
            start = RobotState(
                q=old_end[0], qd=old_end[1], gripper=measured.gripper, time=measured.time, robot=measured.robot
            )
            switch_anchor = self.controller.anchor(start)
            if chunk is not None and chunk.horizon <= delay:
                fault, chunk = f"rejected chunk, holding: {chunk.horizon} steps cannot follow a delay of {delay}", None
            if chunk is None:
                rows = self.horizon - delay
                targets = np.broadcast_to(np.asarray(switch_anchor.ee_poses), (rows, 2, 4, 4)).copy()
                gripper = np.broadcast_to(self._bits, (rows, 2)).copy()
                planned = ActionChunk.hold(rows, gripper=tuple(self._bits), spec=self.action_spec)
            else:
                targets = chunk.to_targets(request[0])[delay:]  # what the policy asked for
                gripper = np.asarray(chunk.gripper[delay:])
                planned = reanchor(targets, gripper, switch_anchor, chunk.spec)
        latency = {"controller_ms": 0.0, "retiming_ms": 0.0, "physics_ms": 0.0}
        plan = None
        try:
            t0 = time.perf_counter()
            plan = self.controller.plan(planned, start, self._read_scene())
            t1 = time.perf_counter()
            trajectory = retime(plan, self.robot.limits, self.action_rate, start_velocity=self._carry)
            t2 = time.perf_counter()
            latency["controller_ms"], latency["retiming_ms"] = 1e3 * (t1 - t0), 1e3 * (t2 - t1)
        except DeleWbcError as exc:  # never let a bad plan end the control loop
            fault = f"planning failed, holding: {exc}"
            plan = None
            trajectory = _Hold(start.q, planned.horizon, self.action_rate, self._bits)
            targets = np.broadcast_to(np.asarray(self.controller.anchor(start).ee_poses), targets.shape).copy()
        t3 = time.perf_counter()
        wall_ms = self._policy_ms + latency["controller_ms"] + latency["retiming_ms"]
        self._policy_ms = 0.0
        next_delay, request_waypoint, switch_waypoint = self._schedule(trajectory.horizon, wall_ms)
        trajectory = trajectory.cut(switch_waypoint)
        stopped, steps, switch_step = False, 0, 0
        if current is not None and delay > 0:  # the old trajectory's last d steps
            before = current.run.i
            stopped = current.run.run_to(current.run.n, on_step)
            steps = switch_step = current.run.i - before
        join = None
        prefix = None
        if not stopped:
            new_start = _state_at(trajectory, 0.0)
            join = None if old_end is None else JoinFigures.between(old_end, new_start, self.robot.limits)
            run = _Run(self.sim, trajectory)
            self._bits = (
                trajectory.bits.copy()
                if isinstance(trajectory, _Hold)
                else np.asarray(trajectory.gripper_at(trajectory.duration), dtype=np.int8)
            )
            self._carry = np.asarray(trajectory.end_velocity, dtype=float).copy()
            self._current = _Current(run, targets, gripper, request_waypoint)
            stopped = run.run_to(run.step_of(request_waypoint), on_step)
            steps += run.i
            if not stopped:
                prefix = self._take_request(next_delay)
        latency["physics_ms"] = 1e3 * (time.perf_counter() - t3)
        return AsyncOutcome(
            fault=fault,
            latency=Latency(latency),
            plan=None if plan is None else plan.summary(),
            plan_reached=None if plan is None else bool(plan.all_reached),
            stopped=stopped,
            physics_steps=steps,
            end_velocity=self._carry.copy(),
            gripper_bits=self._bits.copy(),
            delay_steps=delay,
            switch_step=switch_step,
            join=join,
            prefix=prefix,
        )

    # ------------------------------------------------------------------ internals

    def _schedule(self, rows: int, wall_ms: float) -> tuple[int, int, int]:
        """``(d', request waypoint, switch waypoint)`` of the trajectory just planned (``rows``
        action steps): the request ``r`` steps before its window ends, the switch ``d'`` after."""
        r = self.execution.request_steps
        d = self._stream.next_steps(wall_ms)
        cap = self.n_exec if r is None else min(self.n_exec, (self.horizon - self.n_exec + r) // 2)
        d = min(d, cap)  # the measured mode's delays are unbounded
        request = max(0, self.n_exec - (d if r is None else r))
        switch = min(rows, request + d)
        request = min(request, switch)
        return switch - request, request, max(1, switch)

    def _take_request(self, delay: int) -> ChunkPrefix:
        """The observation's anchor and the prefix of the rows the trajectory has not reached."""
        current = self._current
        anchor = self.controller.anchor(self.sim.read_state())
        w = current.request_waypoint
        prefix = prefix_at(current.targets[w:], current.gripper[w:], anchor, self.action_spec, delay)
        self._request = (anchor, prefix)
        return prefix

    def _read_scene(self):
        bodies = getattr(self.controller, "tracked_bodies", ())
        read_scene = getattr(self.sim, "read_scene", None)
        return read_scene(bodies) if bodies and read_scene is not None else None
