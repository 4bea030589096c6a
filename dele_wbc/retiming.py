r"""Retiming: a chunk's joint waypoints to a trajectory q(t) under joint limits.

The controller's :class:`~dele_wbc.plan.Plan` is a geometric path, H + 1 joint
waypoints one action step apart. :func:`retime` gives it a timing. The result,
a :class:`Trajectory`:

- passes through every waypoint (exactly, except inside a start blend, below);
- keeps ``|qd_i| <= v_i`` and ``|qdd_i| <= a_i``, checked on a dense time grid
  with a 1 % tolerance;
- is never faster than the policy meant: waypoint k is reached no earlier than
  k / action_rate, so the duration is at least H / action_rate;
- starts with the given joint velocity, so consecutive chunks join with
  continuous q and qd;
- ends at rest on the last waypoint.

**Path.** A waypoint within ``dedup_tolerance`` (max-norm) of the last kept one
is merged into it; a run of merged waypoints is a *hold*. A hold of at least
``dwell_min_steps`` steps, or one at the end, is a *dwell*: the trajectory stops
on the waypoint and waits the hold's nominal duration, so the merged waypoints
(and gripper events on them) keep their nominal spacing. A shorter hold (a
repeated action) is *spread*: the motion to the next waypoint takes its time,
and a merged waypoint's time is its nominal place along that motion (its
gripper bit fires there; the robot has moved on from it by less than a step).
Each kept waypoint gets as path parameter its nominal time k / action_rate with
the dwells taken out, and a natural cubic spline ``q(s)`` runs through them.

**Timing.** With ``s = s(t)``, ``sd = ds/dt`` and ``sdd = d^2s/dt^2``:

.. math::

    \dot q = q'(s)\, sd, \qquad \ddot q = q''(s)\, sd^2 + q'(s)\, sdd.

TOPP-RA (``toppra``'s constraints and seidel stage solver, constant ``sdd``
between grid points) finds the fastest ``sd(s)`` with

.. math::

    |q'_i(s)\, sd| \le v_i, \qquad
    |q''_i(s)\, sd^2 + q'_i(s)\, sdd| \le (1 - m_g)\, a_i, \qquad
    sd \le 1,

with ``sd = 0`` at dwells and at the end. Because ``s`` is nominal time,
``sd = 1`` replays the policy's own timing and TOPP-RA only slows down where a
limit needs it. (Capping ``sd`` rather than stretching the time-optimal profile
uniformly to the nominal duration keeps the policy's timing wherever it is
feasible, and keeps the start velocity, which a uniform stretch would scale.)
The grid has ``gridpoints_per_step`` intervals per step, aligned with the
waypoints: the spline's ``q''`` is then linear inside each interval and the
acceleration overshoot between grid points stays near 1 % (misaligned grids of
similar size gave 7-15 %); the margin ``m_g`` absorbs it. Steps next to a stop
get a finer grid: TOPP-RA's forward pass sometimes leaves a near-zero path
velocity just before a stop, which one coarse interval turns into seconds. A
result still far slower than nominal is compared with the fallback below, and
the faster one is kept.

**Dense check.** The result is sampled at ``check_rate`` and on both sides of
every grid node (vectorised). Where ``|qd|`` or ``|qdd|`` exceeds its limit by
more than ``overshoot_tolerance``, time is scaled uniformly, ``t -> k t``, which
divides velocities by k and accelerations by ``k^2``: ``k = max(r_v, sqrt(r_a))``
for the worst ratios ``r_v, r_a``; then it is checked again.

**Start velocity.** Given the joint velocity ``v0`` at chunk start (measured,
or the previous trajectory's ``cut(n).end_velocity``):

1. The spline starts with tangent ``v0 / sigma`` and TOPP-RA with path velocity
   ``sd(0) = sigma``, so ``qd(0) = v0`` exactly while every waypoint is still
   hit. ``sigma = |v0|^2 / (v0 . q'_plain(0))`` (at most 1) makes the tangent's
   length match the plain spline's, so a chunk that continues the motion (the
   receding-horizon case) keeps its shape and the previous chunk's path speed.
   If TOPP-RA cannot start that fast, it starts as fast as it can control.
2. If the robot moves against the plan, or the bent start is infeasible (the
   robot cannot bend the motion through the first waypoints within its
   acceleration limits), the spline is the plain one and ``sigma`` the
   projection of ``v0`` on its tangent.

Whatever part of ``v0`` the path does not carry, ``dv = v0 - q'(0) sd(0) / k``
(also the small rest a dense-check scaling leaves), is removed by a blend added
on top:

.. math::

    q(t) = q_{path}(t) + dv\, h(t), \qquad
    h(t) = t\,(1 - t/T_b)^2 \ (t < T_b), \quad 0 \text{ after},

``h(0) = 0, h'(0) = 1, h(T_b) = h'(T_b) = 0``, peak ``|h''| = 4 / T_b``, peak offset
``4 T_b |dv| / 27``. ``T_b`` is the shortest of a geometric ladder of candidates
for which path plus blend keep the limits (if none fits, the path is slowed by
1.25 and the search repeats). Waypoints inside ``[0, T_b]`` are passed
approximately (``Trajectory.blend_duration`` says how long). In a continued
motion ``dv`` is zero or tiny; a plan that turns the motion around needs a
blend of about ``4 |dv| / a`` or longer, which is physics, not a defect.

A ``start_velocity`` beyond the (scaled) velocity limits plus the tolerance is
clipped to them (``start_velocity_clipped``): a measured velocity may exceed a
limit by noise, and a trajectory that starts outside its limits cannot respect
them. Up to the tolerance it is taken as it is, so that a previous chunk's end
velocity, which the check let through, joins exactly. ``None`` (or all zeros)
means the chunk starts at rest.

**Fallback.** When TOPP-RA fails (returns ``None``, raises, gives non-finite
values or collapses), the path gets a trapezoidal path-velocity profile (``sd``
ramps over one step from 0 at the start and at stops to 1) scaled uniformly in
time until the dense check passes, plus the start blend; ``Trajectory.fallback``
is set. ``retime`` raises only :class:`~dele_wbc.errors.RetimingError`, for
malformed input, never for a TOPP-RA failure. A refusal (an uncontrollable start,
tried before the plain spline or the fallback) is an expected branch and logs
nothing: the passes below run without toppra's per-refusal warnings.

**TOPP-RA's passes.** The backward pass (controllable sets) and the greedy
forward pass are toppra's own (``ReachabilityAlgorithm.compute_controllable_sets``
and ``compute_parameterization``: the same stage LPs on toppra's seidel solver, the
same safeguards), driven by a lean loop: toppra's per-step array allocations,
NaN checks and logging cost as much as its stage solves. They give toppra's path
velocities to the bit (a test holds them to ``toppra.algorithm.TOPPRA``), in about
half its time, and a refused start reuses the controllable sets instead of
recomputing them.

**Cost** (23 DoF, 61 waypoints, 2 vCPU): about 1.3 ms in TOPP-RA (121 grid points,
toppra's own class takes 2.6 ms) and 1-2 ms around it; see
``benchmarks/bench_retiming.py``.

Not enforced here: joint position limits between waypoints (the spline may
overshoot a waypoint slightly; the blend offsets by up to ``4 T_b |dv| / 27``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from ._deferred_imports import defer_pyplot

defer_pyplot()  # toppra imports pyplot at import time, for plotting only

import toppra  # noqa: E402
import toppra.constraint  # noqa: E402
from scipy.interpolate import CubicSpline  # noqa: E402
from toppra.constants import MAX_TRIES as TOPPRA_MAX_TRIES  # noqa: E402
from toppra.constants import SMALL as TOPPRA_SMALL  # noqa: E402
from toppra.constants import TINY as TOPPRA_TINY  # noqa: E402
from toppra.constraint.linear_constraint import LinearConstraint  # noqa: E402
from toppra.interpolator import AbstractGeometricPath  # noqa: E402
from toppra.solverwrapper.cy_seidel_solverwrapper import seidelWrapper  # noqa: E402

from .errors import ConfigError, RetimingError, RobotDescriptionError  # noqa: E402
from .limits import JointLimits  # noqa: E402
from .plan import Plan  # noqa: E402

__all__ = ["RetimingConfig", "Trajectory", "retime"]

# The dense check scales time at most this many times; every scaling moves the
# trajectory strictly towards feasibility (velocity ~ 1/k, acceleration ~ 1/k^2).
_MAX_FIT_ITERATIONS = 25
# Upper bound on the check-rate samples of one dense check.
_MAX_CHECK_SAMPLES = 8000
# Sample rate of the check after the path's end, where only the start blend moves [Hz].
_REST_CHECK_RATE = 100.0
# Samples inside the blend window on top of the check-rate grid: a short blend
# would otherwise fall between two samples.
_BLEND_SAMPLES = 16
# Start-blend durations tried, as multiples of the shortest possible one.
_BLEND_LADDER = 1.25 ** np.arange(25)
# sd^2 bound at an interior stop. Exactly 0 makes the seidel solver's one-step
# problem degenerate (the controllable set comes out NaN about half the time).
_STOP_X = 1e-10
# Grid intervals of a step next to a stop (see _grid).
_STOP_REFINE = 4
# A TOPP-RA result this many times slower than nominal is compared with the fallback.
_COLLAPSE_FACTOR = 3.0


@dataclass(frozen=True)
class RetimingConfig:
    """Settings of :func:`retime`.

    Attributes:
        gridpoints_per_step: TOPP-RA grid intervals per action step, aligned with
            the waypoints (steps next to a stop get 4; 125 points for H = 60 at 2).
            TOPP-RA's runtime is about linear in it; on a uniform grid of 23 DoF x 61
            waypoints (2 vCPU): 1 -> ~2 ms with ~5 % acceleration overshoot between
            grid points, 2 -> ~3 ms with ~1 %, 3 -> ~4.4 ms with < 1 %.
        velocity_scale: fraction of the joint velocity limits to use, in (0, 1].
        acceleration_scale: fraction of the joint acceleration limits, in (0, 1].
        grid_margin: TOPP-RA sees the acceleration limits shrunk by this fraction,
            because its constraints hold only on the grid; with it the dense check
            rarely has to scale time.
        dedup_tolerance: waypoints closer than this (max-norm, rad or m) to the last
            kept waypoint are merged into it.
        dwell_min_steps: a hold of at least this many merged steps (or any hold at
            the end) is a pause: the trajectory stops on the waypoint and waits the
            hold's nominal duration. A shorter hold (a repeated action, e.g. a 10 Hz
            policy replayed at 30 Hz) is spread: the motion to the next waypoint
            takes its time instead of stopping.
        check_rate: sample rate of the dense limit check [Hz].
        overshoot_tolerance: relative excess over a limit that the dense check
            accepts (0.01 = 1 %).
        servo_rate: default rate of :meth:`Trajectory.servo_samples` [Hz].
    """

    gridpoints_per_step: int = 2
    velocity_scale: float = 1.0
    acceleration_scale: float = 1.0
    grid_margin: float = 0.02
    dedup_tolerance: float = 1e-6
    dwell_min_steps: int = 6
    check_rate: float = 500.0
    overshoot_tolerance: float = 0.01
    servo_rate: float = 500.0

    def __post_init__(self) -> None:
        if not (isinstance(self.gridpoints_per_step, int) and self.gridpoints_per_step >= 1):
            raise ConfigError(
                f"gridpoints_per_step must be an int >= 1, got {self.gridpoints_per_step!r}"
            )
        for name in ("velocity_scale", "acceleration_scale"):
            value = getattr(self, name)
            if not 0.0 < value <= 1.0:
                raise ConfigError(f"{name} must be in (0, 1], got {value!r}")
        if not 0.0 <= self.grid_margin < 0.5:
            raise ConfigError(f"grid_margin must be in [0, 0.5), got {self.grid_margin!r}")
        if not 0.0 <= self.dedup_tolerance < 1.0:
            raise ConfigError(f"dedup_tolerance must be in [0, 1), got {self.dedup_tolerance!r}")
        if not (isinstance(self.dwell_min_steps, int) and self.dwell_min_steps >= 1):
            raise ConfigError(f"dwell_min_steps must be an int >= 1, got {self.dwell_min_steps!r}")
        if not 0.0 <= self.overshoot_tolerance < 0.5:
            raise ConfigError(
                f"overshoot_tolerance must be in [0, 0.5), got {self.overshoot_tolerance!r}"
            )
        for name in ("check_rate", "servo_rate"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"{name} must be positive and finite, got {value!r}")


def _blend_terms(t: np.ndarray, dv: np.ndarray, tb: float):
    """``dv h(t)`` and its first two derivatives for ``0 <= t < T_b``, each (len(t), n)."""
    tw = t[:, None]
    tau = tw / tb
    return (
        dv * (tw * (1.0 - tau) ** 2),
        dv * ((1.0 - tau) * (1.0 - 3.0 * tau)),
        dv * ((6.0 * tau - 4.0) / tb),
    )


@dataclass(frozen=True, eq=False)
class _Profile:
    """``q(t) = spline(s(t)) + dv h(t)``: the numbers behind a Trajectory.

    The timing is piecewise constant-acceleration in s: between nodes i and i+1,
    ``s = s_i + sd_i dt + u_i dt^2 / 2``. A dwell is a pair of nodes with the same
    s and ``sd = 0``. After the last node the path rests on its end.
    """

    knots: np.ndarray  # (m,) spline breakpoints in s
    coeffs: np.ndarray  # (m - 1, 4, n) cubic coefficients per knot interval, highest first
    node_t: np.ndarray  # (L,) non-decreasing times
    node_s: np.ndarray  # (L,)
    node_sd: np.ndarray  # (L,)
    seg_u: np.ndarray  # (L - 1,) path acceleration between nodes
    blend_dv: np.ndarray  # (n,)
    blend_duration: float

    def evaluate(self, t: np.ndarray, order: int = 2, positions: bool = True):
        """``(q, qd)`` (order 1) or ``(q, qd, qdd)`` (order 2) at times ``t`` (1-D).

        Each is (len(t), n); q is None when ``positions`` is False (the dense
        check needs only qd and qdd).
        """
        nt = self.node_t
        i = np.clip(np.searchsorted(nt, t, side="right") - 1, 0, len(nt) - 2)
        dt = t - nt[i]
        u = self.seg_u[i]
        sd0 = self.node_sd[i]
        sd = np.maximum(sd0 + u * dt, 0.0)
        s = np.clip(self.node_s[i] + (sd0 + 0.5 * u * dt) * dt, self.node_s[i], self.node_s[i + 1])
        rest = t >= nt[-1]
        if rest.any():  # after the last node the path rests on its end
            s[rest] = self.node_s[-1]
            sd[rest] = 0.0
            u = np.where(rest, 0.0, u)

        knots = self.knots
        j = np.clip(np.searchsorted(knots, s, side="right") - 1, 0, len(knots) - 2)
        ds = s - knots[j]
        c = self.coeffs[j, :3]  # (len(t), 3, n): the ds^3, ds^2, ds coefficients
        # Chain rule folded into per-sample weights of the cubic's coefficients:
        # qd = q'(s) sd, qdd = q''(s) sd^2 + q'(s) u.
        ds2 = ds * ds
        qd = np.einsum("ti,tin->tn", np.stack([3.0 * sd * ds2, 2.0 * sd * ds, sd], 1), c)
        q = qdd = None
        if positions:
            q = np.einsum("ti,tin->tn", np.stack([ds2 * ds, ds2, ds], 1), c) + self.coeffs[j, 3]
        if order >= 2:
            sd2 = sd * sd
            weights = np.stack([3.0 * u * ds2 + 6.0 * sd2 * ds, 2.0 * u * ds + 2.0 * sd2, u], 1)
            qdd = np.einsum("ti,tin->tn", weights, c)

        tb = self.blend_duration
        w = np.flatnonzero(t < tb) if tb > 0.0 else ()
        if len(w):  # t need not be sorted
            blend_q, blend_qd, blend_qdd = _blend_terms(t[w], self.blend_dv, tb)
            if positions:
                q[w] += blend_q
            qd[w] += blend_qd
            if order >= 2:
                qdd[w] += blend_qdd
        return (q, qd, qdd) if order >= 2 else (q, qd)


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A retimed chunk: joint positions and velocities as functions of time.

    Time 0 is the chunk start. Gripper bit k (``gripper[k]``) is commanded when
    the trajectory reaches waypoint k + 1, at ``waypoint_times[k + 1]``; before
    the first event the gripper is ``initial_gripper``.

    Attributes:
        joint_names: the joints, in the order of every joint array.
        duration: length [s]; after it the trajectory holds its end, at rest.
        nominal_duration: H / action_rate, the policy's own duration.
        waypoint_times: (H + 1,) retimed time of each of the plan's waypoints.
        gripper: (H, 2) gripper bits (left, right), 1 = close.
        initial_gripper: (2,) bits active before the first event.
        fallback: TOPP-RA gave no usable result; the timing is the uniformly
            slowed fallback (limits still respected).
        time_scale: uniform time scale applied after TOPP-RA (1 = none).
        blend_duration: length of the start-velocity blend [s]; waypoints before
            it are passed approximately (0 = none).
        start_velocity: (n,) joint velocity at t = 0 (after clipping).
        start_velocity_clipped: the requested start velocity exceeded the limits
            (plus the check's tolerance) and was clipped.
        peak_velocity_ratio: max |qd_i| / v_i seen by the dense check.
        peak_acceleration_ratio: max |qdd_i| / a_i seen by the dense check.
        servo_rate: default rate of :meth:`servo_samples` [Hz].
    """

    joint_names: tuple[str, ...]
    duration: float
    nominal_duration: float
    waypoint_times: np.ndarray
    gripper: np.ndarray
    initial_gripper: np.ndarray
    fallback: bool
    time_scale: float
    blend_duration: float
    start_velocity: np.ndarray
    start_velocity_clipped: bool
    peak_velocity_ratio: float
    peak_acceleration_ratio: float
    servo_rate: float
    _profile: _Profile = field(repr=False)

    @property
    def horizon(self) -> int:
        """Number of action steps (waypoints minus one)."""
        return len(self.waypoint_times) - 1

    @property
    def gripper_times(self) -> np.ndarray:
        """(H,) time at which each gripper bit is commanded."""
        return self.waypoint_times[1:]

    @property
    def end_velocity(self) -> np.ndarray:
        """(n,) joint velocity at ``duration`` (non-zero for a cut trajectory)."""
        return self._profile.evaluate(np.array([self.duration]), order=1)[1][0]

    def _evaluate(self, t, order: int):
        t_arr = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(t_arr)):
            raise RetimingError("sample times must be finite")
        flat = np.clip(t_arr.reshape(-1), 0.0, self.duration)
        out = self._profile.evaluate(flat, order=order)
        # Past the end the trajectory holds its last configuration at rest.
        after = t_arr.reshape(-1) > self.duration
        out = (out[0],) + tuple(np.where(after[:, None], 0.0, x) for x in out[1:])
        shape = t_arr.shape + (len(self.joint_names),)
        return tuple(x.reshape(shape) for x in out)

    def sample(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(q, qd)`` at time(s) t: (n,) each for a scalar, (len(t), n) for an array.

        t is clamped to [0, duration]; after the end q is the end configuration
        and qd is 0.
        """
        q, qd = self._evaluate(t, order=1)
        return q, qd

    def sample_qdd(self, t: float | np.ndarray) -> np.ndarray:
        """Joint accelerations at time(s) t (0 after the end)."""
        return self._evaluate(t, order=2)[2]

    def servo_samples(self, rate: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(t, q, qd)`` at ``t = k / rate`` for every k with ``t <= duration``."""
        rate = self.servo_rate if rate is None else float(rate)
        if not (math.isfinite(rate) and rate > 0):
            raise RetimingError(f"servo rate must be positive and finite, got {rate!r}")
        count = int(math.floor(self.duration * rate + 1e-9)) + 1
        t = np.arange(count) / rate
        q, qd = self.sample(t)
        return t, q, qd

    def gripper_at(self, t: float | np.ndarray) -> np.ndarray:
        """Gripper bits active at time(s) t: (2,) for a scalar, (len(t), 2) for an array."""
        t_arr = np.asarray(t, dtype=float)
        k = np.searchsorted(self.gripper_times, t_arr.reshape(-1), side="right") - 1
        bits = np.where(
            (k >= 0)[:, None], self.gripper[np.maximum(k, 0)], self.initial_gripper[None, :]
        )
        return bits.reshape(t_arr.shape + (2,))

    def cut(self, n_exec: int) -> Trajectory:
        """The part up to waypoint ``n_exec`` (receding-horizon execution).

        The cut ends at ``waypoint_times[n_exec]``, generally while moving;
        :attr:`end_velocity` is what the next chunk's :func:`retime` takes as
        ``start_velocity``. If the next chunk is late, keep executing the uncut
        trajectory, which comes to rest on its last waypoint.
        """
        if not (isinstance(n_exec, (int, np.integer)) and 1 <= n_exec <= self.horizon):
            raise RetimingError(f"n_exec must be an int in [1, {self.horizon}], got {n_exec!r}")
        n_exec = int(n_exec)
        return dataclasses.replace(
            self,
            duration=float(self.waypoint_times[n_exec]),
            waypoint_times=self.waypoint_times[: n_exec + 1].copy(),
            gripper=self.gripper[:n_exec].copy(),
        )


class _SplinePath(AbstractGeometricPath):
    """A scipy CubicSpline as toppra's geometric path (toppra's own wrapper also
    builds two derivative splines, which costs more than the evaluations)."""

    def __init__(self, spline: CubicSpline):
        self.spline = spline

    def __call__(self, path_positions, order=0):
        return self.spline(path_positions, order)

    @property
    def dof(self) -> int:
        return self.spline.c.shape[2]

    @property
    def path_interval(self) -> np.ndarray:
        return np.array([self.spline.x[0], self.spline.x[-1]])


class _PathVelocityCap(LinearConstraint):
    """``0 <= sd^2 <= x_max(s)`` on the grid: sd <= 1 (not faster than nominal), 0 at stops."""

    def __init__(self, x_max: np.ndarray):
        super().__init__()
        self.x_max = x_max
        self.dof = -1  # toppra only asks the joint constraints for their dof
        self._format_string = "    Path velocity cap\n"

    def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
        xbound = np.zeros((len(gridpoints), 2))
        xbound[:, 1] = self.x_max
        return None, None, None, None, None, None, xbound


@lru_cache(maxsize=16)
def _joint_constraints(v_bytes: bytes, a_bytes: bytes) -> tuple:
    # Built once per set of limits: toppra formats a string per joint in the
    # constructors, which costs more than a whole TOPP-RA run on 23 joints.
    vmax = np.frombuffer(v_bytes, dtype=float)
    amax = np.frombuffer(a_bytes, dtype=float)
    return (
        toppra.constraint.JointVelocityConstraint(vmax.copy()),
        toppra.constraint.JointAccelerationConstraint(amax.copy()),
    )


def _validate(
    plan: Plan, limits: JointLimits, action_rate: float, start_velocity, initial_gripper
) -> tuple[np.ndarray, JointLimits, float, np.ndarray | None, np.ndarray, np.ndarray]:
    names = tuple(plan.joint_names)
    q = np.asarray(plan.q, dtype=float)
    n = len(names)
    if q.ndim != 2 or q.shape[1] != n or q.shape[0] < 2:
        raise RetimingError(f"plan.q has shape {q.shape}, expected (H + 1, {n}) with H >= 1")
    if not np.all(np.isfinite(q)):
        raise RetimingError("plan.q has non-finite waypoints")
    horizon = q.shape[0] - 1
    gripper = np.asarray(plan.gripper)
    if gripper.shape != (horizon, 2):
        raise RetimingError(f"plan.gripper has shape {gripper.shape}, expected ({horizon}, 2)")
    if not isinstance(limits, JointLimits):
        raise RetimingError(f"limits must be a JointLimits, got {type(limits).__name__}")
    if tuple(limits.names) != names:
        try:
            limits = limits.subset(names)
        except RobotDescriptionError as err:
            raise RetimingError(f"limits do not cover the plan's joints: {err}") from err
    try:
        rate = float(action_rate)
    except (TypeError, ValueError) as err:
        raise RetimingError(f"action_rate must be a number, got {action_rate!r}") from err
    if not (math.isfinite(rate) and rate > 0):
        raise RetimingError(f"action_rate must be positive and finite, got {action_rate!r}")
    v0 = None
    if start_velocity is not None:
        v0 = np.asarray(start_velocity, dtype=float)
        if v0.shape != (n,):
            raise RetimingError(f"start_velocity has shape {v0.shape}, expected ({n},)")
        if not np.all(np.isfinite(v0)):
            raise RetimingError("start_velocity is not finite")
    if initial_gripper is None:
        g0 = gripper[0].copy()
    else:
        g0 = np.asarray(initial_gripper)
        if g0.shape != (2,):
            raise RetimingError(f"initial_gripper has shape {g0.shape}, expected (2,)")
    return q, limits, rate, v0, gripper.copy(), g0


def _deduplicate(q: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the kept waypoints, and each waypoint's kept representative."""
    step = np.max(np.abs(np.diff(q, axis=0)), axis=1)
    if np.all(step > tol):  # the usual case: every waypoint moves
        return np.arange(len(q)), np.arange(len(q))
    kept = [0]
    owner = np.zeros(len(q), dtype=int)
    last = q[0]
    # A merge compares with the last *kept* waypoint, so that a slow drift
    # (steps below the tolerance) still produces knots; the loop is over
    # waypoints (61), not samples.
    for k in range(1, len(q)):
        if np.max(np.abs(q[k] - last)) > tol:
            kept.append(k)
            last = q[k]
        owner[k] = len(kept) - 1
    return np.asarray(kept), owner


def _nodes(
    grid: np.ndarray, sd: np.ndarray, dwell: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Constant-acceleration timing of a path-velocity profile, with dwells inserted.

    Returns node times, s, sd, segment accelerations and the arrival node of
    each grid point. Between grid points ``sd^2`` is linear in s, so
    ``dt = 2 ds / (sd_i + sd_{i+1})`` and ``u = (sd_{i+1}^2 - sd_i^2) / (2 ds)``.
    """
    ds = np.diff(grid)
    dt = 2.0 * ds / (sd[:-1] + sd[1:])
    u = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * ds)
    waits = dwell > 0
    arrive = np.concatenate([[0.0], np.cumsum(dt)]) + np.concatenate([[0.0], np.cumsum(dwell)[:-1]])
    rep = 1 + waits.astype(int)
    node_grid = np.repeat(np.arange(len(grid)), rep)
    first = np.concatenate([[0], np.cumsum(rep)[:-1]])
    node_t = np.repeat(arrive, rep)
    node_t[first[waits] + 1] = arrive[waits] + dwell[waits]
    same = node_grid[1:] == node_grid[:-1]  # a dwell: s stands still
    seg_u = np.where(same, 0.0, u[np.minimum(node_grid[:-1], len(u) - 1)])
    return node_t, grid[node_grid], sd[node_grid], seg_u, first


def _check_times(
    duration: float, rate: float, nodes: np.ndarray, horizon: float = 0.0
) -> np.ndarray:
    """The dense check's sample times: the check-rate grid over [0, duration], both
    sides of every node (where the path acceleration jumps, and where the worst
    samples lie), and a coarse grid on to ``horizon``, where the path is at rest
    and only a (smooth) start blend can still move."""
    # A very slow trajectory (a collapsed or heavily scaled one) is checked more
    # coarsely rather than with an unbounded number of samples.
    rate = min(rate, _MAX_CHECK_SAMPLES / max(duration, 1e-9))
    t = np.arange(int(math.floor(duration * rate)) + 1) / rate
    tail = np.arange(duration, horizon, 1.0 / _REST_CHECK_RATE)
    t = np.concatenate([t, [duration], nodes, nodes - 1e-9, tail])
    return np.unique(t[(t >= 0.0) & (t <= max(duration, horizon))])


def _blend_duration(profile, t, qd, qdd, dv, vmax, amax, limit) -> float | None:
    """Shortest start blend that keeps the limits on top of the path, or None.

    Candidates climb a geometric ladder from ``max_i 4 |dv_i| / a_i`` (the blend
    alone at full acceleration). Each is checked exactly on the samples ``t``
    (sorted, from 0) of the path's qd and qdd; its two ends (acceleration
    ``-4 dv / T_b`` at the start, ``2 dv / T_b`` just before the end) are checked
    first, for all candidates at once.
    """
    ladder = float(np.max(4.0 * np.abs(dv) / amax)) * _BLEND_LADDER
    ladder = ladder[ladder <= t[-1]]
    if len(ladder) == 0:
        return None
    _, _, qdd_end = profile.evaluate(ladder * (1.0 - 1e-12), positions=False)
    inv = (dv / amax)[None, :] / ladder[:, None]
    ends_fit = np.all(np.abs(qdd[0] / amax - 4.0 * inv) <= 1.0, axis=1) & np.all(
        np.abs(qdd_end / amax + 2.0 * inv) <= 1.0, axis=1
    )
    for tb in ladder[ends_fit]:
        count = max(int(np.searchsorted(t, tb)), 1)
        _, blend_qd, blend_qdd = _blend_terms(t[:count], dv, tb)
        # Acceleration sized to the limits themselves: the tolerance stays for the
        # path's own overshoot between grid points. The velocity starts at v0,
        # which may use the tolerance.
        if (
            np.max(np.abs(qd[:count] + blend_qd) / vmax) <= limit
            and np.max(np.abs(qdd[:count] + blend_qdd) / amax) <= 1.0
        ):
            return float(tb)
    return None


def _fit(
    knots, coeffs, nodes, v0, vmax, amax, min_duration, config
) -> tuple[_Profile, float, float, float]:
    """Scale time (and size the start blend) until the dense check passes.

    Returns the profile, the time scale k and the peak velocity and
    acceleration ratios.
    """
    node_t, node_s, node_sd, seg_u, _ = nodes
    n = coeffs.shape[2]
    path_duration = float(node_t[-1])
    start_tangent = coeffs[0, 2] * node_sd[0]
    k = max(1.0, min_duration / path_duration) if path_duration > 0 else 1.0
    limit = 1.0 + config.overshoot_tolerance
    rv = ra = math.inf
    profile = None
    for iteration in range(_MAX_FIT_ITERATIONS):
        dv = np.zeros(n) if v0 is None else v0 - start_tangent / k
        profile = _Profile(
            knots, coeffs, node_t * k, node_s, node_sd / k, seg_u / (k * k), np.zeros(n), 0.0
        )
        duration = max(k * path_duration, min_duration)
        blending = bool(np.any(np.abs(dv) > 1e-12))
        # With a blend, sample a few times its shortest length, past the path's end
        # if need be; the blend is added to these path samples afterwards.
        shortest = float(np.max(4.0 * np.abs(dv) / amax)) if blending else 0.0
        t = _check_times(duration, config.check_rate, profile.node_t, 4.0 * shortest)
        _, qd, qdd = profile.evaluate(t, positions=False)
        if blending:
            blend = _blend_duration(profile, t, qd, qdd, dv, vmax, amax, limit)
            if blend is None and iteration < _MAX_FIT_ITERATIONS - 1:
                k *= 1.25  # no room for the blend: slow the path down
                continue
            # On the last try, the longest blend: qd(0) = v0 holds whatever happens.
            blend = blend or shortest * _BLEND_LADDER[-1]
            profile = dataclasses.replace(profile, blend_dv=dv, blend_duration=blend)
            duration = max(duration, blend)
            # Extra samples inside the blend (a short one falls between check
            # samples) and just before its end, where its acceleration stops.
            extra = np.append(np.linspace(0.0, blend, _BLEND_SAMPLES + 1), blend * (1 - 1e-12))
            _, qd_extra, qdd_extra = profile.evaluate(extra, positions=False)
            inside = t < blend
            _, blend_qd, blend_qdd = _blend_terms(t[inside], dv, blend)
            qd[inside] += blend_qd
            qdd[inside] += blend_qdd
        keep = t <= duration
        rv = float(np.max(np.abs(qd[keep]) / vmax))
        ra = float(np.max(np.abs(qdd[keep]) / amax))
        if blending:
            rv = max(rv, float(np.max(np.abs(qd_extra) / vmax)))
            ra = max(ra, float(np.max(np.abs(qdd_extra) / amax)))
        if rv <= limit and ra <= limit:
            break
        # Uniform scaling: qd ~ 1/k, qdd ~ 1/k^2. The minimum step guarantees
        # progress where a blend (whose velocity does not scale) is involved.
        step = 1.001 if iteration < 10 else 1.1
        k *= max(rv, math.sqrt(ra), step)
    return profile, k, rv, ra


def _grid(
    knot_step: np.ndarray, dwells: np.ndarray, per_step: int, rate: float
) -> tuple[np.ndarray, np.ndarray]:
    """TOPP-RA grid aligned with the steps, and the grid index of each step boundary.

    Every step gets ``per_step`` intervals; a step next to a stop (the start,
    the end, a dwell) gets ``_STOP_REFINE``, because TOPP-RA's forward pass can
    leave a near-zero path velocity next to a stop, which a single coarse
    interval turns into seconds.
    """
    steps = int(knot_step[-1])
    stop = np.zeros(steps + 1, dtype=bool)
    stop[[0, steps]] = True
    stop[knot_step[dwells]] = True
    count = np.where(stop[:-1] | stop[1:], max(per_step, _STOP_REFINE), per_step)
    boundary = np.concatenate([[0], np.cumsum(count)])
    step = np.repeat(np.arange(steps), count)
    frac = (np.arange(boundary[-1]) - boundary[step]) / count[step]
    grid = np.concatenate([(step + frac) / rate, [steps / rate]])
    return grid, boundary


def _trapezoid(grid: np.ndarray, x_max: np.ndarray, rate: float) -> np.ndarray:
    """The fallback's path velocity: 0 at stops (and the start), ramping to 1 over a step."""
    stops = np.concatenate([[0.0], grid[x_max < 1.0]])
    dist = np.min(np.abs(grid[:, None] - stops[None, :]), axis=1)
    return np.minimum(1.0, np.sqrt(rate * dist))


def _uniform_scale(knots, coeffs, nodes, vmax, amax) -> float:
    """Time scale that brings a profile within the limits at its nodes (an estimate)."""
    n = coeffs.shape[2]
    profile = _Profile(knots, coeffs, *nodes[:4], np.zeros(n), 0.0)
    t = np.concatenate([nodes[0], nodes[0] + 1e-9])
    _, qd, qdd = profile.evaluate(t, positions=False)
    return max(1.0, float(np.max(np.abs(qd) / vmax)), math.sqrt(float(np.max(np.abs(qdd) / amax))))


def _controllable_sets(solver: seidelWrapper) -> np.ndarray | None:
    """TOPP-RA's backward pass: the controllable sets K[i] = [x_lo, x_hi] of sd^2, ending at rest.

    The loop of ``toppra``'s ``ReachabilityAlgorithm.compute_controllable_sets``
    (two stage LPs per grid point), without its per-step logging and array
    allocations. None where a set comes out NaN.
    """
    n = solver.get_no_stages()
    K = np.zeros((n + 1, 2))
    solve = solver.solve_stagewise_optim
    up, down = np.array([1e-9, -1.0]), np.array([-1e-9, 1.0])
    nan = math.nan
    x_lo = x_hi = 0.0
    for i in range(n - 1, -1, -1):
        x_hi_i = solve(i, None, up, nan, nan, x_lo, x_hi)[1]
        x_lo = max(solve(i, None, down, nan, nan, x_lo, x_hi)[1], 0.0)
        x_hi = x_hi_i
        if math.isnan(x_lo) or math.isnan(x_hi):
            return None
        K[i, 0], K[i, 1] = x_lo, x_hi
    return K


def _forward_pass(solver: seidelWrapper, K: np.ndarray, x_start: float) -> np.ndarray | None:
    """TOPP-RA's forward pass: the greedy sd^2 on the grid from ``x_start``, or None.

    ``toppra``'s ``compute_parameterization`` loop, with its safeguards: a stage LP
    made infeasible by rounding is retried with ``x`` lowered by 0.1 % (at most
    ``MAX_TRIES`` times), and each next ``x`` is pulled slightly inside K.
    """
    n = solver.get_no_stages()
    deltas = solver.get_deltas()
    solve = solver.solve_stagewise_optim
    xs = np.zeros(n + 1)
    xs[0] = x_start
    g = np.array([0.0, -1.0])
    tries = 0
    i = 0
    while i < n:
        x = xs[i]
        g[0] = -2.0 * deltas[i]
        u = solve(i, None, g, x, x, K[i + 1, 0], K[i + 1, 1])[0]
        if math.isnan(u):
            if tries >= TOPPRA_MAX_TRIES:
                return None
            xs[i] = max(x - TOPPRA_TINY, 0.999 * x)
            tries += 1
            continue
        tries = 0
        x_next = x + 2.0 * deltas[i] * u
        x_next = max(x_next - TOPPRA_TINY, 0.9999 * x_next)
        xs[i + 1] = min(K[i + 1, 1], max(K[i + 1, 0], x_next))
        i += 1
    return xs


def _toppra_profile(path, grid, x_max, sd_start, constraints, retry_start):
    """TOPP-RA's path velocities sd on the grid, or None. May raise (the caller falls back).

    toppra's seidel stage solver over the joint constraints and the path-velocity
    cap, driven by :func:`_controllable_sets` and :func:`_forward_pass` (the passes
    of ``toppra.algorithm.TOPPRA``, to the bit; a test holds them to it). If the
    requested start is not controllable and ``retry_start``, it starts as fast as
    TOPP-RA can still control (``sqrt(K[0, 1])``).
    """
    solver = seidelWrapper([*constraints, _PathVelocityCap(x_max)], path, grid, solve_lp1d=True)
    solver.setup_solver()
    try:
        K = _controllable_sets(solver)
        if K is None:
            return None

        def controllable(sd: float) -> bool:  # toppra's test of the start, with its slack
            return K[0, 0] <= sd**2 + TOPPRA_SMALL and sd**2 <= K[0, 1] + TOPPRA_SMALL

        if not controllable(sd_start) and retry_start and np.isfinite(K[0, 1]):
            sd_start = min(sd_start, math.sqrt(max(float(K[0, 1]), 0.0)))
        if not controllable(sd_start):
            return None
        xs = _forward_pass(solver, K, sd_start**2)
    finally:
        solver.close_solver()
    if xs is None or not np.all(np.isfinite(xs)):
        return None
    sd = np.clip(np.sqrt(xs), 0.0, 1.0)
    sd[x_max < 1.0] = 0.0  # stops
    if np.any(sd[:-1] + sd[1:] <= 0):
        return None  # a grid interval that would take forever
    return sd


def _start_feasible(q2_start, v0, amax) -> bool:
    """Is there a path acceleration u with ``|q2_start + v0 u| <= a`` in every joint?

    A necessary condition for TOPP-RA to accept the start (``q2_start`` is
    ``q''(0) sd(0)^2``, ``v0`` the start tangent): checked first because a refused
    start costs TOPP-RA's whole backward pass.
    """
    fixed = v0 == 0
    if np.any(np.abs(q2_start[fixed]) > amax[fixed]):
        return False
    moving = ~fixed
    if not np.any(moving):
        return True
    bounds = (
        np.stack([(-amax[moving] - q2_start[moving]), (amax[moving] - q2_start[moving])])
        / v0[moving]
    )
    return float(np.max(np.min(bounds, axis=0))) <= float(np.min(np.max(bounds, axis=0)))


def retime(
    plan: Plan,
    limits: JointLimits,
    action_rate: float,
    start_velocity: np.ndarray | None = None,
    config: RetimingConfig | None = None,
    initial_gripper: np.ndarray | None = None,
) -> Trajectory:
    """Time-parameterise a plan's joint waypoints under joint velocity and acceleration limits.

    Args:
        plan: the controller's waypoints (H + 1, n) and gripper bits (H, 2).
        limits: joint limits; reordered/subset to ``plan.joint_names``.
        action_rate: the policy's action rate [Hz]; waypoint k is nominally at
            k / action_rate.
        start_velocity: (n,) joint velocity at chunk start (measured, or the
            previous trajectory's ``cut(...).end_velocity``); None = at rest.
            Clipped to the velocity limits plus the check's tolerance.
        config: settings; defaults to ``RetimingConfig()``.
        initial_gripper: (2,) gripper bits before the first event; None = the
            first step's bits.

    Returns:
        The trajectory (see the module docstring for what it guarantees).

    Raises:
        RetimingError: malformed input (shapes, names, non-finite values). A
            TOPP-RA failure is not an error: it yields ``fallback=True``.
    """
    config = RetimingConfig() if config is None else config
    q, limits, rate, v0, gripper, g0 = _validate(
        plan, limits, action_rate, start_velocity, initial_gripper
    )
    n = q.shape[1]
    horizon = q.shape[0] - 1
    nominal = horizon / rate
    vmax = limits.velocity * config.velocity_scale
    amax = limits.acceleration * config.acceleration_scale

    clipped = False
    if v0 is not None:
        # Up to the check's tolerance, so that a previous chunk's end velocity
        # (which the check let through) is taken over exactly.
        vclip = vmax * (1.0 + config.overshoot_tolerance)
        clipped = bool(np.any(np.abs(v0) > vclip))
        v0 = np.clip(v0, -vclip, vclip)
        if not np.any(v0):
            v0 = None

    kept, owner = _deduplicate(q, config.dedup_tolerance)
    m = len(kept)
    hold = np.bincount(owner, minlength=m) - 1  # merged waypoints after each kept one
    # A long hold, or one at the end, is a dwell: stop there and wait. A short one
    # (a repeated action) is spread: the motion to the next waypoint takes its time.
    dwells = (hold >= config.dwell_min_steps) | ((hold > 0) & (np.arange(m) == m - 1))
    knot_step = np.concatenate([[0], np.cumsum(1 + np.where(dwells, 0, hold))[:-1]])
    offset = np.arange(horizon + 1) - kept[owner]  # place of each waypoint in its hold
    waypoint_step = knot_step[owner] + np.where(dwells[owner], 0, offset)
    waypoint_wait = np.where(dwells[owner], offset, 0) / rate
    fallback = False

    if m == 1:
        # Nothing moves: hold the configuration for the nominal duration.
        coeffs = np.zeros((1, 4, n))
        coeffs[0, 3] = q[0]
        knots = np.array([0.0, 1.0 / rate])
        nodes = (np.array([0.0, nominal]), np.zeros(2), np.zeros(2), np.zeros(1), np.array([0]))
    else:
        knots = knot_step / rate
        grid, boundary = _grid(knot_step, dwells, config.gridpoints_per_step, rate)
        dwell = np.zeros(len(grid))
        dwell[boundary[knot_step]] = np.where(dwells, hold, 0) / rate
        x_max = np.ones(len(grid))
        x_max[dwell > 0] = _STOP_X
        x_max[-1] = 0.0
        moving_start = x_max[0] == 1.0
        constraints = _joint_constraints(
            np.ascontiguousarray(vmax).tobytes(),
            np.ascontiguousarray(amax * (1.0 - config.grid_margin)).tobytes(),
        )
        waypoints = q[kept]
        sd = None
        spline = None
        try:
            spline = CubicSpline(knots, waypoints, bc_type="natural")
            plain = _SplinePath(spline)
            tangent = spline.c[2, 0]  # q'(0) of the plain spline
            along = float(np.dot(v0, tangent)) if v0 is not None and moving_start else 0.0
            if along > 0:
                # (1) Keep the robot's direction and the plan's path speed: the spline
                # starts with tangent v0 / sigma and sd(0) = sigma, so qd(0) = v0.
                sigma = min(1.0, float(np.dot(v0, v0)) / along)
                bent = _SplinePath(
                    CubicSpline(knots, waypoints, bc_type=((1, v0 / sigma), "natural"))
                )
                q2_start = 2.0 * bent.spline.c[1, 0] * sigma**2
                if _start_feasible(q2_start, v0 / sigma, amax * (1.0 - config.grid_margin)):
                    sd = _toppra_profile(bent, grid, x_max, sigma, constraints, True)
                    if sd is not None:
                        spline = bent.spline
            if sd is None:
                # (2) The plain spline; start velocity along its tangent, the rest by a blend.
                sigma = float(np.clip(along / float(np.dot(tangent, tangent) or 1.0), 0.0, 1.0))
                spline = plain.spline
                sd = _toppra_profile(plain, grid, x_max, sigma, constraints, sigma > 0)
        except Exception:  # a TOPP-RA failure must never stop the control loop
            sd = None
            spline = None
        if spline is None:
            spline = CubicSpline(knots, waypoints, bc_type="natural")
        coeffs = np.ascontiguousarray(spline.c.transpose(1, 0, 2))
        if sd is not None:
            nodes = _nodes(grid, sd, dwell)
            # TOPP-RA's forward pass can collapse the path velocity on a rough path
            # (tens of seconds for a 2 s chunk). Nominal path time plus dwells is
            # what sd = 1 would take; far above it, compare with the fallback.
            if nodes[0][-1] > _COLLAPSE_FACTOR * (knots[-1] + dwell.sum()):
                slow = _nodes(grid, _trapezoid(grid, x_max, rate), dwell)
                estimate = slow[0][-1] * _uniform_scale(knots, coeffs, slow, vmax, amax)
                if estimate < nodes[0][-1]:
                    sd = None
        if sd is None:
            # (3) Fallback: trapezoidal path velocity (rest at stops), scaled by _fit.
            fallback = True
            nodes = _nodes(grid, _trapezoid(grid, x_max, rate), dwell)

    profile, k, rv, ra = _fit(knots, coeffs, nodes, v0, vmax, amax, nominal, config)

    # Waypoint k: when the path reaches its grid point, plus its place in a dwell.
    arrival = nodes[0][nodes[4]]
    waypoint_times = k * (arrival[boundary[waypoint_step] if m > 1 else 0] + waypoint_wait)
    duration = max(float(profile.node_t[-1]), nominal, profile.blend_duration)
    start = profile.evaluate(np.zeros(1), order=1)[1][0]
    return Trajectory(
        joint_names=tuple(plan.joint_names),
        duration=duration,
        nominal_duration=nominal,
        waypoint_times=waypoint_times,
        gripper=gripper,
        initial_gripper=g0,
        fallback=fallback,
        time_scale=k,
        blend_duration=profile.blend_duration,
        start_velocity=start,
        start_velocity_clipped=clipped,
        peak_velocity_ratio=rv,
        peak_acceleration_ratio=ra,
        servo_rate=config.servo_rate,
        _profile=profile,
    )
