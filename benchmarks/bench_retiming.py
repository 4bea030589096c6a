"""Benchmark of dele_wbc.retiming.retime on 23-DoF x 61-waypoint chunks.

Prints median and p90 wall time per call (and the median process CPU time,
which a shared machine disturbs less) over 100 random smooth plans (fixed
seed), for three starts: at rest, continuing a previous chunk (start velocity =
the previous trajectory's end velocity at its cut, n_exec = 30, the receding-
horizon case), and a random start velocity that ignores the plan (the hardest
case). Also the share of fallbacks and of start blends, and the worst sampled
limit ratios (at 2 kHz).

    python benchmarks/bench_retiming.py [--plans 100] [--grid 2]

BLAS runs on one thread unless ``OPENBLAS_NUM_THREADS`` (or OMP/MKL) is set by the
caller, as in ``bench_wbc.py``: with OpenBLAS's default threads on the 2-core
machine, an idle worker spins after each small LAPACK call (the spline solve), so
the process uses about twice its wall time in CPU, and a busy neighbour makes
retime several times slower.
"""

from __future__ import annotations

import os

# Must precede importing numpy (see the docstring).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import logging  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import toppra.algorithm  # noqa: E402
from scipy.interpolate import CubicSpline  # noqa: E402

from dele_wbc.limits import JointLimits  # noqa: E402
from dele_wbc.plan import Plan  # noqa: E402
from dele_wbc.retiming import RetimingConfig, retime  # noqa: E402
from dele_wbc.retiming import toppra_stage as passes  # noqa: E402

N_JOINTS = 23
HORIZON = 60
RATE = 30.0
N_EXEC = 30


def make_limits(rng: np.random.Generator) -> JointLimits:
    velocity = rng.uniform(1.0, 8.0, N_JOINTS)
    acceleration = rng.uniform(5.0, 20.0, N_JOINTS)
    velocity[:3] = [0.5, 0.6, 0.8]  # a few tight (torso-like) joints
    acceleration[:3] = [2.0, 3.0, 4.0]
    return JointLimits(
        names=tuple(f"joint_{i}" for i in range(N_JOINTS)),
        lower=np.full(N_JOINTS, -np.inf),
        upper=np.full(N_JOINTS, np.inf),
        velocity=velocity,
        acceleration=acceleration,
    )


def smooth_motion(rng: np.random.Generator, steps: int) -> np.ndarray:
    """(steps + 1, n) waypoints: sums of sinusoids, speed varying from plan to plan."""
    speed = rng.uniform(0.1, 0.8)
    t = np.arange(steps + 1)[:, None] / RATE
    q = np.zeros((steps + 1, N_JOINTS))
    for _ in range(3):
        omega = rng.uniform(0.5, 3.0, N_JOINTS) * np.pi
        amplitude = rng.uniform(0.0, 0.3, N_JOINTS) * speed
        q += amplitude * np.sin(omega * t + rng.uniform(0, 2 * np.pi, N_JOINTS))
    return q - q[0] + rng.uniform(-1.0, 1.0, N_JOINTS)


def make_plan(q: np.ndarray, names: tuple[str, ...]) -> Plan:
    horizon = q.shape[0] - 1
    return Plan(
        joint_names=names,
        q=q,
        gripper=np.zeros((horizon, 2)),
        position_error=np.zeros((horizon, 2)),
        rotation_error=np.zeros((horizon, 2)),
        reached=np.ones(horizon, dtype=bool),
        joint_limited=np.zeros(horizon, dtype=bool),
        collision_limited=np.zeros(horizon, dtype=bool),
        infeasible=np.zeros(horizon, dtype=bool),
    )


def worst_ratios(traj, limits: JointLimits) -> tuple[float, float]:
    t = np.linspace(0.0, traj.duration, int(traj.duration * 2000.0) + 2)
    _, qd = traj.sample(t)
    qdd = traj.sample_qdd(t)
    return (
        float(np.max(np.abs(qd) / limits.velocity)),
        float(np.max(np.abs(qdd) / limits.acceleration)),
    )


