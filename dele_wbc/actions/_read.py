"""Reading user input: every failure becomes ``ActionError``, nothing else.

Arrays (real numeric only, converted to float64), gripper bits (strict 0/1 or
thresholded), read-only copies, and the wording of values in messages.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from ..errors import ActionError
from .layout import ARMS


def _as_real_array(value: Any, what: str, allow_bool: bool = False) -> np.ndarray:
    """``value`` as a float64 array; ActionError unless it is real numeric."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            arr = np.asarray(value)
    except Exception as exc:  # ragged lists, objects whose __array__ fails, ...
        raise ActionError(f"{what} cannot be read as a numeric array ({type(exc).__name__}: {exc})") from exc
    kinds = "biuf" if allow_bool else "iuf"
    if arr.dtype.kind not in kinds:
        expected = "bool, int or float" if allow_bool else "real numeric (int or float)"
        raise ActionError(f"{what} has dtype {arr.dtype}; expected {expected}")
    # Overflow (float128 -> float64) gives inf, which the finiteness checks report.
    with np.errstate(all="ignore"):
        return arr.astype(np.float64)


def _describe(value: float) -> str:
    if math.isnan(value):
        return "NaN"
    if math.isinf(value):
        return "+inf" if value > 0 else "-inf"
    return f"{value:.6g}"


def _more(count: int) -> str:
    return f" (and {count - 1} more)" if count > 1 else ""


def _gripper_bits(values: np.ndarray, strict: bool, threshold: float, what: str) -> np.ndarray:
    """(H, 2) float values -> (H, 2) int8 bits: strict 0/1, or ``g >= threshold``."""
    bad = ~np.isfinite(values)
    if bad.any():
        k, arm = np.argwhere(bad)[0]
        raise ActionError(
            f"{what}: step {k}, {ARMS[arm]} arm, gripper is {_describe(values[k, arm])}{_more(int(bad.sum()))}"
        )
    if strict:
        bad = (values != 0.0) & (values != 1.0)
        if bad.any():
            k, arm = np.argwhere(bad)[0]
            raise ActionError(
                f"{what}: step {k}, {ARMS[arm]} arm, gripper = {_describe(values[k, arm])} "
                f"is not 0 or 1 (strict_gripper; 1 = close, 0 = open){_more(int(bad.sum()))}"
            )
    return (values >= threshold).astype(np.int8)


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr)  # own copy, so the caller's array cannot change ours
    arr.setflags(write=False)
    return arr
