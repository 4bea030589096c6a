"""The Wilson interval (``dele_wbc.eval.interval``) against known values and an independent implementation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import binomtest

from dele_wbc.eval.interval import Z95, wilson_interval

EPS = np.finfo(float).eps


@pytest.mark.parametrize(
    "k, n, low, high",
    [  # Wilson's score interval at 95 %, to the printed digits (Newcombe 1998, Table I, method 3)
        (81, 263, 0.2553, 0.3662),
        (15, 148, 0.0624, 0.1605),
        (0, 20, 0.0, 0.1611),
        (1, 29, 0.0061, 0.1718),
    ],
)
def test_known_values(k, n, low, high):
    got = wilson_interval(k, n)
    assert got == pytest.approx((low, high), abs=5e-5)  # the table's four decimals


def test_it_matches_scipy_on_every_count_up_to_60():
    for n in range(1, 61):
        for k in range(n + 1):
            ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
            # two float evaluations of the same closed form agree to a few ulps of values <= 1
            assert wilson_interval(k, n) == pytest.approx((ci.low, ci.high), abs=64 * EPS)


def test_it_is_inside_0_1_and_contains_the_rate():
    for n in (1, 7, 20, 40):
        for k in range(n + 1):
            low, high = wilson_interval(k, n)
            assert 0.0 <= low <= k / n <= high <= 1.0
    assert wilson_interval(0, 20)[0] == 0.0 and wilson_interval(20, 20)[1] == 1.0
    assert wilson_interval(20, 20)[0] > 0.8  # all of 20 still leaves room below


def test_a_wider_z_widens_it():
    low95, high95 = wilson_interval(15, 20, Z95)
    low99, high99 = wilson_interval(15, 20, 2.5758293035489)
    assert low99 < low95 and high99 > high95


@pytest.mark.parametrize("k, n", [(-1, 10), (11, 10), (0, 0), (1.0, 10), (True, 10), (3, "10")])
def test_bad_counts_raise(k, n):
    with pytest.raises(ValueError, match="wilson_interval"):
        wilson_interval(k, n)


def test_bad_z_raises():
    with pytest.raises(ValueError, match="z"):
        wilson_interval(1, 10, 0.0)
