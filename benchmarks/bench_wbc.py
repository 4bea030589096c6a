"""Whole-body control speed: chunk -> QP waypoints -> retimed trajectory, per stage.

Run: ``python benchmarks/bench_wbc.py [--n 100] [--json PATH] [--tasks [TASK ...]] [--seeds S ...]``.

All stages run on the same ``n`` random reachable 60-step chunks (fixed seed):
smooth small deltas from the home posture, both arms, per step at most 5 mm per
translation component and 0.02 rad per rotation component. Stages:

a. ``raw mink``: the loop a mink user would write (``plain_mink.RawMink``), with the
   tasks, costs, limits, dt, collision pairs and stopping rule of the project's mink
   backend: per waypoint set both ``FrameTask`` targets, then up to
   ``max_iterations`` times ``mink.solve_ik`` (daqp) with ``ConfigurationLimit``,
   ``VelocityLimit`` and ``CollisionAvoidanceLimit`` and ``integrate_inplace``,
   stopping once both arms are within tolerance.
b. ``WholeBodyController(robot, "mink").plan`` (includes the state checks, the
   anchor, the targets, the flags and the backend's collision guard).
c. the same with the placo backend.
d. ``retime(plan, robot.limits, 30.0)`` on the plans of b.
e. end to end with the default backend: ``ActionChunk.from_array`` + plan + retime.

Then, per task of ``--tasks`` (default door, pepsi, microwave; ``--tasks`` alone
skips them), the chunks of its scripted expert's trials on ``--seeds`` (default 0),
recorded with the state each started from (``task_states.record_task``), time:

- ``plan``: the controller the environment used (its config: gaze on, every
  obstacle of the task's scene), rebuilt from its config; the replayed plans are
  checked against the environment's;
- ``plan_no_gaze``: the same with ``gaze=False``;
- ``plain_mink``: the plain loop of stage a on the task's model and pairs (every
  self-collision pair and every robot-geom/obstacle pair of the backend), the head's
  posture target following the controller's gaze point (the same ``HeadGaze``
  solve) at the gaze's head cost. It has no step guard: where the guard shortens a
  step its waypoints differ (``same plan`` counts the chunks where they do not).

BLAS runs on one thread unless ``OPENBLAS_NUM_THREADS`` (or OMP/MKL) is set by the
caller (see the note at the imports). Each stage is warmed up on 3 chunks first; the
stages are interleaved (every stage on chunk i, then chunk i + 1) so that they share
the machine's load. Per task a line
``in_task_controller_ms task=T median=X p90=Y plain_mink_median=A p90=B ratio_median=R ratio_p90=S gaze_ms=G``
(``R = median(plan) / median(plain_mink)``, ``S`` the same of the p90s, ``G`` the
median over chunks of ``plan - plan_no_gaze``) precedes the last line,
``chunk_to_trajectory_ms median=X p90=Y mink_overhead=Z placo_speedup=W`` with
``mink_overhead = median(b) / median(a)`` and ``placo_speedup = median(b) / median(c)``.
"""

from __future__ import annotations

import os

# One BLAS thread unless the caller says otherwise: every matrix here is tiny (23 dof),
# and on the 2-core machine OpenBLAS's threads made the mink loop and the retiming
# 2x and 5x slower whenever another process was busy. Must precede importing numpy.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from plain_mink import RawMink  # noqa: E402 (benchmarks/: the script's own folder is on sys.path)
from task_states import TaskRecording, record_task  # noqa: E402

from dele_wbc.actions import ActionChunk  # noqa: E402
from dele_wbc.controller import ControllerConfig, WholeBodyController  # noqa: E402
from dele_wbc.retiming import retime  # noqa: E402
from dele_wbc.robot import load_robot  # noqa: E402
from dele_wbc.state import RobotState  # noqa: E402

