r"""The start blend: the part of a chunk's start velocity that the path does not carry.

Whatever part of ``v0`` the path does not carry, ``dv = v0 - q'(0) sd(0) / k``
(also the small rest a dense-check scaling leaves), is removed by a blend added
on top:

.. math::

    q(t) = q_{path}(t) + dv\, h(t), \qquad
    h(t) = t\,(1 - t/T_b)^2 \ (t < T_b), \quad 0 \text{ after},

``h(0) = 0, h'(0) = 1, h(T_b) = h'(T_b) = 0``, peak ``|h''| = 4 / T_b``, peak offset
``4 T_b |dv| / 27``. ``T_b`` is the shortest of a geometric ladder of candidates
for which path plus blend keep the limits (if none fits, the path is slowed by
1.25 and the search repeats, in :func:`~dele_wbc.retiming.fit.fit`). Waypoints
inside ``[0, T_b]`` are passed approximately (``Trajectory.blend_duration`` says
how long). In a continued motion ``dv`` is zero or tiny; a plan that turns the
motion around needs a blend of about ``4 |dv| / a`` or longer, which is physics,
not a defect.
"""

from __future__ import annotations

import numpy as np

__all__ = ["BLEND_LADDER", "blend_duration", "blend_terms"]

# Start-blend durations tried, as multiples of the shortest possible one.
BLEND_LADDER = 1.25 ** np.arange(25)


def blend_terms(t: np.ndarray, dv: np.ndarray, tb: float):
    """``dv h(t)`` and its first two derivatives for ``0 <= t < T_b``, each (len(t), n)."""
    tw = t[:, None]
    tau = tw / tb
    return (
        dv * (tw * (1.0 - tau) ** 2),
        dv * ((1.0 - tau) * (1.0 - 3.0 * tau)),
        dv * ((6.0 * tau - 4.0) / tb),
    )


def blend_duration(profile, t, qd, qdd, dv, vmax, amax, limit) -> float | None:
    """Shortest start blend that keeps the limits on top of the path, or None.

    Candidates climb a geometric ladder from ``max_i 4 |dv_i| / a_i`` (the blend
    alone at full acceleration). Each is checked exactly on the samples ``t``
    (sorted, from 0) of the path's qd and qdd; its two ends (acceleration
    ``-4 dv / T_b`` at the start, ``2 dv / T_b`` just before the end) are checked
    first, for all candidates at once.
    """
    ladder = float(np.max(4.0 * np.abs(dv) / amax)) * BLEND_LADDER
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
        _, blend_qd, blend_qdd = blend_terms(t[:count], dv, tb)
        # Acceleration sized to the limits themselves: the tolerance stays for the
        # path's own overshoot between grid points. The velocity starts at v0,
        # which may use the tolerance.
        if (
            np.max(np.abs(qd[:count] + blend_qd) / vmax) <= limit
            and np.max(np.abs(qdd[:count] + blend_qdd) / amax) <= 1.0
        ):
            return float(tb)
    return None
