"""The tolerance of float comparisons in the tests: from the dtype's precision and the values' magnitude."""

from __future__ import annotations

import numpy as np


def float_tol(*arrays, terms: int = 1, dtype=None) -> float:
    """Absolute tolerance between two evaluations of one exact value in floating point.

    Two evaluations that agree in exact arithmetic (a batch of one row and of three, cached and
    joint keys, a reordered sum, another CPU's kernels) differ by their rounding errors only. Each
    rounded operation adds at most the unit roundoff ``u = eps / 2`` of the dtype, relative to the
    magnitude it works at, and a chain of ``n`` of them at most ``gamma_n = n u / (1 - n u) ~ n u``
    (Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed., section 3.1; for a sum of
    ``n`` terms ``n`` of them, eq. 4.4). Both evaluations carry such an error, so::

        atol = 2 * terms * u * scale = terms * eps * scale

    with ``eps = np.finfo(dtype).eps``, ``dtype`` the precision the values were computed in
    (default: the arrays' common dtype; name it where float32 results are compared as float64),
    ``scale`` the arrays' largest magnitude (pass the intermediates too where they are larger than
    the result) and ``terms`` the number of rounded operations on the longest chain from the inputs
    to the compared values (``policy_helpers.model_terms`` for the policy model). This is the
    worst-case, linear growth; random rounding errors grow like ``sqrt(terms)``, so the bound
    holds on any CPU with a wide margin and still lies orders of magnitude below a real change.
    Integer arrays count as float64.
    """
    if terms < 1:
        raise ValueError(f"terms = {terms}: at least one rounded operation")
    values = [a.detach().cpu().numpy() if hasattr(a, "detach") else np.asarray(a) for a in arrays]
    floats = [v.dtype for v in values if np.issubdtype(v.dtype, np.floating)] or [np.dtype(np.float64)]
    info = np.finfo(np.result_type(*floats) if dtype is None else dtype)
    scale = max(float(np.max(np.abs(v))) if v.size else 0.0 for v in values)
    return terms * float(info.eps) * max(scale, float(info.tiny))  # all zeros: the smallest normal
