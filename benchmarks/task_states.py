"""Task states for the controller benchmark: what the controller gets in a task's own run.

:func:`record_task` runs a task's scripted expert through the evaluation's trial
loop (``dele_wbc.eval.run_trial``, as ``examples/run_task.py`` drives it) and, at
every chunk, keeps what the environment's controller was asked and answered: the
chunk, the measured ``RobotState`` and ``ScenePoses`` at the chunk start and the ``Plan``. The
controller's ``ControllerConfig`` (the environment's: gaze on, the task's
obstacles) is kept beside them; a ``WholeBodyController`` built from it plans
every recorded chunk as the environment did, since a plan depends on nothing
but the chunk, the state, the scene and the configuration.

The hook is a proxy put in place of ``env.pipeline.controller`` after each reset
(the pipeline reads its controller from that attribute at every chunk); the
library is unchanged and the environment's run is the same as without it.
"""

from __future__ import annotations

from dataclasses import dataclass

from dele_wbc.actions import ActionChunk
from dele_wbc.controller import ControllerConfig
from dele_wbc.eval import Factory, run_trial
from dele_wbc.plan import Plan
from dele_wbc.state import RobotState, ScenePoses
from dele_wbc.tasks import expert_path, make_env

N_EXEC = 15  # action steps per chunk, as the experts' evaluations run


@dataclass(frozen=True)
class RecordedChunk:
    """One controller call of a task's run: the chunk, the state it started from, the plan."""

    chunk: ActionChunk
    state: RobotState
    plan: Plan
    scene: ScenePoses | None = None


@dataclass(frozen=True)
class TaskRecording:
    """The controller calls of one trial, with the configuration of the controller that made them."""

    task: str
    seed: int
    config: ControllerConfig
    chunks: tuple[RecordedChunk, ...]
    end: str  # the trial's ending (``TrialRecord.end``: success, unsafe, budget, max_chunks, ...)


class RecordingController:
    """Stands in for a ``WholeBodyController``: plans with it and appends each call to ``sink``."""

    def __init__(self, controller, sink: list[RecordedChunk]):
        self._controller = controller
        self._sink = sink

    def plan(self, chunk: ActionChunk, state: RobotState, scene: ScenePoses | None = None) -> Plan:
        plan = self._controller.plan(chunk, state, scene)
        self._sink.append(RecordedChunk(chunk=chunk, state=state, plan=plan, scene=scene))
        return plan

    def __getattr__(self, name: str):  # anchor, config, robot, ...: the controller's own
        return getattr(self._controller, name)


class _RecordingEnv:
    """A task environment whose pipeline plans through a :class:`RecordingController`."""

    def __init__(self, env, sink: list[RecordedChunk]):
        self._env = env
        self._sink = sink

    def reset(self, *, seed: int):
        out = self._env.reset(seed=seed)
        self._env.pipeline.controller = RecordingController(self._env.controller, self._sink)
        return out

    def __getattr__(self, name: str):  # step, render_frame, stage_names, ...
        return getattr(self._env, name)


def record_task(task: str, seed: int = 0, max_chunks: int | None = None) -> TaskRecording:
    """Run ``task``'s scripted expert on ``seed`` (no cameras, ``n_exec`` 15) and record every chunk.

    Raises:
        ValueError: ``task`` has no scripted expert.
    """
    path = expert_path(task)
    if path is None:
        raise ValueError(f"task {task!r} has no scripted expert")
    env = make_env(task, n_exec=N_EXEC, image_size=None)
    sink: list[RecordedChunk] = []
    try:
        run = run_trial(Factory(path).build(), _RecordingEnv(env, sink), seed, 0, max_chunks=max_chunks)
        config = env.controller.config
    finally:
        env.close()
    return TaskRecording(task=task, seed=seed, config=config, chunks=tuple(sink), end=run.record.end)
