r"""The dense check: sample a profile, and scale time until its sampled limits hold.

The result is sampled at ``check_rate`` and on both sides of every grid node
(vectorised). Where ``|qd|`` or ``|qdd|`` exceeds its limit by more than
``overshoot_tolerance``, time is scaled uniformly, ``t -> k t``, which divides
velocities by k and accelerations by ``k^2``: ``k = max(r_v, sqrt(r_a))`` for the
worst ratios ``r_v, r_a``; then it is checked again. Where the chunk starts
moving, each check also sizes the start blend (:mod:`~dele_wbc.retiming.blend`)
on top of the scaled path.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .blend import BLEND_LADDER, blend_duration, blend_terms
from .trajectory import Profile

__all__ = ["check_times", "fit", "uniform_scale"]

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


def check_times(duration: float, rate: float, nodes: np.ndarray, horizon: float = 0.0) -> np.ndarray:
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


def fit(knots, coeffs, nodes, v0, vmax, amax, min_duration, config) -> tuple[Profile, float, float, float]:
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
        profile = Profile(knots, coeffs, node_t * k, node_s, node_sd / k, seg_u / (k * k), np.zeros(n), 0.0)
        duration = max(k * path_duration, min_duration)
        blending = bool(np.any(np.abs(dv) > 1e-12))
        # With a blend, sample a few times its shortest length, past the path's end
        # if need be; the blend is added to these path samples afterwards.
        shortest = float(np.max(4.0 * np.abs(dv) / amax)) if blending else 0.0
        t = check_times(duration, config.check_rate, profile.node_t, 4.0 * shortest)
        _, qd, qdd = profile.evaluate(t, positions=False)
        if blending:
            blend = blend_duration(profile, t, qd, qdd, dv, vmax, amax, limit)
            if blend is None and iteration < _MAX_FIT_ITERATIONS - 1:
                k *= 1.25  # no room for the blend: slow the path down
                continue
            # On the last try, the longest blend: qd(0) = v0 holds whatever happens.
            blend = blend or shortest * BLEND_LADDER[-1]
            profile = dataclasses.replace(profile, blend_dv=dv, blend_duration=blend)
            duration = max(duration, blend)
            # Extra samples inside the blend (a short one falls between check
            # samples) and just before its end, where its acceleration stops.
            extra = np.append(np.linspace(0.0, blend, _BLEND_SAMPLES + 1), blend * (1 - 1e-12))
            _, qd_extra, qdd_extra = profile.evaluate(extra, positions=False)
            inside = t < blend
            _, blend_qd, blend_qdd = blend_terms(t[inside], dv, blend)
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


def uniform_scale(knots, coeffs, nodes, vmax, amax) -> float:
    """Time scale that brings a profile within the limits at its nodes (an estimate)."""
    n = coeffs.shape[2]
    profile = Profile(knots, coeffs, *nodes[:4], np.zeros(n), 0.0)
    t = np.concatenate([nodes[0], nodes[0] + 1e-9])
    _, qd, qdd = profile.evaluate(t, positions=False)
    return max(1.0, float(np.max(np.abs(qd) / vmax)), math.sqrt(float(np.max(np.abs(qdd) / amax))))
