r"""The path: which waypoints are knots, the TOPP-RA grid on it, and a path velocity as time.

**Path.** A waypoint within ``dedup_tolerance`` (max-norm) of the last kept one
is merged into it; a run of merged waypoints is a *hold*. A hold of at least
``dwell_min_steps`` steps, or one at the end, is a *dwell*: the trajectory stops
on the waypoint and waits the hold's nominal duration, so the merged waypoints
(and gripper events on them) keep their nominal spacing. A shorter hold (a
repeated action) is *spread*: the motion to the next waypoint takes its time,
and a merged waypoint's time is its nominal place along that motion (its
gripper bit fires there; the robot has moved on from it by less than a step).
Each kept waypoint gets as path parameter its nominal time k / action_rate with
the dwells taken out, and a natural cubic spline ``q(s)`` runs through them
(:func:`path_steps`).

**Grid.** TOPP-RA's grid has ``gridpoints_per_step`` intervals per step, aligned
with the waypoints: the spline's ``q''`` is then linear inside each interval and
the acceleration overshoot between grid points stays near 1 % (misaligned grids
of similar size gave 7-15 %). Steps next to a stop get a finer grid
(:func:`step_grid`).

**Timing.** A path velocity ``sd`` on the grid becomes time with ``sd^2`` linear
in s between grid points (constant ``sdd``), dwells inserted as waits
(:func:`timing_nodes`). The fallback's path velocity is a trapezoid
(:func:`trapezoid`): 0 at the start and at stops, ramping to 1 over a step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PathSteps", "deduplicate", "path_steps", "step_grid", "timing_nodes", "trapezoid"]

# Grid intervals of a step next to a stop (see step_grid).
_STOP_REFINE = 4


def deduplicate(q: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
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


@dataclass(frozen=True, eq=False)
class PathSteps:
    """Where each waypoint sits on the path (the module docstring's holds and dwells).

    Attributes:
        kept: (m,) indices of the kept waypoints (the spline's knots).
        hold: (m,) merged waypoints after each kept one.
        dwells: (m,) the kept waypoint is a dwell (stop and wait there).
        knot_step: (m,) path parameter of each knot, in action steps (dwells taken out).
        waypoint_step: (H + 1,) step boundary at which each waypoint is reached.
        waypoint_wait: (H + 1,) time after that arrival at which it is reached
            (its place in a dwell) [s].
    """

    kept: np.ndarray
    hold: np.ndarray
    dwells: np.ndarray
    knot_step: np.ndarray
    waypoint_step: np.ndarray
    waypoint_wait: np.ndarray


def path_steps(q: np.ndarray, tol: float, dwell_min_steps: int, rate: float) -> PathSteps:
    """Merge repeated waypoints into holds; classify each hold as a dwell or spread."""
    horizon = q.shape[0] - 1
    kept, owner = deduplicate(q, tol)
    m = len(kept)
    hold = np.bincount(owner, minlength=m) - 1  # merged waypoints after each kept one
    # A long hold, or one at the end, is a dwell: stop there and wait. A short one
    # (a repeated action) is spread: the motion to the next waypoint takes its time.
    dwells = (hold >= dwell_min_steps) | ((hold > 0) & (np.arange(m) == m - 1))
    knot_step = np.concatenate([[0], np.cumsum(1 + np.where(dwells, 0, hold))[:-1]])
    offset = np.arange(horizon + 1) - kept[owner]  # place of each waypoint in its hold
    waypoint_step = knot_step[owner] + np.where(dwells[owner], 0, offset)
    waypoint_wait = np.where(dwells[owner], offset, 0) / rate
    return PathSteps(kept, hold, dwells, knot_step, waypoint_step, waypoint_wait)


def step_grid(knot_step: np.ndarray, dwells: np.ndarray, per_step: int, rate: float) -> tuple[np.ndarray, np.ndarray]:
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


def timing_nodes(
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


def trapezoid(grid: np.ndarray, x_max: np.ndarray, rate: float) -> np.ndarray:
    """The fallback's path velocity: 0 at stops (and the start), ramping to 1 over a step."""
    stops = np.concatenate([[0.0], grid[x_max < 1.0]])
    dist = np.min(np.abs(grid[:, None] - stops[None, :]), axis=1)
    return np.minimum(1.0, np.sqrt(rate * dist))
