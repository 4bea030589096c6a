"""``collect``: the task's expert over many seeds, merged into one dataset in seed order.

Trials run through the evaluation's runner (``dele_wbc.eval.run_rollouts``):
serially, or on ``--workers W`` processes. Each trial's ``EpisodeRecorder``
(a ``TrialObserver``) computes its labels where the trial ran and writes the
episode's arrays to the trial's own temporary directory; this process merges
the episodes into the dataset in seed order as they become ready (encoding
the videos), so the dataset is the same whatever ran the trials.

``info.json`` records under ``"dele"`` the label's delta mode and horizon,
the expert, seeds, ``n_exec``, image size and controller backend, and the
``perturbation`` (DART-style drift of the executed chunks, ``perturb``), the
``rehearsal`` (missed first grasps, ``rehearse``) and the ``dagger`` learner
(``dagger``), each or None.
"""

from __future__ import annotations

import json
import shutil
import tempfile
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from dele_wbc.actions import ActionSpec

from ..lerobot_v3 import DatasetWriter
from .config import CAMERAS, DEFAULT_START_SEED, FPS, HORIZON, TASKS, CollectError, check_seeds
from .dagger import Dagger
from .frames import EPISODE_COLUMNS, episode_buffer, frame_features
from .perturb import Perturbation
from .recorder import read_episode
from .rehearse import MissRehearsal

__all__ = ["CollectResult", "collect"]


@dataclass
class CollectResult:
    """What ``collect`` wrote.

    Attributes:
        root: the dataset folder.
        episodes: episodes written; successes: of them, successful.
        frames: frames written.
        skipped: trials that recorded nothing, ``(seed, reason)``.
        wall_s: wall time of the whole collection.
        trial_wall_s: each trial's wall time where it ran (seed order).
        bytes: size of the dataset folder.
    """

    root: Path
    episodes: int
    successes: int
    frames: int
    skipped: list[tuple[int, str]] = field(default_factory=list)
    wall_s: float = 0.0
    trial_wall_s: list[float] = field(default_factory=list)
    bytes: int = 0

    def summary(self) -> str:
        per = self.bytes / max(self.episodes, 1) / 2**20
        text = (
            f"wrote {self.root}: {self.episodes} episodes ({self.successes} successful), {self.frames} frames, "
            f"{self.bytes / 2**20:.1f} MB ({per:.2f} MB per episode); {self.wall_s:.1f} s "
            f"({self.wall_s / max(self.episodes, 1):.1f} s per episode, trials {np.mean(self.trial_wall_s):.1f} s "
            f"each where they ran)"
        )
        if self.skipped:
            text += f"; skipped {len(self.skipped)} trials that recorded nothing: {self.skipped}"
        return text


