"""Real-time execution: the robot moves on while the next chunk is computed.

Modules, one concept each:

- ``latency``: ``LatencyModel`` (fixed, seeded, measured) and the delay in action steps.
- ``config``: ``AsyncExecution``, the request point and the latency model.
- ``join``: the prefix, the splice and the re-anchoring of a chunk that arrives late;
  ``JoinFigures``, the jumps at a join.
- ``sim_pipeline``: ``AsyncChunkPipeline``, asynchronous execution in simulated time
  (``TaskEnv(execution=...)``).
- ``robot_runner``: ``ThreadedRunner``, the same on a wall clock behind ``RobotInterface``
  (a servo thread that never waits for the policy, the controller or the retimer).

See docs/realtime.md.
"""

from .config import AsyncExecution
from .join import JoinFigures, prefix_at, reanchor, splice
from .latency import LatencyModel, LatencyStream, delay_steps
from .robot_runner import RunReport, ThreadedRunner, WallClockRobot
from .sim_pipeline import AsyncChunkPipeline, AsyncOutcome

__all__ = [
    "AsyncChunkPipeline",
    "AsyncExecution",
    "AsyncOutcome",
    "JoinFigures",
    "LatencyModel",
    "LatencyStream",
    "RunReport",
    "ThreadedRunner",
    "WallClockRobot",
    "delay_steps",
    "prefix_at",
    "reanchor",
    "splice",
]
