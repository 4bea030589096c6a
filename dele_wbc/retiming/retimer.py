r"""``retime``: a chunk's joint waypoints to a :class:`~dele_wbc.retiming.Trajectory`.

The steps, in order: validate the input; clip the start velocity; merge holds
and place the knots (:mod:`~dele_wbc.retiming.path`); build the spline and ask
TOPP-RA for the path velocity (:mod:`~dele_wbc.retiming.toppra_stage`), with the
start velocity carried as below; fall back where TOPP-RA fails or collapses;
scale time and size the start blend until the dense check passes
(:mod:`~dele_wbc.retiming.fit`).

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

Whatever part of ``v0`` the path does not carry is removed by the start blend
(:mod:`~dele_wbc.retiming.blend`).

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
is set. A result still far slower than nominal (a collapse: TOPP-RA's forward
pass can let the path velocity collapse on a rough path) is compared with the
fallback, and the faster one is kept. ``retime`` raises only
:class:`~dele_wbc.errors.RetimingError`, for malformed input, never for a TOPP-RA
failure.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import CubicSpline

from ..errors import RetimingError, RobotDescriptionError
from ..limits import JointLimits
from ..plan import Plan
from .config import RetimingConfig
from .fit import fit, uniform_scale
from .path import path_steps, step_grid, timing_nodes, trapezoid
from .toppra_stage import SplinePath, joint_constraints, start_feasible, toppra_profile
from .trajectory import Trajectory

__all__ = ["retime"]

# sd^2 bound at an interior stop. Exactly 0 makes the seidel solver's one-step
# problem degenerate (the controllable set comes out NaN about half the time).
_STOP_X = 1e-10
# A TOPP-RA result this many times slower than nominal is compared with the fallback.
_COLLAPSE_FACTOR = 3.0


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
        The trajectory (see the package docstring, :mod:`dele_wbc.retiming`, for what it guarantees).

    Raises:
        RetimingError: malformed input (shapes, names, non-finite values). A
            TOPP-RA failure is not an error: it yields ``fallback=True``.
    """
    config = RetimingConfig() if config is None else config
    q, limits, rate, v0, gripper, g0 = _validate(plan, limits, action_rate, start_velocity, initial_gripper)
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

    steps = path_steps(q, config.dedup_tolerance, config.dwell_min_steps, rate)
    kept, hold, dwells, knot_step = steps.kept, steps.hold, steps.dwells, steps.knot_step
    m = len(kept)
    fallback = False

    if m == 1:
        # Nothing moves: hold the configuration for the nominal duration.
        coeffs = np.zeros((1, 4, n))
        coeffs[0, 3] = q[0]
        knots = np.array([0.0, 1.0 / rate])
        nodes = (np.array([0.0, nominal]), np.zeros(2), np.zeros(2), np.zeros(1), np.array([0]))
    else:
        knots = knot_step / rate
        grid, boundary = step_grid(knot_step, dwells, config.gridpoints_per_step, rate)
        dwell = np.zeros(len(grid))
        dwell[boundary[knot_step]] = np.where(dwells, hold, 0) / rate
        x_max = np.ones(len(grid))
        x_max[dwell > 0] = _STOP_X
        x_max[-1] = 0.0
        moving_start = x_max[0] == 1.0
        constraints = joint_constraints(
            np.ascontiguousarray(vmax).tobytes(),
            np.ascontiguousarray(amax * (1.0 - config.grid_margin)).tobytes(),
        )
        waypoints = q[kept]
        sd = None
        spline = None
        try:
            spline = CubicSpline(knots, waypoints, bc_type="natural")
            plain = SplinePath(spline)
            tangent = spline.c[2, 0]  # q'(0) of the plain spline
            along = float(np.dot(v0, tangent)) if v0 is not None and moving_start else 0.0
            if along > 0:
                # (1) Keep the robot's direction and the plan's path speed: the spline
                # starts with tangent v0 / sigma and sd(0) = sigma, so qd(0) = v0.
                sigma = min(1.0, float(np.dot(v0, v0)) / along)
                bent = SplinePath(CubicSpline(knots, waypoints, bc_type=((1, v0 / sigma), "natural")))
                q2_start = 2.0 * bent.spline.c[1, 0] * sigma**2
                if start_feasible(q2_start, v0 / sigma, amax * (1.0 - config.grid_margin)):
                    sd = toppra_profile(bent, grid, x_max, sigma, constraints, True)
                    if sd is not None:
                        spline = bent.spline
            if sd is None:
                # (2) The plain spline; start velocity along its tangent, the rest by a blend.
                sigma = float(np.clip(along / float(np.dot(tangent, tangent) or 1.0), 0.0, 1.0))
                spline = plain.spline
                sd = toppra_profile(plain, grid, x_max, sigma, constraints, sigma > 0)
        except Exception:  # a TOPP-RA failure must never stop the control loop
            sd = None
            spline = None
        if spline is None:
            spline = CubicSpline(knots, waypoints, bc_type="natural")
        coeffs = np.ascontiguousarray(spline.c.transpose(1, 0, 2))
        if sd is not None:
            nodes = timing_nodes(grid, sd, dwell)
            # TOPP-RA's forward pass can collapse the path velocity on a rough path
            # (tens of seconds for a 2 s chunk). Nominal path time plus dwells is
            # what sd = 1 would take; far above it, compare with the fallback.
            if nodes[0][-1] > _COLLAPSE_FACTOR * (knots[-1] + dwell.sum()):
                slow = timing_nodes(grid, trapezoid(grid, x_max, rate), dwell)
                estimate = slow[0][-1] * uniform_scale(knots, coeffs, slow, vmax, amax)
                if estimate < nodes[0][-1]:
                    sd = None
        if sd is None:
            # (3) Fallback: trapezoidal path velocity (rest at stops), scaled by fit.
            fallback = True
            nodes = timing_nodes(grid, trapezoid(grid, x_max, rate), dwell)

    profile, k, rv, ra = fit(knots, coeffs, nodes, v0, vmax, amax, nominal, config)

    # Waypoint k: when the path reaches its grid point, plus its place in a dwell.
    arrival = nodes[0][nodes[4]]
    waypoint_times = k * (arrival[boundary[steps.waypoint_step] if m > 1 else 0] + steps.waypoint_wait)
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