def collect(
    task: str,
    episodes: int,
    out: str | Path,
    *,
    workers: int = 1,
    start_seed: int = DEFAULT_START_SEED,
    image_size: int = 96,
    n_exec: int | None = None,
    max_chunks: int | None = None,
    backend: str = "mink",
    horizon: int = HORIZON,
    delta_mode: str = "incremental",
    progress: bool = True,
    allow_eval_seeds: bool = False,
    env_overrides: Mapping[str, Any] | None = None,
    perturbation: Perturbation | None = None,
    rehearsal: MissRehearsal | None = None,
    dagger: Dagger | None = None,
    on_episode: Callable[[dict[str, Any], dict[str, np.ndarray]], None] | None = None,
    resume: bool = False,
    checkpoint_every: int = 10,
) -> CollectResult:
    """Run the task's expert for ``episodes`` trials and write them as a LeRobot v3.0 dataset at ``out``.

    Args:
        task: a key of ``TASKS``.
        episodes: trials, on seeds ``start_seed + i``.
        out: the dataset folder (new, or empty).
        workers: local worker processes (1: this process).
        image_size: side of the three square views [px].
        n_exec: action steps per chunk before the expert re-plans (default: the task's).
        max_chunks: end each trial after that many chunks (short test episodes; they count as failed).
        backend: the whole-body controller's backend.
        horizon, delta_mode: of the label chunks.
        progress: draw the runner's progress bar.
        allow_eval_seeds: permit seeds the evaluation uses (never for training data).
        env_overrides: further ``make_env`` overrides (``DoorConfig`` fields).
        perturbation: run the expert's chunks with this drift (``PerturbedExpert``;
            its ``steps`` are set to ``n_exec``), labelled with its clean targets.
        rehearsal: miss the first grasp on purpose in some trials and record the
            expert's recovery (``RehearsingExpert``; the missed path masked out of
            the labels).
        dagger: a learner checkpoint drives some chunks, the expert labels every
            state (``DaggerExpert``). At most one of ``perturbation``, ``rehearsal``
            and ``dagger``.
        on_episode: called with each recorded trial's ``(meta, arrays)`` (``read_episode``)
            just before it is written, in seed order (checks, tests).
        resume: continue the collection that stopped early at ``out``, asked for with
            the same arguments: the seeds it did not reach run and are appended
            (``DatasetWriter(append=True)``); ``info["dele"]["resumed"]`` lists the
            seeds each resumption started at.
        checkpoint_every: every this many merged episodes ``out`` is made a readable
            dataset on disk (``DatasetWriter.checkpoint``), marked interrupted until the
            collection closes, so a process killed outright loses at most that many.

    A collection that stops early (an error, Ctrl-C) still closes ``out`` as
    a dataset of the episodes merged so far, with the reason in
    ``info["dele"]["interrupted"]``; with none merged it leaves no folder.

    Raises:
        CollectError: an unknown task, evaluation seeds, a non-empty ``out``,
            more than one of ``perturbation``, ``rehearsal`` and ``dagger``.
    """
    from dele_wbc.eval import EnvSpec, Factory, RolloutSpec, run_rollouts
    from dele_wbc.eval.progress import ProgressBar

    if task not in TASKS:
        raise CollectError(f"unknown task {task!r}; collectable: {sorted(TASKS)}")
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise CollectError(f"episodes must be a positive int, got {episodes!r}")
    if isinstance(checkpoint_every, bool) or not isinstance(checkpoint_every, int) or checkpoint_every < 1:
        raise CollectError(f"checkpoint_every must be a positive int, got {checkpoint_every!r}")
    check_seeds(start_seed, episodes, allow_eval_seeds)
    if sum(x is not None for x in (perturbation, rehearsal, dagger)) > 1:
        raise CollectError("perturbation, rehearsal and dagger are separate collections: give one of them")
    out = Path(out)
    if not resume and out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise CollectError(f"{out}: exists and is not empty; collect into a new folder (or --resume a stopped one)")
    conf = TASKS[task]
    n_exec = conf["n_exec"] if n_exec is None else int(n_exec)
    overrides = {**dict(env_overrides or {}), "record_steps": True}
    policy = Factory(conf["expert"])
    if perturbation is not None:
        perturbation = replace(perturbation, steps=n_exec)
        policy = Factory("dele.collect.perturb:PerturbedExpert", {"expert": conf["expert"], **asdict(perturbation)})
    if rehearsal is not None:
        policy = Factory("dele.collect.rehearse:RehearsingExpert", {"expert": conf["expert"], **asdict(rehearsal)})
    if dagger is not None:
        policy = Factory("dele.collect.dagger:DaggerExpert", {"expert": conf["expert"], **asdict(dagger)})
    spec = RolloutSpec(
        policy=policy,
        env=EnvSpec(task, overrides=overrides, n_exec=n_exec, backend=backend, image_size=(image_size, image_size)),
        n_trials=episodes,
        start_seed=start_seed,
        max_chunks=max_chunks,
        observer=Factory("dele.collect.recorder:EpisodeRecorder", {"horizon": horizon, "delta_mode": delta_mode}),
        record_dir=None,
    )
    info = {
        "dele": {
            "task": task,
            "delta_mode": ActionSpec(delta_mode=delta_mode).delta_mode.value,
            "horizon": horizon,
            "label": "action_chunk[t] = chunk_from_poses([E_t, T_t .. T_{t+H-1}], B_t, g_t .. g_{t+H-1}) "
            "in delta_mode, "
            "E_t = observation.ee_pose, B_t = chassis_pose(q_t[:3]), T = command.ee_pose, g = command.gripper; "
            "steps past the episode's end hold T_{N-1}, g_{N-1} and are flagged in action_chunk_is_pad; "
            "action[t] = action_chunk[t][0]",
            "action_layout": "[left: dx dy dz droll dpitch dyaw g, right: same], R = Rz(yaw) Ry(pitch) Rx(roll)",
            "timestamp": "frame_index / fps: one frame per executed action step; sim_time is the simulation time",
            "expert": conf["expert"],
            "start_seed": start_seed,
            "seeds": [start_seed, start_seed + episodes - 1],
            "n_exec": n_exec,
            "image_size": image_size,
            "backend": backend,
            "max_chunks": max_chunks,
            "perturbation": None if perturbation is None else asdict(perturbation),
            "rehearsal": None if rehearsal is None else asdict(rehearsal),
            "dagger": None if dagger is None else asdict(dagger),
            "cameras": list(CAMERAS),
            "state": "q (23, RobotModel.joint_names order) then gripper closures [m]",
        }
    }
    skipped: list[tuple[int, str]] = []
    done = 0
    if resume:
        done, skipped = resume_point(out, info["dele"])
        if done >= episodes:
            raise CollectError(f"{out}: nothing to resume, its {episodes} trials have run")
        info["dele"]["resumed"] = [*read_info(out)["dele"].get("resumed", []), start_seed + done]
        spec = replace(spec, start_seed=start_seed + done, n_trials=episodes - done)
    writer = DatasetWriter(
        out,
        frame_features(image_size, horizon),
        FPS,
        conf["robot_type"],
        episode_columns=EPISODE_COLUMNS,
        padded_by={"action_chunk": "action_chunk_is_pad"},
        extra_info=info,
        append=resume,
    )
    scratch = Path(tempfile.mkdtemp(prefix=f".{out.name}-collect-", dir=out.parent))
    spec = replace(spec, record_dir=str(scratch))
    pending: dict[int, Any] = {}
    state = {"next": 0, "successes": sum(bool(row["success"]) for row in writer.episodes)}

    def merge(outcome) -> None:
        pending[outcome.record.episode_ix] = outcome
        while state["next"] in pending:
            done = pending.pop(state["next"])
            state["next"] += 1
            record = done.record
            if not done.recorded or not done.recorded.get("length"):
                skipped.append((record.seed, record.error or record.end))
            else:
                meta, arrays = read_episode(done.recorded["directory"])
                if on_episode is not None:
                    on_episode(meta, arrays)
                writer.add_episode(episode_buffer(meta, arrays))
                state["successes"] += bool(meta["success"])
                shutil.rmtree(done.recorded["directory"], ignore_errors=True)
                if state["next"] % checkpoint_every == 0:
                    writer.extra_info["dele"]["skipped"] = [list(s) for s in skipped]
                    writer.extra_info["dele"]["interrupted"] = "still running at its last checkpoint"
                    writer.checkpoint()

    t0 = time.perf_counter()
    try:
        bar = (
            ProgressBar(episodes - done, f"{task} expert{_variant(perturbation, rehearsal, dagger)} -> {out.name}")
            if progress
            else None
        )
        outcomes = run_rollouts(spec, workers=workers, progress=bar, on_trial=merge)
        if not writer.episodes:
            raise CollectError(f"no trial recorded any step: {skipped}")
        writer.extra_info["dele"]["skipped"] = [list(s) for s in skipped]
        writer.extra_info["dele"].pop("interrupted", None)
        writer.close()
    except BaseException as exc:
        # what was merged stays a readable dataset; nothing merged leaves no folder
        if writer.episodes and not writer.closed:
            writer.extra_info["dele"]["skipped"] = [list(s) for s in skipped]
            writer.extra_info["dele"]["interrupted"] = f"{type(exc).__name__}: {exc}"
            writer.close()
        else:
            writer.abort()
            if not writer.episodes:
                shutil.rmtree(out, ignore_errors=True)
        raise
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    wall = time.perf_counter() - t0
    size = sum(p.stat().st_size for p in out.rglob("*") if p.is_file())
    return CollectResult(
        root=out,
        episodes=len(writer.episodes),
        successes=state["successes"],
        frames=writer.total_frames,
        skipped=skipped,
        wall_s=wall,
        trial_wall_s=[o.record.wall_s for o in outcomes],
        bytes=size,
    )


