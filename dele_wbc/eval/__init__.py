"""Evaluate a chunk policy with the paper's protocol (docs/evaluation.md), at any scale.

For a task, ``n_trials`` trials (20 by default) on seeds ``start_seed + i``, each
reset to its seeded initial state and run until full success, unsafe execution
or the 180 s budget; per trial the highest stage, success, completion time and
the unsafe flag; per task Prog., Succ., stage reach P(s >= k), completion time
and the latency of each chunk; a JSON record with LeRobot's ``eval_info.json``
fields and, on request, an mp4 per trial. Trials run serially, on local worker
processes or as Ray tasks, with the same records.

One concept per module:

- :mod:`.protocol`: one trial (the loop, its endings, failures of the policy) and
  the interfaces it drives (``ChunkPolicy``, ``EvalEnv``, ``TrialObserver``);
- :mod:`.records`: ``TrialRecord``, ``EvalResult`` and the metrics, ``macro_summary``;
- :mod:`.report`: the table and the JSON record, ``without_timings``;
- :mod:`.video`: mp4 files and bytes;
- :mod:`.rerun_log`: a trial logged for Rerun (``RerunObserver``; rerun-sdk, the extra ``rerun``);
- :mod:`.progress`: the one progress bar;
- :mod:`.spec`: picklable rollout specifications (``RolloutSpec``, ``EnvSpec``, ``Factory``);
- :mod:`.worker`: what runs trials in whichever process (``Worker``, ``TrialOutcome``);
- :mod:`.pool`, :mod:`.cluster`: the local-process and Ray executors;
- :mod:`.runner`: the seam between them, ``run_rollouts`` and ``evaluate``.

Imports point one way: this package knows no task (stage names come from the
environment) and never imports Ray unless trials are sent to it, nor rerun unless a trial is logged for it.
"""

from .pool import usable_cores
from .protocol import ChunkPolicy, EnvFactory, EvalEnv, PrefixChunkPolicy, TrialContext, TrialObserver, run_trial
from .records import END_REASONS, LATENCY_KEYS, EvalResult, TrialRecord, macro_summary
from .report import TIMING_FIELDS, without_timings
from .runner import check_workers, evaluate, run_rollouts
from .spec import EnvSpec, Factory, RolloutSpec, check_picklable, episode_dir
from .video import write_mp4
from .worker import TrialOutcome

__all__ = [
    "END_REASONS",
    "LATENCY_KEYS",
    "TIMING_FIELDS",
    "ChunkPolicy",
    "PrefixChunkPolicy",
    "EnvFactory",
    "EnvSpec",
    "EvalEnv",
    "EvalResult",
    "Factory",
    "RolloutSpec",
    "TrialContext",
    "TrialObserver",
    "TrialOutcome",
    "TrialRecord",
    "check_picklable",
    "check_workers",
    "episode_dir",
    "evaluate",
    "macro_summary",
    "run_rollouts",
    "run_trial",
    "usable_cores",
    "without_timings",
    "write_mp4",
]