HORIZON = 60
MAX_TRANSLATION = 0.005  # m per step and component
MAX_ROTATION = 0.02  # rad per step and component
WARMUP = 3


def random_chunks(n: int, seed: int = 0) -> list[np.ndarray]:
    """``n`` (60, 14) arrays of smooth deltas: a few low-frequency sines per component."""
    rng = np.random.default_rng(seed)
    t = np.arange(HORIZON) / HORIZON
    out = []
    for _ in range(n):
        a = np.zeros((HORIZON, 14))
        for arm in (0, 7):
            for c, bound in enumerate([MAX_TRANSLATION] * 3 + [MAX_ROTATION] * 3):
                freq = rng.uniform(0.3, 1.5, size=2)
                phase = rng.uniform(0, 2 * np.pi, size=2)
                wave = np.sin(2 * np.pi * freq[0] * t + phase[0])
                wave += 0.5 * np.sin(2 * np.pi * freq[1] * t + phase[1])
                a[:, arm + c] = bound * rng.uniform(0.3, 1.0) * wave / 1.5
        out.append(a)
    return out


def run_interleaved(stages: dict, n: int) -> tuple[dict[str, np.ndarray], dict[str, list]]:
    """Time every stage on chunk i before moving to chunk i + 1.

    Interleaving puts all stages under the same machine load (other processes on a
    shared 2-core machine shift whole stretches of a run), so their ratios hold.
    ``stages`` maps a name to ``fn(i, results)``; ``results`` holds earlier stages'
    outputs for chunk i.
    """
    for i in range(min(WARMUP, n)):
        done: dict = {}
        for name, fn in stages.items():
            done[name] = fn(i, done)
    times = {name: np.empty(n) for name in stages}
    outputs: dict[str, list] = {name: [] for name in stages}
    for i in range(n):
        done = {}
        for name, fn in stages.items():
            start = time.perf_counter()
            done[name] = fn(i, done)
            times[name][i] = 1e3 * (time.perf_counter() - start)
            outputs[name].append(done[name])
    return times, outputs


TASKS = ("door", "pepsi", "microwave")
SAME_Q = 1e-6  # [rad, m] waypoints this close are the same plan: far above the solvers' rounding, far below a step


def in_task_stages(robot, recording: TaskRecording) -> tuple[dict[str, np.ndarray], dict]:
    """Time the task's controller (gaze on, gaze off) and the plain loop on the recorded chunks.

    Returns the per-chunk times [ms] by stage and the checks: how far the replayed
    plans are from the environment's (``replay_gap``, 0 when a plan depends on
    nothing but its inputs), how far the plain loop's waypoints are from them
    (``plain_gap``; the step guard makes them differ where it shortens a step), how
    many chunks the plain loop plans the same (``plain_same``, within ``SAME_Q``),
    and the number of collision pairs.
    """
    calls = recording.chunks
    gaze_on = WholeBodyController(robot, "mink", recording.config)
    gaze_off = WholeBodyController(robot, "mink", replace(recording.config, gaze=False))
    plain = RawMink(robot, recording.config)
    times, outputs = run_interleaved(
        {
            "plan": lambda i, done: gaze_on.plan(calls[i].chunk, calls[i].state, calls[i].scene),
            "plan_no_gaze": lambda i, done: gaze_off.plan(calls[i].chunk, calls[i].state, calls[i].scene),
            "plain_mink": lambda i, done: plain.plan(calls[i].chunk, calls[i].state.q, calls[i].scene),
        },
        len(calls),
    )
    plans = outputs["plan"]
    plain_gaps = [float(np.max(np.abs(q - p.q))) for q, p in zip(outputs["plain_mink"], plans, strict=True)]
    checks = {
        "replay_gap": max(float(np.max(np.abs(p.q - c.plan.q))) for p, c in zip(plans, calls, strict=True)),
        "plain_gap": max(plain_gaps),
        "plain_same": sum(gap <= SAME_Q for gap in plain_gaps),
        "pairs": plain.n_pairs,
    }
    return times, checks


