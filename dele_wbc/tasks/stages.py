"""Ordered task stages as data, and the generic monitor that tracks them.

A task is a sequence of K stages (the paper's table of ordered stages), each a
:class:`Stage`: a name, a predicate ``reached(state)`` over the task's state at
one instant, and an optional hold time. The :class:`StageMonitor` is fed the
state after every monitored physics step and keeps:

- the highest stage reached **in order**: stage k is looked at only once stage
  k - 1 is reached, so a later condition met first does not credit a skipped
  stage; several stages may be reached in the same update; the stage never
  decreases;
- hold times: stage k with ``hold_s > 0`` is reached once its predicate has been
  true at every update over ``[t0, t]`` with ``t - t0 >= hold_s``, where ``t0`` is
  the first update of the current run of true values and no earlier than the
  update where stage k - 1 was reached (the clock starts no earlier than its
  predecessor); a false update restarts it;
- unsafe execution: ``unsafe(state)`` is called once per update before any
  predicate; a reason (a string) ends the trial as a failure and that update
  advances no stage;
- the time budget: the trial is truncated at ``t >= budget_s`` without an ending;
- the largest contact force seen, ``force(state)``, reported as ``peak_force``.

Full success is stage K. After an ending (success, unsafe, truncation) the
monitor keeps returning the final status. Times in the status are seconds since
:meth:`StageMonitor.reset`'s ``start_time``. Durations compare with
:data:`TIME_EPS` so that a hold sampled at 2 ms steps ends on the step where it
is complete, not one step later because of rounding.

Progress of a trial is ``stage / K`` (the paper's normalised ordered-stage progress).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from .._fields import InstanceOf, OrNone, Real, Text, TupleOf, check_fields, check_value, checked, fail
from ..errors import DeleWbcError

__all__ = ["TIME_EPS", "MonitorError", "MonitorStatus", "Stage", "StageMonitor"]

S = TypeVar("S")

TIME_EPS = 1e-9
"""Slack [s] on hold durations and the budget, for floating-point sums of time steps."""


class MonitorError(DeleWbcError, ValueError):
    """The monitor was fed inconsistent input (time running backwards, wrong gripper count)."""


@dataclass(frozen=True)
class Stage(Generic[S]):
    """One ordered stage of a task.

    Attributes:
        name: what the stage is, as the paper's table names it ("door open").
        reached: predicate over the task's state at one instant.
        hold_s: how long the predicate must hold continuously [s], >= 0.

    Raises:
        ConfigError: an empty name, a predicate that is not callable, a bad hold time,
            named ``Stage.<field> = value``.
    """

    name: str = checked(Text())
    reached: Callable[[S], bool] = checked(InstanceOf(Callable))
    hold_s: float = checked(Real(0.0, unit="s"), 0.0)

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class MonitorStatus:
    """The monitor's verdict after one update.

    Attributes:
        stage: highest stage reached in order, 0..K.
        stage_times: time each stage 1..K was first reached [s since reset], None if not.
        success: stage K reached (full success).
        unsafe: the trial ended for unsafe execution (a failure).
        unsafe_reason: what was unsafe, None when safe.
        terminated: ``success or unsafe``.
        truncated: the budget ran out without an ending.
        completion_time: time of full success [s since reset], else None.
        progress: ``stage / K``.
        sim_time: time of this update [s since reset].
        peak_force: largest contact force the task reports (``force``) since reset [N].
        stage_names: names of stages 1..K.
    """

    stage: int
    stage_times: tuple[float | None, ...]
    success: bool
    unsafe: bool
    unsafe_reason: str | None
    terminated: bool
    truncated: bool
    completion_time: float | None
    progress: float
    sim_time: float
    peak_force: float
    stage_names: tuple[str, ...] = ()

    @property
    def stage_name(self) -> str:
        """Name of the highest stage reached, ``"none"`` for stage 0."""
        if self.stage == 0:
            return "none"
        return self.stage_names[self.stage - 1] if self.stage_names else f"stage {self.stage}"


class StageMonitor(Generic[S]):
    """Ordered stages, full success, unsafe termination and the budget; see the module docstring.

    Args:
        stages: the K >= 1 stages, in order.
        budget_s: simulated time before truncation [s], > 0.
        unsafe: ``unsafe(state) -> reason | None``; None: nothing is unsafe.
        force: ``force(state) -> N``, the largest contact force at this instant, for
            ``peak_force``; None reports 0.
        on_reset: called by :meth:`reset`, for a task's own memory of the trial (a
            tracker that feeds the predicates).

    Raises:
        ConfigError: no stages, a duplicate name, a bad budget or hook, named
            ``StageMonitor.<argument> = value``.
    """

    def __init__(
        self,
        stages: Sequence[Stage[S]],
        budget_s: float,
        unsafe: Callable[[S], str | None] | None = None,
        force: Callable[[S], float] | None = None,
        on_reset: Callable[[], None] | None = None,
    ) -> None:
        stages = check_value("StageMonitor.stages", stages, TupleOf(InstanceOf(Stage), min_length=1))
        names = [s.name for s in stages]
        if len(set(names)) != len(names):
            raise fail("StageMonitor.stages", names, "holds duplicate stage names")
        budget_s = check_value("StageMonitor.budget_s", budget_s, Real(0.0, open_low=True, unit="s"))
        for name, hook in (("unsafe", unsafe), ("force", force), ("on_reset", on_reset)):
            check_value(f"StageMonitor.{name}", hook, OrNone(InstanceOf(Callable)))
        self.stages = stages
        self.budget_s = budget_s
        self._unsafe = unsafe
        self._force = force
        self._on_reset = on_reset
        self.reset()

    @property
    def stage_names(self) -> tuple[str, ...]:
        """Names of stages 1..K, in order."""
        return tuple(s.name for s in self.stages)

    @property
    def num_stages(self) -> int:
        """K."""
        return len(self.stages)

    @property
    def status(self) -> MonitorStatus:
        """The status after the last update (stage 0 right after a reset)."""
        return self._status

    @property
    def stage(self) -> int:
        """The highest stage reached so far."""
        return self._stage

    def reset(self, start_time: float = 0.0) -> None:
        """Start a trial at simulated time ``start_time`` [s]."""
        if self._on_reset is not None:
            self._on_reset()
        self._start = float(start_time)
        self._last_t = 0.0
        self._stage = 0
        self._times: list[float | None] = [None] * len(self.stages)
        self._since: float | None = None  # start of the next stage's current run of true updates
        self._peak = 0.0
        self._status = self._make_status(0.0, unsafe_reason=None, truncated=False)

    def update(self, sim_time: float, state: Any) -> MonitorStatus:
        """Advance the monitor to ``sim_time`` [s] with the task's ``state`` there.

        Raises:
            MonitorError: time went backwards.
        """
        if self._status.terminated or self._status.truncated:
            return self._status
        t = float(sim_time) - self._start
        if t < self._last_t - TIME_EPS:
            raise MonitorError(
                f"sim_time went backwards ({t + self._start} after "
                f"{self._last_t + self._start}); call reset() for a new trial"
            )
        self._last_t = t
        if self._force is not None:
            self._peak = max(self._peak, float(self._force(state)))
        reason = self._unsafe(state) if self._unsafe is not None else None
        if reason is not None:
            self._status = self._make_status(t, unsafe_reason=str(reason), truncated=False)
            return self._status
        while self._stage < len(self.stages):
            stage = self.stages[self._stage]
            if not stage.reached(state):
                self._since = None
                break
            if self._since is None:
                self._since = t
            if t - self._since < stage.hold_s - TIME_EPS:
                break
            self._stage += 1
            self._times[self._stage - 1] = t
            self._since = None  # the next stage's clock starts now at the earliest
        truncated = self._stage < len(self.stages) and t >= self.budget_s - TIME_EPS
        self._status = self._make_status(t, unsafe_reason=None, truncated=truncated)
        return self._status

    def _make_status(self, t: float, unsafe_reason: str | None, truncated: bool) -> MonitorStatus:
        k = len(self.stages)
        success = self._stage == k
        unsafe = unsafe_reason is not None
        return MonitorStatus(
            stage=self._stage,
            stage_times=tuple(self._times),
            success=success,
            unsafe=unsafe,
            unsafe_reason=unsafe_reason,
            terminated=success or unsafe,
            truncated=truncated,
            completion_time=self._times[-1],
            progress=self._stage / k,
            sim_time=t,
            peak_force=self._peak,
            stage_names=self.stage_names,
        )
