"""The Wilson score interval of a success rate.

For ``k`` successes in ``n`` trials, ``p = k / n`` and the normal quantile ``z``
(1.96 for 95 %), the interval is

.. math::

    \\frac{p + \\frac{z^2}{2n} \\pm z \\sqrt{\\frac{p (1 - p)}{n} + \\frac{z^2}{4 n^2}}}{1 + \\frac{z^2}{n}}

(Wilson 1927). Unlike ``p +- z sqrt(p (1 - p) / n)`` it stays inside [0, 1] and does
not shrink to a point at 0 or n successes: 20 of 20 gives 83.9-100 %, 19 of 20
gives 76.4-99.1 %, so 20 trials cannot tell 80 % from 95 %.
"""

from __future__ import annotations

import math

__all__ = ["Z95", "wilson_interval"]

Z95 = 1.959963984540054
"""The standard normal's 97.5 % quantile: the z of a two-sided 95 % interval."""


def wilson_interval(successes: int, trials: int, z: float = Z95) -> tuple[float, float]:
    """``(low, high)`` of the Wilson interval of ``successes`` in ``trials``, as fractions in [0, 1].

    Raises ValueError unless ``0 <= successes <= trials``, ``trials >= 1`` and ``z > 0``.
    """
    if (
        isinstance(successes, bool)
        or isinstance(trials, bool)
        or not (isinstance(successes, int) and isinstance(trials, int))
    ):
        raise ValueError(f"wilson_interval: successes = {successes!r} and trials = {trials!r} must be integers")
    if trials < 1 or not 0 <= successes <= trials:
        raise ValueError(f"wilson_interval: need 0 <= successes <= trials, trials >= 1; got {successes} of {trials}")
    if not (math.isfinite(z) and z > 0):
        raise ValueError(f"wilson_interval: z = {z!r} must be a positive number")
    p = successes / trials
    z2 = z * z
    centre = p + z2 / (2 * trials)
    half = z * math.sqrt(p * (1 - p) / trials + z2 / (4 * trials * trials))
    scale = 1 + z2 / trials
    # exactly 0 at no success and 1 at all (the closed form's rounding leaves ulps there)
    low = 0.0 if successes == 0 else (centre - half) / scale
    high = 1.0 if successes == trials else (centre + half) / scale
    return low, high
