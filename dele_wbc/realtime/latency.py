"""``LatencyModel``: how many action steps a chunk arrives after its observation.

The delay of chunk k, in action steps at rate ``f`` [Hz], is

    d_k = ceil(f * L_k / 1000),      L_k [ms] the chunk's latency,

(``ceil`` of a value within 1e-9 of an integer is that integer, so 100 ms at
30 Hz is 3 steps), with ``L_k`` one of:

- ``fixed``: ``L_k = fixed_ms`` for every chunk;
- ``seeded``: ``L_k = fixed_ms + jitter_ms * u_k``, ``u_k ~ U[0, 1)`` from a
  generator seeded with the trial's seed, drawn in chunk order, so a trial's
  delays are the same in every process that runs it;
- ``measured``: ``L_k = fixed_ms + w_{k-1}``, ``w_{k-1}`` the wall-clock time
  the previous request took (policy, controller and retimer; 0 before the
  first): the delay must be known when the request is made, and the request's
  own time is known only after it. A benchmark mode: the records depend on the
  machine and are not reproducible.

Both deterministic modes depend only on the seed, never on the machine. In
simulation the delay decides only where a chunk switches in; the simulation
itself never waits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._fields import Flag, Real, check_fields, checked, fail

__all__ = ["LatencyModel", "LatencyStream", "delay_steps"]

_NON_NEGATIVE_MS = Real(0.0, unit="ms")


def delay_steps(latency_ms: float, action_rate: float) -> int:
    """``ceil(action_rate * latency_ms / 1000)``, exact at integers (within 1e-9)."""
    return max(0, math.ceil(float(action_rate) * float(latency_ms) / 1000.0 - 1e-9))


@dataclass(frozen=True)
class LatencyModel:
    """The latency of each chunk; see the module docstring.

    Attributes:
        fixed_ms: the fixed part [ms], ``>= 0`` (0 with nothing else: the
            synchronous cadence, every chunk switches in at its observation).
        jitter_ms: the seeded random part's range [ms], ``>= 0``.
        measured: add the previous request's measured wall-clock time.

    Raises:
        ConfigError: a field that is not a non-negative number (or a bool for
            ``measured``), or ``jitter_ms`` together with ``measured``, named
            ``LatencyModel.<field> = value``.
    """

    fixed_ms: float = checked(_NON_NEGATIVE_MS, 0.0)
    jitter_ms: float = checked(_NON_NEGATIVE_MS, 0.0)
    measured: bool = checked(Flag(), False)

    def __post_init__(self) -> None:
        check_fields(self)
        if self.measured and self.jitter_ms > 0.0:
            raise fail("LatencyModel.jitter_ms", self.jitter_ms, "must be 0 with measured = True (one random part)")

    @property
    def mode(self) -> str:
        """``"fixed"``, ``"seeded"`` or ``"measured"``."""
        return "measured" if self.measured else "seeded" if self.jitter_ms > 0.0 else "fixed"

    @property
    def deterministic(self) -> bool:
        """Whether the delays depend only on the seed (``fixed`` and ``seeded``)."""
        return not self.measured

    def max_steps(self, action_rate: float) -> int | None:
        """The largest delay it can give [action steps]; None (unbounded) when measured."""
        if self.measured:
            return None
        return delay_steps(self.fixed_ms + self.jitter_ms, action_rate)

    def stream(self, seed: int, action_rate: float) -> LatencyStream:
        """The delays of one trial on ``seed``."""
        return LatencyStream(self, int(seed), float(action_rate))


class LatencyStream:
    """One trial's delays, in chunk order: ``next_steps(previous_wall_ms)``."""

    def __init__(self, model: LatencyModel, seed: int, action_rate: float) -> None:
        self.model = model
        self.action_rate = action_rate
        self._rng = np.random.default_rng(seed)

    def next_ms(self, previous_wall_ms: float = 0.0) -> float:
        """The next chunk's latency [ms]; ``previous_wall_ms`` counts in the measured mode only."""
        m = self.model
        if m.measured:
            return m.fixed_ms + max(0.0, float(previous_wall_ms))
        if m.jitter_ms > 0.0:
            return m.fixed_ms + m.jitter_ms * float(self._rng.random())
        return m.fixed_ms

    def next_steps(self, previous_wall_ms: float = 0.0) -> int:
        """The next chunk's delay [action steps]."""
        return delay_steps(self.next_ms(previous_wall_ms), self.action_rate)
