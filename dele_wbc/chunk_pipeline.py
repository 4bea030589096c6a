"""``ChunkPipeline``: one action chunk from the policy's numbers to executed joint motion.

The robot-level loop that every task environment runs, and that knows no task:

1. **validate**: ``ActionChunk.from_array(action, action_spec)`` (an ``ActionChunk``
   passes through); a chunk that fails raises ``ActionError``, and the pipeline
   **holds** instead (zero deltas, the current gripper bits) with ``fault`` set;
2. **plan**: ``controller.plan(chunk, state, scene)``, one QP per waypoint from
   the measured state, the controller's moving obstacles where the robot
   interface's ``read_scene`` measures them (when it has one);
3. **retime**: TOPP-RA under the robot's limits, starting from the previous
   chunk's end velocity, ``qd(0) = qd_end(previous)``, so consecutive chunks join
   with continuous commanded joint velocity (zero after a reset or a hold);
4. **execute**: the first ``n = min(n_exec, H)`` action steps of the trajectory
   (``trajectory.cut(n)``), at the physics rate, calling ``on_step(t, bits)``
   after every physics step with the gripper bits commanded at that step.

A planning or retiming failure (a ``DeleWbcError``) never ends the control loop
either: the robot holds its measured posture for the chunk's nominal ``n /
action_rate`` s, and the next chunk starts from rest. ``run`` returns a
:class:`ChunkOutcome` with the fault, the latency figures and the plan's summary.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._fields import InstanceOf, Integer, Real, check_value, fail
from .actions import ActionChunk, ActionSpec
from .errors import ActionError, DeleWbcError
from .execution import RobotInterface, execute
from .retiming import retime
from .robot import RobotModel
from .state import ScenePoses

__all__ = ["ChunkOutcome", "ChunkPipeline", "Latency", "OnStep", "OnWaypoint", "check_chunking"]

OnStep = Callable[[float, np.ndarray], bool]
"""``on_step(t, gripper_bits) -> stop``: ``t`` [s] since the chunk's start, the (2,) int8
bits commanded at that physics step; True stops the chunk there."""

OnWaypoint = Callable[[int, np.ndarray, np.ndarray], None]
"""``on_waypoint(k, target_poses (2, 4, 4), gripper_command (2,))``: the trajectory has
reached action step k's waypoint (k = 0 at the chunk's start)."""


class Latency(Mapping[str, float]):
    """Wall-clock figures of one chunk [ms], read like a dict (``latency["controller_ms"]``).

    Two ``Latency`` objects compare equal when they time the same stages: the values
    are measurements of the machine, not state of the simulation, and differ from
    run to run; a seeded rerun of an episode is the same episode (gymnasium's
    determinism check compares ``info`` with ``==``).
    """

    def __init__(self, values: Mapping[str, float]) -> None:
        self._values = {str(k): float(v) for k, v in values.items()}

    def __getitem__(self, key: str) -> float:
        return self._values[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Latency) and self._values.keys() == other._values.keys()

    __hash__ = None

    def __repr__(self) -> str:
        return f"Latency({self._values})"


@dataclass(frozen=True)
class ChunkOutcome:
    """What running one chunk did.

    Attributes:
        fault: why the chunk was held instead of executed (rejected by validation, or
            a plan that failed), None when it ran.
        latency: ``controller_ms``, ``retiming_ms`` (0 when the plan failed) and
            ``physics_ms`` (execution, callbacks included) [ms].
        plan: the controller's ``Plan.summary()`` (one line), None when there was no plan.
        plan_reached: whether every waypoint reached its target, None without a plan.
        stopped: ``on_step`` returned True and ended the chunk early.
        physics_steps: physics steps executed.
        end_velocity: (nq,) joint velocity the next chunk's retiming starts from.
        gripper_bits: (2,) int8 gripper bits commanded at the chunk's end.
    """

    fault: str | None
    latency: Latency
    plan: str | None
    plan_reached: bool | None
    stopped: bool
    physics_steps: int
    end_velocity: np.ndarray = field(repr=False)
    gripper_bits: np.ndarray


def check_chunking(
    action_spec: ActionSpec, horizon: int, n_exec: int, action_rate: float
) -> tuple[ActionSpec, int, int, float]:
    """The chunking arguments of a pipeline, checked: ``1 <= n_exec <= horizon <=
    action_spec.max_horizon`` and ``action_rate > 0``; ConfigError names the argument
    (``ChunkPipeline.<argument> = value``) and what it allows."""
    action_spec = check_value("ChunkPipeline.action_spec", action_spec, InstanceOf(ActionSpec))
    horizon = check_value("ChunkPipeline.horizon", horizon, Integer(1))
    n_exec = check_value("ChunkPipeline.n_exec", n_exec, Integer(1))
    if horizon > action_spec.max_horizon:
        raise fail("ChunkPipeline.horizon", horizon, f"exceeds action_spec.max_horizon = {action_spec.max_horizon}")
    if n_exec > horizon:
        raise fail("ChunkPipeline.n_exec", n_exec, f"exceeds horizon = {horizon}")
    action_rate = check_value("ChunkPipeline.action_rate", action_rate, Real(0.0, open_low=True, unit="Hz"))
    return action_spec, horizon, n_exec, action_rate


class ChunkPipeline:
    """Validate, plan, retime and execute action chunks on one robot; see the module docstring.

    Args:
        robot: the robot's model (its limits retime the plans).
        controller: a ``WholeBodyController`` (``plan``, ``anchor``); an attribute, so an
            environment may swap it (new obstacles) and keep the pipeline.
        sim: a ``RobotInterface`` (``MujocoRobot`` in simulation); an attribute too.
        action_spec: how raw chunks are validated.
        horizon: H, the steps of a chunk (a held chunk has H steps), at most
            ``action_spec.max_horizon``.
        n_exec: action steps executed per chunk, ``1 <= n_exec <= horizon``.
        action_rate: action steps per second [Hz].

    Raises:
        ConfigError: a bad ``horizon``, ``n_exec``, ``action_rate`` or ``action_spec``, named
            ``ChunkPipeline.<argument> = value`` with what it allows.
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
    ) -> None:
        action_spec, horizon, n_exec, action_rate = check_chunking(action_spec, horizon, n_exec, action_rate)
        self.robot = robot
        self.controller = controller
        self.sim = sim
        self.action_spec = action_spec
        self.horizon = horizon
        self.n_exec = n_exec
        self.action_rate = action_rate
        self.reset()

    def reset(self) -> None:
        """A new episode: the robot at rest, both grippers commanded open."""
        self._carry = np.zeros(self.robot.nq)
        self._bits = np.zeros(2, dtype=np.int8)

    @property
    def carry_velocity(self) -> np.ndarray:
        """(nq,) the joint velocity the next chunk's retiming starts from (a copy)."""
        return self._carry.copy()

    @property
    def gripper_bits(self) -> np.ndarray:
        """(2,) int8 gripper bits commanded at the end of the last chunk (a copy)."""
        return self._bits.copy()

    def run(self, action: Any, on_step: OnStep | None = None, on_waypoint: OnWaypoint | None = None) -> ChunkOutcome:
        """Run one chunk; see the module docstring. Never raises for a bad chunk or plan."""
        fault = None
        try:
            chunk = action if isinstance(action, ActionChunk) else ActionChunk.from_array(action, self.action_spec)
        except ActionError as exc:
            fault = f"rejected chunk, holding: {exc}"
            chunk = self._hold_chunk()
        state = self.sim.read_state()
        latency = {"controller_ms": 0.0, "retiming_ms": 0.0, "physics_ms": 0.0}
        n_steps = min(self.n_exec, chunk.horizon)
        try:
            t0 = time.perf_counter()
            plan = self.controller.plan(chunk, state, self._read_scene())
            t1 = time.perf_counter()
            trajectory = retime(plan, self.robot.limits, self.action_rate, start_velocity=self._carry)
            t2 = time.perf_counter()
            latency["controller_ms"], latency["retiming_ms"] = 1e3 * (t1 - t0), 1e3 * (t2 - t1)
            trajectory = trajectory.cut(n_steps)
        except DeleWbcError as exc:  # never let a bad plan end the control loop
            fault = f"planning failed, holding: {exc}"
            plan, trajectory = None, None
        t3 = time.perf_counter()
        waypoints = None
        if on_waypoint is not None:
            if trajectory is None:  # the hold: the chunk-start pose at nominal times
                chunk = self._hold_chunk()
                times = np.arange(n_steps) / self.action_rate
            else:
                times = trajectory.waypoint_times[:n_steps]
            waypoints = _Waypoints(chunk.to_targets(self.controller.anchor(state)), chunk.gripper, times, on_waypoint)
            waypoints.reach(0.0)  # step 0: the state at chunk start
        if trajectory is None:
            stopped, steps = self._hold(state, n_steps / self.action_rate, on_step, waypoints)
            self._carry = np.zeros(self.robot.nq)
        else:
            self._bits = np.asarray(trajectory.gripper_at(trajectory.duration), dtype=np.int8)
            stopped, steps = self._execute(trajectory, on_step, waypoints)
            self._carry = np.asarray(trajectory.end_velocity, dtype=float).copy()
        latency["physics_ms"] = 1e3 * (time.perf_counter() - t3)
        return ChunkOutcome(
            fault=fault,
            latency=Latency(latency),
            plan=None if plan is None else plan.summary(),
            plan_reached=None if plan is None else bool(plan.all_reached),
            stopped=stopped,
            physics_steps=steps,
            end_velocity=self._carry.copy(),
            gripper_bits=self._bits.copy(),
        )

    # ------------------------------------------------------------------ internals

    def _read_scene(self) -> ScenePoses | None:
        """The measured poses of the controller's moving obstacles, when it has some
        and the robot interface measures the scene (``read_scene``)."""
        bodies = getattr(self.controller, "tracked_bodies", ())
        read_scene = getattr(self.sim, "read_scene", None)
        return read_scene(bodies) if bodies and read_scene is not None else None

    def _hold_chunk(self) -> ActionChunk:
        return ActionChunk.hold(self.horizon, gripper=tuple(int(b) for b in self._bits))

    def _execute(self, trajectory, on_step: OnStep | None, waypoints: _Waypoints | None) -> tuple[bool, int]:
        counter = {"steps": 0, "stopped": False}

        def step(t: float) -> bool:
            counter["steps"] += 1
            if waypoints is not None:
                waypoints.reach(t)
            if on_step is None:
                return False
            # the bits execute() commanded at this step: the trajectory's at t
            bits = np.asarray(trajectory.gripper_at(t), dtype=np.int8)
            counter["stopped"] = bool(on_step(t, bits))
            return counter["stopped"]

        execute(self.sim, trajectory, on_step=step)
        return counter["stopped"], counter["steps"]

    def _hold(self, state, duration: float, on_step: OnStep | None, waypoints: _Waypoints | None) -> tuple[bool, int]:
        """Hold the measured posture at zero velocity; the grippers keep their last command."""
        dt = self.sim.servo_dt
        zero = np.zeros(self.robot.nq)
        n = int(round(duration / dt))
        for i in range(n):
            self.sim.command(state.q, zero)
            self.sim.advance()
            t = (i + 1) * dt
            if waypoints is not None:
                waypoints.reach(t)
            if on_step is not None and on_step(t, self._bits.copy()):
                return True, i + 1
        return False, n


@dataclass
class _Waypoints:
    """Calls ``on_waypoint`` once for each action step whose waypoint time has come."""

    targets: np.ndarray  # (H, 2, 4, 4)
    bits: np.ndarray  # (H, 2)
    times: np.ndarray  # (n,)
    on_waypoint: OnWaypoint
    k: int = 0

    def reach(self, t: float) -> None:
        while self.k < len(self.times) and t >= self.times[self.k] - 1e-9:
            self.on_waypoint(self.k, self.targets[self.k].copy(), np.array(self.bits[self.k]))
            self.k += 1