def cases(rng: np.random.Generator, limits: JointLimits, count: int, config: RetimingConfig):
    """(name, [(plan, start_velocity), ...]) for the three kinds of start."""
    rest, continued, random_start = [], [], []
    for _ in range(count):
        motion = smooth_motion(rng, HORIZON + N_EXEC)
        plan = make_plan(motion[: HORIZON + 1], limits.names)
        rest.append((plan, None))
        cut = retime(plan, limits, RATE, config=config).cut(N_EXEC)
        q_end, v_end = cut.sample(cut.duration)
        nxt = motion[N_EXEC : N_EXEC + HORIZON + 1].copy()
        nxt[0] = q_end
        continued.append((make_plan(nxt, limits.names), v_end))
        random_start.append((plan, rng.uniform(-0.5, 0.5, N_JOINTS) * limits.velocity))
    return [
        ("at rest", rest),
        ("continued (v0 = cut end)", continued),
        ("random v0 (ignores plan)", random_start),
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plans", type=int, default=100)
    parser.add_argument("--grid", type=int, nargs="+", default=[2], help="gridpoints_per_step")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    logging.getLogger("toppra").setLevel(logging.ERROR)

    print(
        f"retime: {N_JOINTS} DoF x {HORIZON + 1} waypoints, {args.plans} plans, seed {args.seed}, "
        f"OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}"
    )
    header = (
        f"{'start':<26} {'grid':>4} {'median ms':>10} {'p90 ms':>8} {'max ms':>8} {'cpu ms':>7} "
        f"{'fallback':>9} {'blend':>7} {'dur/nom':>8} {'max v/vlim':>10} {'max a/alim':>10}"
    )
    print(header)
    print("-" * len(header))
    for per_step in args.grid:
        config = RetimingConfig(gridpoints_per_step=per_step)
        rng = np.random.default_rng(args.seed)
        limits = make_limits(rng)
        all_cases = cases(rng, limits, args.plans, config)
        retime(all_cases[0][1][0][0], limits, RATE, config=config)  # warm-up (caches)
        for name, items in all_cases:
            times, cpu, trajs = [], [], []
            for plan, v0 in items:
                t0, c0 = time.perf_counter(), time.process_time()
                trajs.append(retime(plan, limits, RATE, start_velocity=v0, config=config))
                times.append(1e3 * (time.perf_counter() - t0))
                cpu.append(1e3 * (time.process_time() - c0))
            ratios = np.array([worst_ratios(tr, limits) for tr in trajs])
            fallback = np.mean([tr.fallback for tr in trajs])
            blend = np.mean([tr.blend_duration > 0 for tr in trajs])
            stretch = np.median([tr.duration / tr.nominal_duration for tr in trajs])
            print(
                f"{name:<26} {per_step:>4} {np.median(times):>10.2f} "
                f"{np.percentile(times, 90):>8.2f} {np.max(times):>8.2f} {np.median(cpu):>7.2f} "
                f"{fallback:>9.0%} "
                f"{blend:>7.0%} {stretch:>8.2f} {ratios[:, 0].max():>10.4f} "
                f"{ratios[:, 1].max():>10.4f}"
            )

    toppra_stage(all_cases[0][1], limits)


def toppra_stage(items, limits: JointLimits) -> None:
    """The TOPP-RA stage: toppra's TOPPRA class against the project's passes, same problems."""
    constraints = passes.joint_constraints(
        np.ascontiguousarray(limits.velocity).tobytes(), np.ascontiguousarray(limits.acceleration).tobytes()
    )
    times = {"toppra.algorithm.TOPPRA": [], "dele_wbc passes": []}
    worst = 0.0
    for plan, _ in items:
        knots = np.arange(len(plan.q)) / RATE
        path = passes.SplinePath(CubicSpline(knots, plan.q, bc_type="natural"))
        grid = np.linspace(0.0, knots[-1], 2 * HORIZON + 1)
        x_max = np.ones(len(grid))
        x_max[-1] = 0.0
        t0 = time.perf_counter()
        algo = toppra.algorithm.TOPPRA(
            [*constraints, passes.PathVelocityCap(x_max)], path, gridpoints=grid, solver_wrapper="seidel"
        )
        _, sd_ref, _ = algo.compute_parameterization(0.0, 0.0)
        t1 = time.perf_counter()
        sd = passes.toppra_profile(path, grid, x_max, 0.0, constraints, False)
        t2 = time.perf_counter()
        times["toppra.algorithm.TOPPRA"].append(1e3 * (t1 - t0))
        times["dele_wbc passes"].append(1e3 * (t2 - t1))
        if sd is not None and sd_ref is not None:
            worst = max(worst, float(np.max(np.abs(sd - np.clip(sd_ref, 0.0, 1.0)))))
    print()
    print(f"TOPP-RA stage alone ({len(items)} at-rest plans, {2 * HORIZON + 1} grid points)")
    print(f"{'implementation':<26} {'median ms':>10} {'p90 ms':>8}")
    for name, ms in times.items():
        print(f"{name:<26} {np.median(ms):>10.2f} {np.percentile(ms, 90):>8.2f}")
    ratio = np.median(times["toppra.algorithm.TOPPRA"]) / np.median(times["dele_wbc passes"])
    print(f"speedup {ratio:.2f}x, max |sd - sd_toppra| = {worst:.1e}")


if __name__ == "__main__":
    main()
