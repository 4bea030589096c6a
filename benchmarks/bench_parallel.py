"""Rollouts in parallel: the same door expert trials serially, on local workers and on Ray.

Runs ``--trials`` (6) door expert trials with ``run_door.py``'s settings (n_exec 15,
96 px cameras, mink) three ways in one process: serially (the baseline), on
``--workers`` (2) local worker processes, and as Ray tasks on a local Ray instance
with as many CPUs. It prints each wall time (worker start-up included; Ray's
``ray.init`` separately), the cost of a trial (core-seconds, simulated seconds,
peak memory of a worker process) and whether the three JSON records are equal
apart from timings. ``--repeat R`` runs R rounds (serial, then local workers;
Ray in the first round only, whose workers would be warm later) and reports the
median round's speedup: on a shared machine a neighbour's job then slows both
runs of a round alike. Last line:
``parallel_rollouts workers=2 speedup=X ray_speedup=Y identical=True|False``.
"""

from __future__ import annotations

import os

# one thread for BLAS, as the workers have: the serial baseline runs the same code the same way
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
os.environ.setdefault("MUJOCO_GL", "egl")  # the cameras render headless, display or not

import argparse  # noqa: E402
import hashlib  # noqa: E402
import resource  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from dele_wbc.eval import EnvSpec, Factory, evaluate, without_timings  # noqa: E402
from dele_wbc.eval.worker import WORKER_ENV  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def sources_digest() -> str:
    """A digest of the code and robot files the workers import (to see them change mid-run)."""
    h = hashlib.sha1()
    for path in sorted([*ROOT.glob("dele_wbc/**/*.py"), *ROOT.glob("robots/**/*.*")]):
        h.update(str(path).encode() + path.read_bytes())
    return h.hexdigest()


def differences(a: dict, b: dict) -> list[str]:
    """Where two records (without timings) differ: per trial and field, then the rest."""
    out = []
    for x, y in zip(a["per_episode"], b["per_episode"], strict=True):
        fields = {k: (x[k], y.get(k)) for k in x if x[k] != y.get(k)}
        if fields:
            out.append(f"seed {x['seed']}: " + ", ".join(f"{k} {u!r} vs {v!r}" for k, (u, v) in fields.items()))
    rest = [k for k in a if k != "per_episode" and a[k] != b.get(k)]
    return out + ([f"also {', '.join(rest)}"] if rest else [])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=6)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--image-size", type=int, default=96)
    parser.add_argument("--no-ray", action="store_true", help="skip the Ray run (ray_speedup=nan)")
    parser.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="rounds of serial then local workers (Ray in the first); speedup: the median round's",
    )
    args = parser.parse_args()

    env = EnvSpec("door", n_exec=15, image_size=(args.image_size, args.image_size))
    policy = Factory("dele_wbc.experts:DoorExpert")

    def run(**kwargs):
        t0 = time.perf_counter()
        result = evaluate(policy, env, n_trials=args.trials, progress=False, **kwargs)
        return result, time.perf_counter() - t0

    digest = sources_digest()
    ray_mod, ray_start_s = None, float("nan")
    rounds = []  # (serial s, local workers s, Ray s): side by side in time, so a busy neighbour hits all alike
    try:
        for k in range(max(1, args.repeat)):
            serial, serial_k = run()
            pool, pool_k = run(workers=args.workers)
            ray_k = float("nan")
            if not args.no_ray and k == 0:  # once: later rounds would find Ray's workers warm
                import ray as ray_mod  # started here: its daemons would slow the other runs

                t0 = time.perf_counter()
                ray_mod.init(
                    num_cpus=args.workers,
                    include_dashboard=False,
                    runtime_env={"env_vars": dict(WORKER_ENV)},
                    logging_level="warning",
                )
                ray_start_s = time.perf_counter() - t0
                on_ray, ray_k = run(ray=True)
                ray_mod.shutdown()
            rounds.append((serial_k, pool_k, ray_k))
    finally:
        if ray_mod is not None and ray_mod.is_initialized():
            ray_mod.shutdown()
    worker_rss_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    records = [without_timings(serial.to_json()), without_timings(pool.to_json())]
    if ray_mod is not None:
        records.append(without_timings(on_ray.to_json()))
    serial_s = statistics.median(r[0] for r in rounds)
    pool_s = statistics.median(r[1] for r in rounds)
    ray_s = rounds[0][2]
    speedup = statistics.median(r[0] / r[1] for r in rounds)
    ray_speedup = rounds[0][0] / ray_s
    identical = all(r == records[0] for r in records[1:])
    if sources_digest() != digest:
        print(
            "  warning: dele_wbc/ or robots/ changed during the run (a shared working tree?): "
            "later runs imported other code, so the records need not agree"
        )
    labels = ["serial", f"{args.workers} workers", "Ray"]
    for label, record in zip(labels[1 : len(records)], records[1:], strict=True):
        for line in differences(records[0], record):
            print(f"  {label} differs from serial: {line}")

    n = args.trials
    sim = sum(t.sim_time for t in serial.trials)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"door expert, {n} trials (seeds 0..{n - 1}), n_exec 15, {args.image_size} px cameras; "
        f"{os.cpu_count()} cores, load average {load:.1f} at the end"
        + (f"; medians of {args.repeat} rounds" if args.repeat > 1 else "")
    )
    if len(rounds) > 1:
        print(
            "  rounds (serial s, workers s, speedup): "
            + "; ".join(f"{a:.1f}, {b:.1f}, {a / b:.2f}" for a, b, _ in rounds)
        )
    print(f"  outcomes: {serial.n_success}/{n} successes, stages {[t.highest_stage for t in serial.trials]}")
    print(f"{'run':34s} {'wall s':>8s} {'s/trial':>8s} {'speedup':>8s}")
    print(f"{'serial (baseline)':34s} {serial_s:8.2f} {serial_s / n:8.2f} {1.0:8.2f}")
    print(f"{f'{args.workers} local workers (spawn incl.)':34s} {pool_s:8.2f} {pool_s / n:8.2f} {speedup:8.2f}")
    if not args.no_ray:
        print(
            f"{f'Ray, {args.workers} CPUs (tasks incl. workers)':34s} {ray_s:8.2f} {ray_s / n:8.2f} {ray_speedup:8.2f}"
        )
        print(f"{'Ray start-up (ray.init, separate)':34s} {ray_start_s:8.2f}")
    print(
        f"cost per trial: {serial_s / n:.2f} core-s for {sim / n:.1f} s simulated "
        f"({sim / serial_s:.1f}x real time per core); worker process peak RSS {worker_rss_mb:.0f} MB"
    )
    print(f"records equal apart from timings (serial, workers{', Ray' if not args.no_ray else ''}): {identical}")
    print(
        f"parallel_rollouts workers={args.workers} speedup={speedup:.2f} "
        f"ray_speedup={ray_speedup:.2f} identical={identical}"
    )


if __name__ == "__main__":
    main()
