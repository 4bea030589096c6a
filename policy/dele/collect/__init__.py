"""Demonstrations: ``python -m dele.collect --task door --episodes N --out DIR``.

Runs the scripted expert (``dele_wbc.experts.DoorExpert``, privileged) on
seeds the evaluation never uses (``--seed``, default 10000; trial i runs on
seed + i; the evaluation's seeds ``EVAL_SEEDS`` are refused) and records every
executed action step (30 Hz) of every trial as one frame of a LeRobot v3.0
dataset (``lerobot_v3``).

Modules, one concept each:

- ``config``: the frame rate, horizon, seeds (``EVAL_SEEDS`` refused), views,
  the collectable ``TASKS``; ``CollectError``.
- ``frames``: the dataset's features (the table), a trial's step records as
  frames and labels, and those as the writer's episode.
- ``perturb``: DART-style demonstrations: ``PerturbedExpert`` drifts the
  executed chunks, ``clean_targets`` recovers the expert's targets for the labels.
- ``rehearse``: recovery demonstrations: ``RehearsingExpert`` misses the
  first grasp on purpose, the expert grasps again, the miss is masked out of the labels.
- ``dagger``: DAgger demonstrations: ``DaggerExpert`` lets a learner checkpoint
  drive some chunks, and the expert labels every state reached.
- ``recorder``: ``EpisodeRecorder``, the trial observer that writes each
  trial's episode where it ran, and ``read_episode``.
- ``collection``: ``collect``, which runs the trials and merges their episodes
  into the dataset in seed order; ``CollectResult``.
- ``cli``: ``main``, the command line (``__main__`` runs it).
"""

from __future__ import annotations

import os

# before numpy: small QPs and splines gain nothing from BLAS threads beside the physics loop
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
os.environ.setdefault("MUJOCO_GL", "egl")

# The names of dele.collect from when it was one module, all still importable from here
# (the observer is built by name: Factory("dele.collect:EpisodeRecorder")).
from .cli import main  # noqa: E402
from .collection import CollectResult, collect  # noqa: E402
from .config import CAMERAS, DEFAULT_START_SEED, EVAL_SEEDS, FPS, HORIZON, TASKS, CollectError  # noqa: E402, F401
from .dagger import Dagger, DaggerExpert  # noqa: E402
from .frames import EPISODE_COLUMNS, door_features, episode_arrays, episode_buffer  # noqa: E402, F401
from .perturb import Perturbation, PerturbedExpert, clean_targets  # noqa: E402, F401
from .recorder import EPISODE_FILE, EPISODE_META, EpisodeRecorder, read_episode  # noqa: E402, F401
from .rehearse import MissRehearsal, RehearsingExpert  # noqa: E402, F401

__all__ = [
    "CollectError",
    "CollectResult",
    "Dagger",
    "DaggerExpert",
    "EpisodeRecorder",
    "MissRehearsal",
    "Perturbation",
    "PerturbedExpert",
    "RehearsingExpert",
    "collect",
    "door_features",
    "episode_arrays",
    "main",
]
