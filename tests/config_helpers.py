"""Arbitrary values for the tests that every config raises only ``ConfigError`` on a bad field
(``tests/test_*config*.py``, ``test_actions_spec.py``, ``test_chunk_pipeline.py``, ...)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from dele_wbc.errors import ConfigError

ANY_VALUES = settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

NOTHING_VALID = object()
"""A value no field accepts: each field's test builds with it and expects the ConfigError."""

TYPICAL_BAD = (
    True,
    np.bool_(False),
    "x",
    "1.0",
    math.nan,
    math.inf,
    -math.inf,
    -1,
    -0.5,
    0,
    10**400,
    np.float64(math.nan),
    None,
    [],
    (),
    {},
    (1, "a"),
    NOTHING_VALID,
)
"""Values that are wrong for most fields: types, NaN, infinities, negatives, zero, bools, strings."""


def anything() -> st.SearchStrategy[Any]:
    """Any value: None, bools, ints (huge ones too), floats with NaN and infinities, NumPy
    scalars, strings, and lists, tuples and dicts of them."""
    scalars = st.one_of(
        st.none(),
        st.booleans(),
        st.integers(),
        st.floats(allow_nan=True, allow_infinity=True),
        st.text(max_size=6),
        st.sampled_from([np.float64(math.nan), np.float32(0.5), np.int64(3), np.bool_(True), NOTHING_VALID]),
    )
    return st.recursive(
        scalars,
        lambda inner: st.one_of(
            st.lists(inner, max_size=3),
            st.tuples(inner, inner),
            st.dictionaries(st.text(max_size=4), inner, max_size=2),
        ),
        max_leaves=5,
    )


def assert_named(build: Callable[[Any], Any], owner: str, name: str, value: Any) -> bool:
    """``build(value)`` returns, or raises ConfigError whose message starts ``owner.`` and names
    ``name``; any other exception fails the test. Returns whether it raised."""
    try:
        build(value)
    except ConfigError as exc:
        message = str(exc)
        assert message.startswith(f"{owner}.") and name in message, message
        return True
    return False
