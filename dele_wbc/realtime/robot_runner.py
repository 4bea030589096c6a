"""``ThreadedRunner``: asynchronous execution on a wall clock, behind ``RobotInterface``.

Two threads share one robot:

- the **servo thread** commands the active trajectory every servo period
  (``robot.advance()`` paces it: a hardware driver waits for its next cycle,
  :class:`WallClockRobot` for the wall clock). Per tick it reads one reference,
  ``(trajectory, start_tick)``, which the planner replaces as a whole (a Python
  attribute assignment is atomic), so it never waits for the policy, the
  controller or the retimer. A trajectory that ends before its successor
  arrives holds its last waypoint at rest: those ticks are the robot's **idle**
  time;
- the **planner**, the thread that calls :meth:`ThreadedRunner.run` (so the policy's
  and the observation's thread-bound resources, a GL context, stay where they were made),
  waits for the request tick (``r`` steps before the
  active chunk's ``n_exec``-step window ends, ``r`` the delay it expects),
  takes the observation and the prefix, asks the policy, and plans and retimes
  the rows after the delay, re-anchored at the state the active trajectory
  reaches at its switch tick (:mod:`~dele_wbc.realtime.join`), from that
  state's velocity. A trajectory that is posted after its switch tick has
  passed is dropped (``late``) and the next request made at once, with the
  delay it took; one whose switch lies past the active trajectory's end starts
  from that end, at rest, as soon as it comes.

The expected delay starts at ``latency_ms`` and follows the measured request
times (their maximum so far, plus one step of margin). The servo thread runs
with Python's thread switch interval lowered (restored afterwards), so that the
planner's Python code cannot hold it off for a whole default interval.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..actions import ActionChunk, ActionSpec, ChunkPrefix
from ..errors import DeleWbcError
from ..execution import MujocoRobot
from ..retiming import retime
from ..state import RobotState
from .join import JoinFigures, prefix_at, reanchor
from .latency import delay_steps

__all__ = ["RunReport", "ThreadedRunner", "WallClockRobot"]


class WallClockRobot:
    """A :class:`~dele_wbc.execution.MujocoRobot` whose ``advance`` waits for the wall clock:
    physics step k ends no earlier than ``k * servo_dt`` after the first. Every call holds
    ``lock`` (the observation's reads take it too), the wait does not."""

    def __init__(self, sim: MujocoRobot) -> None:
        self.sim = sim
        self.servo_dt = sim.servo_dt
        self.lock = threading.Lock()
        self.steps = 0
        self.late_steps = 0  # steps that ended more than one period behind the clock
        self._t0: float | None = None

    def read_state(self) -> RobotState:
        with self.lock:
            return self.sim.read_state()

    def ee_poses(self) -> np.ndarray:
        with self.lock:
            return self.sim.ee_poses()

    def command(self, q, qd, qdd=None) -> None:
        with self.lock:
            self.sim.command(q, qd, qdd)

    def command_gripper(self, bits) -> None:
        with self.lock:
            self.sim.command_gripper(bits)

    def read_scene(self, bodies: tuple[str, ...]):
        with self.lock:
            return self.sim.read_scene(bodies)

    def advance(self) -> None:
        with self.lock:
            self.sim.advance()
        now = time.perf_counter()
        if self._t0 is None:
            self._t0 = now - self.servo_dt
        self.steps += 1
        due = self._t0 + self.steps * self.servo_dt
        if now > due + self.servo_dt:
            self.late_steps += 1
        elif now < due:
            time.sleep(due - now)


@dataclass
class RunReport:
    """What a threaded run did.

    Attributes:
        ticks: servo ticks commanded.
        idle_ticks: ticks after the first chunk's start spent at rest at a trajectory's
            end, waiting for the next.
        startup_ticks: ticks before the first chunk arrived.
        chunks: trajectories switched in; ``late``: those dropped for arriving late.
        request_ms: per request, the wall-clock time of policy, controller and retimer.
        joins: the jumps at every switch.
        qd_cmd, qdd_cmd: (ticks, n) commanded joint velocities and accelerations.
        switch_ticks: the tick at which each switch happened.
        policy_ticks: per request, the servo ticks that passed while the policy ran.
        faults: requests whose chunk, plan or retiming failed (the active trajectory ran on).
    """

    ticks: int = 0
    idle_ticks: int = 0
    startup_ticks: int = 0
    chunks: int = 0
    late: int = 0
    request_ms: list[float] = field(default_factory=list)
    joins: list[JoinFigures] = field(default_factory=list)
    qd_cmd: list[np.ndarray] = field(default_factory=list)
    qdd_cmd: list[np.ndarray] = field(default_factory=list)
    switch_ticks: list[int] = field(default_factory=list)
    policy_ticks: list[int] = field(default_factory=list)
    faults: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class _Active:
    trajectory: object
    start_tick: int
    targets: np.ndarray  # (rows, 2, 4, 4) world targets of waypoints 1..
    gripper: np.ndarray
    from_rest: bool = False  # starts where the robot rests: on time whenever it comes


class ThreadedRunner:
    """Run ``policy`` on ``robot`` asynchronously on the wall clock; see the module docstring.

    Args:
        robot_model: the robot's model (its limits retime the plans).
        controller: a ``WholeBodyController``.
        robot: a ``RobotInterface`` whose ``advance`` keeps the servo period.
        policy: a ``ChunkPolicy`` (``act_with_prefix`` used when it has it).
        observe: ``(obs, info)`` now (called in the thread of :meth:`run`); ``info`` is the
            privileged state an expert reads, None for a learned policy.
        action_spec, horizon, n_exec, action_rate: as for the chunk pipeline.
        latency_ms: the delay expected before any request was measured.
    """

    def __init__(
        self,
        robot_model,
        controller,
        robot,
        policy,
        observe: Callable[[], tuple[dict, dict | None]],
        *,
        action_spec: ActionSpec | None = None,
        horizon: int = 60,
        n_exec: int = 15,
        action_rate: float = 30.0,
        latency_ms: float = 100.0,
    ) -> None:
        self.robot_model = robot_model
        self.controller = controller
        self.robot = robot
        self.policy = policy
        self.observe = observe
        self.action_spec = action_spec or ActionSpec()
        self.horizon = horizon
        self.n_exec = n_exec
        self.action_rate = float(action_rate)
        self._expected_ms = float(latency_ms)
        self._active: _Active | None = None
        self._pending: _Active | None = None
        self._tick = 0
        self._stop = threading.Event()
        self._error: BaseException | None = None
        self.report = RunReport()

    # ------------------------------------------------------------------ running

    def run(self, n_chunks: int, timeout_s: float = 120.0) -> RunReport:
        """Run until ``n_chunks`` trajectories have switched in (or ``timeout_s``); the report.

        Raises:
            DeleWbcError: a thread failed (its exception is the cause).
        """
        interval = sys.getswitchinterval()
        sys.setswitchinterval(min(interval, 2e-4))
        servo = threading.Thread(target=self._guard, args=(self._servo,), name="servo", daemon=True)
        try:
            servo.start()
            self._guard(self._planner, n_chunks, time.perf_counter() + timeout_s)
        finally:
            self._stop.set()
            servo.join(5.0)
            sys.setswitchinterval(interval)
        if self._error is not None:
            raise DeleWbcError(f"the threaded runner failed: {self._error}") from self._error
        return self.report

    def _guard(self, body, *args) -> None:
        try:
            body(*args)
        except BaseException as exc:  # reported by run()
            self._error = exc
            self._stop.set()

    def _servo(self) -> None:
        report, robot = self.report, self.robot
        nq = self.robot_model.nq
        zero = np.zeros(nq)
        hold_q = robot.read_state().q
        last_bits = None
        while not self._stop.is_set():
            tick = self._tick + 1
            pending = self._pending
            if pending is not None and tick >= pending.start_tick:
                self._pending = None
                if tick == pending.start_tick or pending.from_rest:
                    old = self._active
                    self._active = pending
                    report.chunks += 1
                    report.switch_ticks.append(tick)
                    if old is not None:
                        t_old = (tick - old.start_tick) * robot.servo_dt
                        report.joins.append(
                            JoinFigures.between(
                                _state(old.trajectory, t_old), _state(pending.trajectory, 0.0), self.robot_model.limits
                            )
                        )
                else:
                    report.late += 1
            active = self._active
            if active is None:
                robot.command(hold_q, zero)
                q, qd, qdd = hold_q, zero, zero
                report.startup_ticks += 1
            else:
                t = (tick - active.start_tick) * robot.servo_dt
                q, qd, qdd = _state(active.trajectory, t)
                if t > active.trajectory.duration:
                    report.idle_ticks += 1
                bits = np.asarray(active.trajectory.gripper_at(t))
                if last_bits is None or np.any(bits != last_bits):
                    robot.command_gripper(bits)
                    last_bits = bits
                robot.command(q, qd, qdd)
            report.qd_cmd.append(np.asarray(qd).copy())
            report.qdd_cmd.append(np.asarray(qdd).copy())
            robot.advance()
            self._tick = tick
            report.ticks = tick

    def _wait_for(self, tick: int) -> bool:
        while self._tick < tick:
            if self._stop.is_set():
                return False
            time.sleep(0.25 * self.robot.servo_dt)
        return True

    def _planner(self, n_chunks: int, deadline: float) -> None:
        report = self.report
        dt = self.robot.servo_dt
        request_tick = 0
        while report.chunks < n_chunks and not self._stop.is_set() and time.perf_counter() < deadline:
            if not self._wait_for(request_tick):
                return
            active = self._active
            obs, info = self.observe()
            measured = self.robot.read_state()
            anchor = self.controller.anchor(measured)
            t0 = time.perf_counter()
            tick0 = self._tick
            if active is None:  # the first chunk: the robot waits at rest
                delay, switch_tick, prefix = 0, None, ChunkPrefix.empty()
            else:
                t_req = (tick0 - active.start_tick) * dt
                reached = int(np.searchsorted(active.trajectory.waypoint_times[1:], t_req, side="right"))
                rows = len(active.targets)
                # the rows the old trajectory still runs, leaving the new chunk one at least
                delay = min(delay_steps(self._expected_ms, self.action_rate) + 1, rows - reached, self.horizon - 1)
                switch_wp = min(reached + delay, active.trajectory.horizon)
                t_switch = float(active.trajectory.waypoint_times[switch_wp])
                if t_switch >= active.trajectory.duration:  # it will have come to rest: start from there
                    switch_tick, t_switch = None, active.trajectory.duration
                else:
                    switch_tick = active.start_tick + int(np.ceil(t_switch / dt))
                    t_switch = (switch_tick - active.start_tick) * dt
                prefix = prefix_at(active.targets[reached:], active.gripper[reached:], anchor, self.action_spec, delay)
            act = getattr(self.policy, "act_with_prefix", None)
            raw = act(obs, info, prefix) if callable(act) and active is not None else self.policy.act(obs, info)
            report.policy_ticks.append(self._tick - tick0)
            try:  # a bad chunk, plan or retiming: the active trajectory runs on, and the next request comes now
                chunk = raw if isinstance(raw, ActionChunk) else ActionChunk.from_array(raw, self.action_spec)
                targets = chunk.to_targets(anchor)[delay:]
                gripper = np.asarray(chunk.gripper[delay:])
                if active is None:
                    start, v0, planned = measured, None, chunk
                else:
                    q_s, qd_s, _ = _state(active.trajectory, t_switch)
                    start = RobotState(
                        q=q_s, qd=qd_s, gripper=measured.gripper, time=measured.time, robot=measured.robot
                    )
                    planned = reanchor(targets, gripper, self.controller.anchor(start), chunk.spec)
                    v0 = qd_s
                plan = self.controller.plan(planned, start, self._read_scene())
                trajectory = retime(plan, self.robot_model.limits, self.action_rate, start_velocity=v0)
            except DeleWbcError as exc:
                report.faults.append(f"{type(exc).__name__}: {exc}")
                request_tick = self._tick
                continue
            wall_ms = 1e3 * (time.perf_counter() - t0)
            report.request_ms.append(wall_ms)
            self._expected_ms = max(self._expected_ms, wall_ms)
            start_tick = self._tick + 1 if switch_tick is None else switch_tick
            late_before = report.late
            self._pending = _Active(trajectory, start_tick, targets, gripper, from_rest=switch_tick is None)
            if not self._wait_for(start_tick + 1):
                return
            if report.late > late_before:  # dropped: request again now, expecting the delay it took
                request_tick = self._tick
                continue
            window = min(self.n_exec, trajectory.horizon)
            lead = min(window, delay_steps(self._expected_ms, self.action_rate) + 1)
            request_tick = start_tick + int(round(trajectory.waypoint_times[window - lead] / dt))

    def _read_scene(self):
        bodies = getattr(self.controller, "tracked_bodies", ())
        read_scene = getattr(self.robot, "read_scene", None)
        return read_scene(bodies) if bodies and read_scene is not None else None


def _state(trajectory, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(q, qd, qdd)`` at ``t``; past the end, the end at rest."""
    q, qd = trajectory.sample(t)
    return q, qd, trajectory.sample_qdd(t)
