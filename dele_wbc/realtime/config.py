"""``AsyncExecution``: the options of asynchronous chunk execution.

Chunk k executes a window of ``n_exec`` action steps from the moment it switches
in. When ``request_steps`` steps of the window remain, the observation is taken
and chunk k + 1 requested; it switches in ``d`` steps later (``d`` from the
:class:`~dele_wbc.realtime.latency.LatencyModel`). With ``request_steps = None``
the request is made ``d`` steps before the window ends, so every chunk executes
exactly ``n_exec`` steps, the synchronous cadence; ``d = 0`` is then the
synchronous execution itself.
"""

from __future__ import annotations

from dataclasses import dataclass

from .._fields import InstanceOf, Integer, OrNone, check_fields, checked, fail
from .latency import LatencyModel

__all__ = ["AsyncExecution"]


@dataclass(frozen=True)
class AsyncExecution:
    """How chunks are requested and switched in while the robot moves.

    Attributes:
        latency: the delay model.
        request_steps: ``r``, request the next chunk when ``r`` steps of the
            window remain (``0 <= r <= n_exec``); None: ``r = d``, the delay of
            that request.
        share_prefix: tell the policy what runs while it computes (``info["prefix"]``,
            which a real-time chunking policy is asked with); False: it is asked with
            ``act`` alone, as a policy without real-time chunking is, and the rows it
            gives for the delay are replaced all the same.

    Raises:
        ConfigError: a bad field, named ``AsyncExecution.<field> = value``.
    """

    latency: LatencyModel = checked(InstanceOf(LatencyModel), LatencyModel())
    request_steps: int | None = checked(OrNone(Integer(0)), None)
    share_prefix: bool = checked(InstanceOf(bool), True)

    def __post_init__(self) -> None:
        check_fields(self)

    def check(self, n_exec: int, horizon: int, action_rate: float) -> None:
        """Raise ConfigError unless every chunk it can give fits a chunk of ``horizon``
        steps executed ``n_exec`` at a time: ``r < n_exec``, ``d <= n_exec`` (one
        request in flight at a time) and ``n_exec - r + 2 d <= horizon`` (the window
        and the next chunk's delay lie inside the chunk)."""
        r = self.request_steps
        if r is not None and r >= n_exec:
            raise fail("AsyncExecution.request_steps", r, f"must be below n_exec = {n_exec}")
        d = self.latency.max_steps(action_rate)
        if d is None:  # measured: clipped at run time
            return
        if d > n_exec:
            raise fail(
                "AsyncExecution.latency",
                self.latency,
                f"gives up to {d} action steps of delay at {action_rate:g} Hz, more than n_exec = {n_exec}",
            )
        need = n_exec - (d if r is None else r) + 2 * d
        if need > horizon:
            raise fail(
                "AsyncExecution.latency",
                self.latency,
                f"needs chunks of {need} steps (n_exec - r + 2 d) at {action_rate:g} Hz, more than horizon = {horizon}",
            )
