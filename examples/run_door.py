"""Open the door: run the door task with a policy and report the paper's metrics.

    python examples/run_door.py                       # the learned DELE-w0.5, 20 trials
    python examples/run_door.py --policy expert       # the scripted expert
    python examples/run_door.py --trials 3 --video door.mp4 --json door.json
    python examples/run_door.py --workers 2           # trials on 2 local worker processes
    python examples/run_door.py --ray HEAD:6379       # trials as Ray tasks on a cluster (--ray: local)

Each trial runs the chunk interface end to end: the policy emits 60-step action
chunks, the whole-body controller turns them into joint waypoints, TOPP-RA
retimes them, and MuJoCo executes ``--n-exec`` steps before the policy is asked
again. It prints each trial's highest stage, success and time, then a summary
table (Prog., Succ., stage reach, latency), and optionally writes the JSON
record (LeRobot eval_info.json fields) and mp4 videos (head view beside an
overview camera). Trial i always runs on seed ``--seed + i``, so the record is
the same serially, with ``--workers N`` and on Ray, apart from timings.

It is ``run_task.py --task door``: the same options and output.
"""

from __future__ import annotations

import sys

from run_task import main as run_task_main  # examples/: the script's own folder is on sys.path


def main(argv: list[str] | None = None) -> int:
    return run_task_main(argv, task="door", description=__doc__.split("\n\n")[0])


if __name__ == "__main__":
    sys.exit(main())