SETTINGS_THAT_MAY_DIFFER = ("skipped", "interrupted", "resumed")
"""``info["dele"]`` keys a resumed collection may change."""


def read_info(root: Path) -> dict[str, Any]:
    """``root``'s ``meta/info.json``.

    Raises:
        CollectError: there is none.
    """
    path = root / "meta" / "info.json"
    if not path.is_file():
        raise CollectError(f"{root}: no dataset to resume (no meta/info.json)")
    return json.loads(path.read_text())


def resume_point(root: Path, settings: Mapping[str, Any]) -> tuple[int, list[tuple[int, str]]]:
    """How many of the collection's trials ran (merged or skipped), and the skipped ones,
    for the stopped collection at ``root`` asked for again with ``settings`` (``info["dele"]``).

    Raises:
        CollectError: no dataset there, one collected with other settings, or one whose
            episodes are not the first seeds of its range.
    """
    stored = read_info(root).get("dele", {})
    differ = sorted(
        k for k in set(stored) | set(settings) if k not in SETTINGS_THAT_MAY_DIFFER and stored.get(k) != settings.get(k)
    )
    if differ:
        raise CollectError(f"{root}: collected with other {differ}; resume it with the arguments it was started with")
    from ..lerobot_v3 import LeRobotV3Dataset

    skipped = [(int(seed), str(why)) for seed, why in stored.get("skipped", [])]
    seeds = sorted([int(e.extra["seed"]) for e in LeRobotV3Dataset(root).episodes] + [seed for seed, _ in skipped])
    first = int(settings["start_seed"])
    if seeds != list(range(first, first + len(seeds))):
        raise CollectError(f"{root}: its episodes are not seeds {first}, {first + 1}, ...: it cannot be resumed")
    return len(seeds), skipped


def _variant(perturbation: Perturbation | None, rehearsal: MissRehearsal | None, dagger: Dagger | None) -> str:
    """The progress bar's note on how the expert runs."""
    if perturbation is not None:
        return " (perturbed)"
    if dagger is not None:
        return f" (DAgger, beta {dagger.expert_probability:g})"
    return " (rehearsing misses)" if rehearsal is not None else ""