def in_task_rows(robot, tasks: tuple[str, ...], seeds: tuple[int, ...]) -> dict[str, dict]:
    """Record each task's expert on ``seeds``, time the stages on its chunks; the figures per task."""
    out = {}
    for task in tasks:
        times: dict[str, list[np.ndarray]] = {}
        runs = []
        for seed in seeds:
            recording = record_task(task, seed)
            t, checks = in_task_stages(robot, recording)
            for name, ms in t.items():
                times.setdefault(name, []).append(ms)
            runs.append({"seed": seed, "end": recording.end, "chunks": len(recording.chunks), **checks})
        ms = {name: np.concatenate(parts) for name, parts in times.items()}
        a, a0, b = ms["plan"], ms["plan_no_gaze"], ms["plain_mink"]
        out[task] = {
            "chunks": int(len(a)),
            "median_ms": float(np.median(a)),
            "p90_ms": float(np.percentile(a, 90)),
            "no_gaze_median_ms": float(np.median(a0)),
            "no_gaze_p90_ms": float(np.percentile(a0, 90)),
            "plain_mink_median_ms": float(np.median(b)),
            "plain_mink_p90_ms": float(np.percentile(b, 90)),
            "ratio_median": float(np.median(a) / np.median(b)),
            "ratio_p90": float(np.percentile(a, 90) / np.percentile(b, 90)),
            "gaze_ms": float(np.median(a - a0)),
            "runs": runs,
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100, help="number of chunks (default 100)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, default=None, help="write the figures here")
    parser.add_argument(
        "--tasks",
        nargs="*",
        default=list(TASKS),
        choices=TASKS,
        help="tasks whose recorded states time the controller beside the plain mink loop "
        "(default: all three; --tasks alone: none)",
    )
    parser.add_argument(
        "--seeds", type=int, nargs="+", default=[0], help="expert trials recorded per task (default: seed 0)"
    )
    args = parser.parse_args()

    robot = load_robot("astribot_s1")
    config = ControllerConfig()
    arrays = random_chunks(args.n, args.seed)
    chunks = [ActionChunk.from_array(a) for a in arrays]
    state = RobotState(q=robot.home.copy(), qd=np.zeros(robot.nq), gripper=np.zeros(2), robot=robot.name)
    raw = RawMink(robot, config)
    ctrl_mink = WholeBodyController(robot, "mink", config)
    ctrl_placo = WholeBodyController(robot, "placo", config)
    ctrl_default = WholeBodyController(robot, config=config)

    rate = config.action_rate
    names = ("a raw mink loop", "b mink backend plan", "c placo backend plan", "d retime", "e chunk to trajectory")
    stages, outputs = run_interleaved(
        {
            names[0]: lambda i, done: raw.plan(chunks[i], robot.home),
            names[1]: lambda i, done: ctrl_mink.plan(chunks[i], state),
            names[2]: lambda i, done: ctrl_placo.plan(chunks[i], state),
            names[3]: lambda i, done: retime(done[names[1]], robot.limits, rate),
            names[4]: lambda i, done: retime(
                ctrl_default.plan(ActionChunk.from_array(arrays[i]), state), robot.limits, rate
            ),
        },
        args.n,
    )
    raw_q, plans, placo_plans = outputs[names[0]], outputs[names[1]], outputs[names[2]]

    reached_mink = np.mean([p.all_reached for p in plans])
    reached_placo = np.mean([p.all_reached for p in placo_plans])
    raw_gap = max(float(np.max(np.abs(q - p.q))) for q, p in zip(raw_q, plans, strict=True))
    print(
        f"OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}; "
        f"{args.n} chunks of {HORIZON} steps, seed {args.seed}; chunks fully reached: "
        f"mink {100 * reached_mink:.0f} %, placo {100 * reached_placo:.0f} %; "
        f"max |q_raw - q_mink| = {raw_gap:.2e}"
    )
    print(f"{'stage':26s} {'median ms':>10s} {'p90 ms':>10s}")
    figures = {}
    for name, ms in stages.items():
        med, p90 = float(np.median(ms)), float(np.percentile(ms, 90))
        figures[name] = {"median_ms": med, "p90_ms": p90}
        print(f"{name:26s} {med:10.2f} {p90:10.2f}")
    e = stages[names[4]]
    med_a, med_b, med_c = (float(np.median(stages[k])) for k in names[:3])
    summary = {
        "chunk_to_trajectory_median_ms": float(np.median(e)),
        "chunk_to_trajectory_p90_ms": float(np.percentile(e, 90)),
        "mink_overhead": med_b / med_a,
        "placo_speedup": med_b / med_c,
        "n": args.n,
        "seed": args.seed,
        "horizon": HORIZON,
        "openblas_num_threads": os.environ["OPENBLAS_NUM_THREADS"],
        "reached_fraction_mink": float(reached_mink),
        "reached_fraction_placo": float(reached_placo),
        "max_raw_vs_backend_q_gap": raw_gap,
        "stages": figures,
    }
    tasks = in_task_rows(robot, tuple(args.tasks), tuple(args.seeds)) if args.tasks else {}
    if tasks:
        print(
            f"in-task states: seeds {' '.join(map(str, args.seeds))}, n_exec 15; plan = the task's "
            "controller (gaze on, the task's obstacles), plain = the plain mink loop on the same pairs and gaze"
        )
        print(
            f"{'task':10s} {'chunks':>6s} {'pairs':>5s} {'plan med':>8s} {'p90':>7s} {'no gaze':>7s} {'p90':>7s} "
            f"{'plain med':>9s} {'p90':>7s} {'ratio med':>9s} {'p90':>5s} {'gaze ms':>7s} {'plain gap':>9s}"
        )
        for task, f in tasks.items():
            pairs = "/".join(sorted({str(r["pairs"]) for r in f["runs"]}))
            same = sum(r["plain_same"] for r in f["runs"])
            print(
                f"{task:10s} {f['chunks']:6d} {pairs:>5s} {f['median_ms']:8.2f} {f['p90_ms']:7.2f} "
                f"{f['no_gaze_median_ms']:7.2f} {f['no_gaze_p90_ms']:7.2f} {f['plain_mink_median_ms']:9.2f} "
                f"{f['plain_mink_p90_ms']:7.2f} {f['ratio_median']:9.2f} {f['ratio_p90']:5.2f} "
                f"{f['gaze_ms']:7.2f} {same:9d}"
            )
        replay = max(r["replay_gap"] for f in tasks.values() for r in f["runs"])
        print(f"replayed plans vs the environment's: max |dq| = {replay:.1e}")
        summary["in_task"] = {"seeds": list(args.seeds), "tasks": tasks}
    if args.json is not None:
        args.json.write_text(json.dumps(summary, indent=2) + "\n")
    for task, f in tasks.items():
        print(
            f"in_task_controller_ms task={task} median={f['median_ms']:.2f} p90={f['p90_ms']:.2f} "
            f"plain_mink_median={f['plain_mink_median_ms']:.2f} p90={f['plain_mink_p90_ms']:.2f} "
            f"ratio_median={f['ratio_median']:.2f} ratio_p90={f['ratio_p90']:.2f} gaze_ms={f['gaze_ms']:.2f}"
        )
    print(
        f"chunk_to_trajectory_ms median={summary['chunk_to_trajectory_median_ms']:.2f} "
        f"p90={summary['chunk_to_trajectory_p90_ms']:.2f} "
        f"mink_overhead={summary['mink_overhead']:.2f} "
        f"placo_speedup={summary['placo_speedup']:.2f}"
    )


if __name__ == "__main__":
    main()
