"""Trials logged for Rerun: one ``.rrd`` recording per trial (``rerun-sdk``, the extra ``dele-wbc[rerun]``).

:class:`RerunObserver` is a :class:`~.protocol.TrialObserver`: built in the process
that runs the trial (from a :class:`~.spec.Factory`), it logs into an in-memory
recording and ``finish`` returns the ``.rrd`` file's bytes as a :class:`RerunLog`,
which travels back in ``TrialOutcome.recorded`` like a video's bytes; the caller
writes it (:func:`write_rrd`). It reads the environment's per-step records
(``info["steps"]``), so the environment is built with ``record_steps=True``
(:data:`ENV_OVERRIDES`): a synchronous execution only. The observer only reads;
the trial's record is the same with or without it.

Two timelines: ``sim_time`` (simulated seconds) and ``step`` (action steps executed).

Per executed action step (what the environment recorded at each waypoint):

- ``world/ee/{left,right}/target`` and ``.../measured``: the commanded EE target's
  position and the measured tool frame's, Points3D [m], world frame, z up;
- ``plots/ee/{left,right}/{x,y,z}/target`` and ``.../measured``: the same as
  scalars, so each axis shows the target beside the measured position;
- ``plots/gripper/command/{left,right}``: the commanded bit (1 = close) and
  ``plots/gripper/closure/{left,right}``: the measured finger closure [m].

Per chunk, at each request point (the reset and after every ``env.step``):

- ``cameras/{head,left_wrist,right_wrist}``: the views the policy was given
  (JPEG at ``jpeg_quality``, or raw pixels with None);
- ``world/ee/{left,right}/chunk``: the chunk's targets over its whole horizon
  (the executed rows and the rest), a line strip from the chunk-start anchor;
- ``plots/stage``: the stage reached; ``events``: a text log of the stages
  reached (with the monitor's names), faults and the trial's ending.

Static: ``trial``, a text document (task, seed, policy, instruction, stage names).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..actions import ActionChunk, ChunkAnchor
from ..errors import ActionError, ConfigError
from .protocol import TrialContext
from .records import TrialRecord

__all__ = [
    "APPLICATION_ID",
    "CAMERAS",
    "ENV_OVERRIDES",
    "INSTALL_HINT",
    "RerunLog",
    "RerunObserver",
    "require_rerun",
    "write_rrd",
]

APPLICATION_ID = "dele_wbc"
INSTALL_HINT = "pip install 'dele-wbc[rerun]'"
ENV_OVERRIDES = {"record_steps": True}
"""The environment option the observer needs: its per-step records in ``info["steps"]``."""
CAMERAS = ("head", "left_wrist", "right_wrist")
ARMS = ("left", "right")
AXES = ("x", "y", "z")
TARGET_COLOR = (230, 120, 20)
MEASURED_COLOR = (30, 120, 230)


def require_rerun() -> Any:
    """The ``rerun`` module, or an ImportError that says how to install it."""
    try:
        import rerun
    except ImportError as exc:
        raise ImportError(f"logging for Rerun needs rerun-sdk ({INSTALL_HINT})") from exc
    return rerun


@dataclass(frozen=True)
class RerunLog:
    """One trial's recording, as it travels back to the caller's process.

    Attributes:
        episode_ix, seed: the trial.
        rrd: the bytes of the ``.rrd`` file (Rerun's own format; ``rerun FILE.rrd`` opens it).
    """

    episode_ix: int
    seed: int
    rrd: bytes


def write_rrd(path: str | os.PathLike, log: RerunLog) -> Path:
    """Write ``log``'s recording to ``path`` (its folder created); the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(log.rrd)
    return path


def _base_pose(env: Any, q: np.ndarray) -> np.ndarray | None:
    robot = getattr(env, "robot", None)
    if robot is None:
        return None
    from ..controller.controller import base_pose

    return base_pose(robot, q)


class RerunObserver:
    """Logs each trial it watches into its own recording; see the module docstring.

    Args:
        jpeg_quality: JPEG quality of the camera views (1-100), or None to log raw pixels.

    Raises:
        ImportError: rerun-sdk is not installed (at construction).
        ConfigError: a ``jpeg_quality`` outside 1-100; at the first chunk, an
            environment without per-step records (``record_steps``).
    """

    def __init__(self, jpeg_quality: int | None = 90) -> None:
        if jpeg_quality is not None and (
            isinstance(jpeg_quality, bool) or not isinstance(jpeg_quality, int) or not 1 <= jpeg_quality <= 100
        ):
            raise ConfigError(f"jpeg_quality must be an int in 1-100 or None, got {jpeg_quality!r}")
        self.rr = require_rerun()
        self.jpeg_quality = jpeg_quality
        self._rec: Any = None
        self._stream: Any = None
        self._trial: TrialContext | None = None
        self._step = 0
        self._stage = 0
        self._stage_names: tuple[str, ...] = ()

    # -- TrialObserver ----------------------------------------------------------------

    def start(self, trial: TrialContext, obs: dict, info: dict) -> None:
        rr = self.rr
        rec = rr.RecordingStream(APPLICATION_ID, recording_id=f"{info.get('task', 'task')}-seed-{trial.seed}")
        rec.set_log_time_enabled(False)  # the trial's own timelines only
        rec.set_log_tick_enabled(False)
        self._stream = rec.binary_stream()
        self._rec, self._trial = rec, trial
        self._step, self._stage = 0, int(info.get("stage", 0))
        self._stage_names = tuple(str(s) for s in (info.get("stage_names") or ()))
        rec.send_recording_name(f"{info.get('task', 'task')} seed {trial.seed}")
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.log("trial", rr.TextDocument(self._describe(trial, obs, info), media_type="text/markdown"), static=True)
        for arm in ARMS:
            for axis in AXES:
                for kind, color in (("target", TARGET_COLOR), ("measured", MEASURED_COLOR)):
                    style = rr.SeriesLines(colors=[color], names=[f"{arm} {axis} {kind}"])
                    rec.log(f"plots/ee/{arm}/{axis}/{kind}", style, static=True)
        self._set_time(float(info.get("sim_time", 0.0)))
        self._log_request_point(obs, info)

    def chunk(self, chunk: Any, obs: dict, reward: float, info: dict) -> None:
        rr, rec = self.rr, self._rec
        steps = info.get("steps")
        if steps is None:
            raise ConfigError("RerunObserver needs the environment's per-step records: build it with record_steps=True")
        if steps:
            self._set_time(float(steps[0]["time"]))
            targets = self._chunk_targets(chunk, steps[0]["observation"])
            if targets is not None:
                for a, arm in enumerate(ARMS):
                    rec.log(f"world/ee/{arm}/chunk", rr.LineStrips3D([targets[:, a, :3, 3]], colors=[TARGET_COLOR]))
        for s in steps:
            self._log_step(s)
        self._set_time(float(info.get("sim_time", 0.0)))
        if info.get("fault"):
            rec.log("events", rr.TextLog(f"fault: {info['fault']}", level=rr.TextLogLevel.WARN))
        self._log_request_point(obs, info)

    def finish(self, record: TrialRecord) -> RerunLog | None:
        rr, rec = self.rr, self._rec
        if rec is None:
            return None
        if record.success and record.completion_time is not None:
            self._set_time(float(record.completion_time))
            rec.log("events", rr.TextLog("success: every stage reached", level=rr.TextLogLevel.INFO))
        if record.sim_time is not None:
            self._set_time(float(record.sim_time))
        ending = f"end: {record.end}"
        if record.unsafe_reason:
            ending += f" ({record.unsafe_reason})"
        if record.error:
            ending += f": {record.error}"
        level = rr.TextLogLevel.INFO if record.success else rr.TextLogLevel.WARN
        rec.log("events", rr.TextLog(ending, level=level))
        data = self._stream.read(flush=True) or b""
        rec.disconnect()
        trial = self._trial
        self._rec = self._stream = self._trial = None
        return RerunLog(episode_ix=trial.episode_ix, seed=trial.seed, rrd=data)

    # -- internals ----------------------------------------------------------------------

    def _set_time(self, sim_time: float) -> None:
        self._rec.set_time("sim_time", duration=sim_time)
        self._rec.set_time("step", sequence=self._step)

    def _log_step(self, s: dict) -> None:
        rr, rec = self.rr, self._rec
        self._set_time(float(s["time"]))
        target = np.asarray(s["target_poses"], dtype=float)[:, :3, 3]
        measured = np.asarray(s["observation"]["ee_poses"], dtype=float)[:, :3, 3]
        command = np.asarray(s["gripper_command"])
        closure = np.asarray(s["observation"]["gripper"], dtype=float)
        for a, arm in enumerate(ARMS):
            rec.log(f"world/ee/{arm}/target", rr.Points3D([target[a]], colors=[TARGET_COLOR], radii=0.01))
            rec.log(f"world/ee/{arm}/measured", rr.Points3D([measured[a]], colors=[MEASURED_COLOR], radii=0.01))
            for i, axis in enumerate(AXES):
                rec.log(f"plots/ee/{arm}/{axis}/target", rr.Scalars(target[a, i]))
                rec.log(f"plots/ee/{arm}/{axis}/measured", rr.Scalars(measured[a, i]))
            rec.log(f"plots/gripper/command/{arm}", rr.Scalars(float(command[a])))
            rec.log(f"plots/gripper/closure/{arm}", rr.Scalars(float(closure[a])))
        self._step += 1

    def _log_request_point(self, obs: dict, info: dict) -> None:
        rr, rec = self.rr, self._rec
        for key, image in (obs.get("images") or {}).items():
            img = rr.Image(np.asarray(image))
            rec.log(f"cameras/{key}", img.compress(jpeg_quality=self.jpeg_quality) if self.jpeg_quality else img)
        stage = int(info.get("stage", 0))
        rec.log("plots/stage", rr.Scalars(stage))
        for k in range(self._stage + 1, stage + 1):
            name = self._stage_names[k - 1] if k <= len(self._stage_names) else f"stage {k}"
            rec.log("events", rr.TextLog(f"stage {k} reached: {name}", level=rr.TextLogLevel.INFO))
        self._stage = max(self._stage, stage)

    def _chunk_targets(self, chunk: Any, start: dict) -> np.ndarray | None:
        """(H, 2, 4, 4) world targets of ``chunk`` from the chunk-start observation, or None
        (a chunk the environment rejected, an environment without a robot model)."""
        env = self._trial.env
        try:
            if not isinstance(chunk, ActionChunk):
                chunk = ActionChunk.from_array(chunk, getattr(env, "action_spec", None))
            base = _base_pose(env, np.asarray(start["q"], dtype=float))
            if base is None:
                return None
            anchor = ChunkAnchor(ee_poses=np.asarray(start["ee_poses"], dtype=float), base_pose=base)
            return chunk.to_targets(anchor)
        except ActionError:
            return None

    @staticmethod
    def _describe(trial: TrialContext, obs: dict, info: dict) -> str:
        names = info.get("stage_names") or ()
        policy = getattr(trial.policy, "name", type(trial.policy).__name__)
        lines = [
            f"# {info.get('task', 'task')}, seed {trial.seed} (trial {trial.episode_ix})",
            f"- policy: {policy}",
            f"- instruction: {obs.get('instruction', '')}",
            "- stages: " + ", ".join(f"{k} {n}" for k, n in enumerate(names, start=1)),
        ]
        return "\n".join(lines)
