"""The collision pairs' compiled kernels (numba): the broadphase's solid distances, the
step guard's distance and side checks (their use: :mod:`.collision`).

A pair is skipped by :func:`broadphase` when a lower bound on its distance exceeds the
reach: the distance from one geom's solid (box, capsule) to the other's bounding sphere,
both ways (:func:`solid_distance`), never looser than the bounding spheres' gap.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numba import njit

_SPHERE, _CAPSULE, _CYLINDER, _BOX = (
    int(mujoco.mjtGeom.mjGEOM_SPHERE),
    int(mujoco.mjtGeom.mjGEOM_CAPSULE),
    int(mujoco.mjtGeom.mjGEOM_CYLINDER),
    int(mujoco.mjtGeom.mjGEOM_BOX),
)


@njit(cache=True, inline="always")
def solid_distance(kind, size, rbound, xpos, xmat, g, p0, p1, p2):  # pragma: no cover - compiled
    """A lower bound on the distance from the point ``p`` to geom ``g``'s solid.

    Exact for a box (point to oriented box), a capsule (point to segment minus
    radius) and a sphere; a cylinder counts as the capsule that contains it, any
    other shape as its bounding sphere. (Indices, not row views: a view per call
    costs more than the arithmetic.)
    """
    d0, d1, d2 = p0 - xpos[g, 0], p1 - xpos[g, 1], p2 - xpos[g, 2]
    k = kind[g]
    if k == _BOX:
        outside = 0.0
        for j in range(3):  # the point in the box frame: column j of xmat (row-major R)
            excess = abs(xmat[g, j] * d0 + xmat[g, 3 + j] * d1 + xmat[g, 6 + j] * d2) - size[g, j]
            if excess > 0.0:
                outside += excess * excess
        return np.sqrt(outside)
    if k == _CAPSULE or k == _CYLINDER:
        z0, z1, z2 = xmat[g, 2], xmat[g, 5], xmat[g, 8]  # the local z axis carries the segment
        along = min(max(z0 * d0 + z1 * d1 + z2 * d2, -size[g, 1]), size[g, 1])
        a0, a1, a2 = d0 - along * z0, d1 - along * z1, d2 - along * z2
        return np.sqrt(a0 * a0 + a1 * a1 + a2 * a2) - size[g, 0]
    radius = size[g, 0] if k == _SPHERE else rbound[g]
    return np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) - radius


@njit(cache=True)
def broadphase(xpos, xmat, g1, g2, kind, size, rbound, unbounded, reach):  # pragma: no cover - compiled
    """Pairs that may be closer than ``reach``: all but those a lower bound puts beyond it.

    The bound of a pair is the larger of (geom 2's solid to geom 1's centre, minus
    geom 1's bounding radius) and the same the other way round: each geom lies in
    its bounding sphere, so neither can be closer than that.
    """
    out = np.empty(len(g1), dtype=np.int64)
    n = 0
    for p in range(len(g1)):
        a, b = g1[p], g2[p]
        if not unbounded[p]:
            d0, d1, d2 = xpos[a, 0] - xpos[b, 0], xpos[a, 1] - xpos[b, 1], xpos[a, 2] - xpos[b, 2]
            if np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) - rbound[a] - rbound[b] > reach + 1e-9:
                continue  # the bounding spheres alone (mink's test) rule it out
            bound = max(
                solid_distance(kind, size, rbound, xpos, xmat, b, xpos[a, 0], xpos[a, 1], xpos[a, 2]) - rbound[a],
                solid_distance(kind, size, rbound, xpos, xmat, a, xpos[b, 0], xpos[b, 1], xpos[b, 2]) - rbound[b],
            )
            if bound > reach + 1e-9:
                continue
        out[n] = p
        n += 1
    return out[:n]


@njit(cache=True)
def keeps_apart(start, after, floor, slack):  # pragma: no cover - compiled
    """No pair ends below ``floor`` unless it started below it, and then by at most ``slack``."""
    for i in range(len(after)):
        if after[i] < floor and (start[i] >= floor or after[i] < start[i] - slack):
            return False
    return True


@njit(cache=True)
def separating_directions(near, distance, witness):  # pragma: no cover - compiled
    """(pairs, (n, 3) unit directions ``s n``) of the pairs ``near`` with witnesses ``witness``;
    a pair at distance 0 has no direction and is left out."""
    pairs = np.empty(len(near), dtype=np.int64)
    directions = np.empty((len(near), 3))
    m = 0
    for r in range(len(near)):
        a0, a1, a2 = witness[r, 3] - witness[r, 0], witness[r, 4] - witness[r, 1], witness[r, 5] - witness[r, 2]
        length = np.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        if length > 1e-9:
            scale = 1.0 / length if distance[near[r]] >= 0.0 else -1.0 / length
            pairs[m] = near[r]
            directions[m, 0], directions[m, 1], directions[m, 2] = a0 * scale, a1 * scale, a2 * scale
            m += 1
    return pairs[:m], directions[:m]


@njit(cache=True)
def turned_against(before_pairs, before_directions, now_pairs, now_directions, missing):  # pragma: no cover
    """-1 if a pair of ``before`` is in ``now`` with its direction turned against the one
    before; else the number of ``before``'s pairs not in ``now``, their rows in ``missing``
    (both pair lists ascending)."""
    j, n_missing = 0, 0
    for i in range(len(before_pairs)):
        p = before_pairs[i]
        while j < len(now_pairs) and now_pairs[j] < p:
            j += 1
        if j < len(now_pairs) and now_pairs[j] == p:
            b, a = before_directions[i], now_directions[j]
            if b[0] * a[0] + b[1] * a[1] + b[2] * a[2] < 0.0:
                return -1
        else:
            missing[n_missing] = i
            n_missing += 1
    return n_missing
