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
- ``cli``: ``main``, the command line (``__main__`` runs it, after setting the
  process's environment: one BLAS thread, EGL rendering).

Import each name from its module; importing the package imports nothing.
"""
