r"""The TOPP-RA stage: the fastest path velocity ``sd(s)`` on the grid under the joint limits.

With ``s = s(t)``, ``sd = ds/dt`` and ``sdd = d^2s/dt^2``:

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
The grid (:func:`~dele_wbc.retiming.path.step_grid`) is aligned with the
waypoints, which keeps the acceleration overshoot between grid points near 1 %;
the margin ``m_g`` absorbs it. Steps next to a stop get a finer grid: TOPP-RA's
forward pass sometimes leaves a near-zero path velocity just before a stop,
which one coarse interval turns into seconds.

**TOPP-RA's passes.** The backward pass (controllable sets) and the greedy
forward pass are toppra's own (``ReachabilityAlgorithm.compute_controllable_sets``
and ``compute_parameterization``: the same stage LPs on toppra's seidel solver, the
same safeguards), driven by a lean loop: toppra's per-step array allocations,
NaN checks and logging cost as much as its stage solves. They give toppra's path
velocities to the bit (a test holds them to ``toppra.algorithm.TOPPRA``), in about
half its time, and a refused start reuses the controllable sets instead of
recomputing them. A refusal (an uncontrollable start, tried before the plain
spline or the fallback) is an expected branch and logs nothing: the passes run
without toppra's per-refusal warnings.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy.interpolate import CubicSpline

from .._deferred_imports import defer_pyplot

defer_pyplot()  # toppra imports pyplot at import time, for plotting only

import toppra  # noqa: E402
import toppra.constraint  # noqa: E402
from toppra.constants import MAX_TRIES as TOPPRA_MAX_TRIES  # noqa: E402
from toppra.constants import SMALL as TOPPRA_SMALL  # noqa: E402
from toppra.constants import TINY as TOPPRA_TINY  # noqa: E402
from toppra.constraint.linear_constraint import LinearConstraint  # noqa: E402
from toppra.interpolator import AbstractGeometricPath  # noqa: E402
from toppra.solverwrapper.cy_seidel_solverwrapper import seidelWrapper  # noqa: E402

__all__ = [
    "PathVelocityCap",
    "SplinePath",
    "controllable_sets",
    "forward_pass",
    "joint_constraints",
    "start_feasible",
    "toppra_profile",
]


class SplinePath(AbstractGeometricPath):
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


class PathVelocityCap(LinearConstraint):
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
def joint_constraints(v_bytes: bytes, a_bytes: bytes) -> tuple:
    # Built once per set of limits: toppra formats a string per joint in the
    # constructors, which costs more than a whole TOPP-RA run on 23 joints.
    vmax = np.frombuffer(v_bytes, dtype=float)
    amax = np.frombuffer(a_bytes, dtype=float)
    return (
        toppra.constraint.JointVelocityConstraint(vmax.copy()),
        toppra.constraint.JointAccelerationConstraint(amax.copy()),
    )


def controllable_sets(solver: seidelWrapper) -> np.ndarray | None:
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


def forward_pass(solver: seidelWrapper, K: np.ndarray, x_start: float) -> np.ndarray | None:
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


def toppra_profile(path, grid, x_max, sd_start, constraints, retry_start):
    """TOPP-RA's path velocities sd on the grid, or None. May raise (the caller falls back).

    toppra's seidel stage solver over the joint constraints and the path-velocity
    cap, driven by :func:`controllable_sets` and :func:`forward_pass` (the passes
    of ``toppra.algorithm.TOPPRA``, to the bit; a test holds them to it). If the
    requested start is not controllable and ``retry_start``, it starts as fast as
    TOPP-RA can still control (``sqrt(K[0, 1])``).
    """
    solver = seidelWrapper([*constraints, PathVelocityCap(x_max)], path, grid, solve_lp1d=True)
    solver.setup_solver()
    try:
        K = controllable_sets(solver)
        if K is None:
            return None

        def controllable(sd: float) -> bool:  # toppra's test of the start, with its slack
            return K[0, 0] <= sd**2 + TOPPRA_SMALL and sd**2 <= K[0, 1] + TOPPRA_SMALL

        if not controllable(sd_start) and retry_start and np.isfinite(K[0, 1]):
            sd_start = min(sd_start, math.sqrt(max(float(K[0, 1]), 0.0)))
        if not controllable(sd_start):
            return None
        xs = forward_pass(solver, K, sd_start**2)
    finally:
        solver.close_solver()
    if xs is None or not np.all(np.isfinite(xs)):
        return None
    sd = np.clip(np.sqrt(xs), 0.0, 1.0)
    sd[x_max < 1.0] = 0.0  # stops
    if np.any(sd[:-1] + sd[1:] <= 0):
        return None  # a grid interval that would take forever
    return sd


def start_feasible(q2_start, v0, amax) -> bool:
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
    bounds = np.stack([(-amax[moving] - q2_start[moving]), (amax[moving] - q2_start[moving])]) / v0[moving]
    return float(np.max(np.min(bounds, axis=0))) <= float(np.min(np.max(bounds, axis=0)))
