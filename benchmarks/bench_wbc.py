"""Whole-body control speed: chunk -> QP waypoints -> retimed trajectory, per stage.

Run: ``python benchmarks/bench_wbc.py [--n 100] [--json PATH]``.

All stages run on the same ``n`` random reachable 60-step chunks (fixed seed):
smooth small deltas from the home posture, both arms, per step at most 5 mm per
translation component and 0.02 rad per rotation component. Stages:

a. ``raw mink``: the loop a mink user would write, with the tasks, costs, limits,
   dt and stopping rule of the project's mink backend (same numbers, from
   ``ControllerConfig`` and the robot): per waypoint set both ``FrameTask``
   targets, then up to ``max_iterations`` times ``mink.solve_ik`` (daqp) with
   ``ConfigurationLimit``, ``VelocityLimit`` and ``CollisionAvoidanceLimit`` and
   ``integrate_inplace``, stopping once both arms are within tolerance. The
   collision limit gets ``gain = 0.85 dt``: mink divides its bound by dt while the
   QP variable is a displacement, and the backend computes the rows with dt = 1,
   so this is the same constraint (the timing does not depend on it).
b. ``WholeBodyController(robot, "mink").plan`` (includes the state checks, the
   anchor, the targets, the flags and the backend's collision guard).
c. the same with the placo backend.
d. ``retime(plan, robot.limits, 30.0)`` on the plans of b.
e. end to end with the default backend: ``ActionChunk.from_array`` + plan + retime.

BLAS runs on one thread unless ``OPENBLAS_NUM_THREADS`` (or OMP/MKL) is set by the
caller (see the note at the imports). Each stage is warmed up on 3 chunks first; the
stages are interleaved (all five on chunk i, then chunk i + 1) so that they share the
machine's load. The last line printed is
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
from pathlib import Path  # noqa: E402

import mink  # noqa: E402
import numpy as np  # noqa: E402

from dele_wbc.actions import ActionChunk, ChunkAnchor  # noqa: E402
from dele_wbc.controller import ControllerConfig, WholeBodyController, base_pose  # noqa: E402
from dele_wbc.controller.mink_backend import controller_model, posture_costs  # noqa: E402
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


class RawMink:
    """Stage a: the plain mink loop, built with the backend's numbers."""

    def __init__(self, robot, config: ControllerConfig):
        self.config = config
        self.model = controller_model(robot)
        self.configuration = mink.Configuration(self.model)
        self.ix = robot.mujoco_indices_joints_only(self.model)
        self.dt = 1.0 / (config.action_rate * config.max_iterations)
        nv = self.model.nv
        self.frame_tasks = [
            mink.FrameTask(
                site,
                "site",
                position_cost=config.position_cost,
                orientation_cost=config.orientation_cost,
                lm_damping=0.0,
            )
            for site in robot.ee_sites
        ]
        cost = np.zeros(nv)
        cost[self.ix] = posture_costs(robot, config)
        posture = mink.PostureTask(self.model, cost=cost)
        home = np.zeros(self.model.nq)
        home[self.ix] = robot.home
        posture.set_target(home)
        damping = np.zeros(nv)
        damping[self.ix[robot.group_index("chassis")]] = config.chassis_damping
        self.tasks = [*self.frame_tasks, posture, mink.DampingTask(self.model, damping)]
        self.limits = [
            mink.ConfigurationLimit(self.model),
            mink.VelocityLimit(self.model, dict(zip(robot.joint_names, robot.limits.velocity, strict=True))),
            mink.CollisionAvoidanceLimit(
                self.model,
                list(robot.collision_pairs),
                gain=0.85 * self.dt,
                minimum_distance_from_collisions=config.collision_margin,
                collision_detection_distance=config.collision_detection,
            ),
        ]
        self.sites = [self.model.site(s).id for s in robot.ee_sites]
        self.robot = robot

    def plan(self, chunk: ActionChunk, q_start: np.ndarray) -> np.ndarray:
        cfg, conf, dt = self.config, self.configuration, self.dt
        full = np.zeros(self.model.nq)
        full[self.ix] = q_start
        conf.update(full)
        data = conf.data
        ee = np.zeros((2, 4, 4))
        ee[:, 3, 3] = 1.0
        for a, sid in enumerate(self.sites):
            ee[a, :3, :3] = data.site_xmat[sid].reshape(3, 3)
            ee[a, :3, 3] = data.site_xpos[sid]
        targets = chunk.to_targets(ChunkAnchor(ee, base_pose(self.robot, q_start)))
        q = np.empty((chunk.horizon + 1, len(self.ix)))
        q[0] = q_start
        for k, target in enumerate(targets):
            for task, T in zip(self.frame_tasks, target, strict=True):
                task.set_target(mink.SE3.from_matrix(T))
            for _ in range(cfg.max_iterations):
                v = mink.solve_ik(conf, self.tasks, dt, cfg.solver, cfg.damping, limits=self.limits)
                conf.integrate_inplace(v, dt)
                done = True
                for sid, T in zip(self.sites, target, strict=True):
                    dp = np.linalg.norm(data.site_xpos[sid] - T[:3, 3])
                    R = data.site_xmat[sid].reshape(3, 3).T @ T[:3, :3]
                    angle = np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))
                    done &= dp < cfg.position_tolerance and angle < cfg.orientation_tolerance
                if done:
                    break
            q[k + 1] = conf.q[self.ix]
        return q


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100, help="number of chunks (default 100)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, default=None, help="write the figures here")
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
    if args.json is not None:
        args.json.write_text(json.dumps(summary, indent=2) + "\n")
    print(
        f"chunk_to_trajectory_ms median={summary['chunk_to_trajectory_median_ms']:.2f} "
        f"p90={summary['chunk_to_trajectory_p90_ms']:.2f} "
        f"mink_overhead={summary['mink_overhead']:.2f} "
        f"placo_speedup={summary['placo_speedup']:.2f}"
    )


if __name__ == "__main__":
    main()
