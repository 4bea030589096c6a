"""Real-time factor of the add-ice task: the whole expert loop and the physics alone, on one core.

Run: ``python benchmarks/bench_ice_rtf.py [--seeds 0 1] [--chunks N]``. Per seed the
scripted expert runs its trial (or its first ``--chunks`` chunks) through the whole stack
(expert, controller, retimer, physics, monitor); the loop's CPU time
(``time.process_time``, which a neighbour on another core does not inflate the way it
does wall time) is set against the simulated time. Beside it, the baseline: the physics
alone, ``mj_step`` on the same scene from the trial's last state, per step (the target
and the measured figures: ``docs/benchmarks.md``). Last line:
``ice_rtf loop_min=X loop_max=Y physics=Z``.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from dele_wbc.experts.ice import IceExpert
from dele_wbc.tasks import make_env


def loop_rtf(seed: int, chunks: int | None) -> tuple[float, float, float, float, bool]:
    """(simulated s, CPU s, physics us per step, the timestep in us, success) of the expert's trial on ``seed``."""
    env = make_env("ice", n_exec=15, image_size=None)
    expert = IceExpert()
    obs, info = env.reset(seed=seed)
    expert.reset(seed)
    start, sim0, n = time.process_time(), env.data.time, 0
    done = False
    while not done and (chunks is None or n < chunks):
        obs, _, terminated, truncated, info = env.step(expert.act(obs, info))
        done, n = terminated or truncated, n + 1
    cpu, sim = time.process_time() - start, env.data.time - sim0
    steps = 2000
    t0 = time.process_time()
    for _ in range(steps):
        mujoco.mj_step(env.model, env.data)
    physics_us = (time.process_time() - t0) / steps * 1e6
    timestep_us = env.model.opt.timestep * 1e6
    env.close()
    return sim, cpu, physics_us, timestep_us, bool(info.get("success"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--chunks", type=int, default=None, help="stop each trial after this many chunks")
    args = parser.parse_args()
    rows = []
    print(f"{'seed':>4} {'sim [s]':>8} {'CPU [s]':>8} {'loop x':>7} {'physics us/step':>16} {'physics x':>9} success")
    for seed in args.seeds:
        sim, cpu, us, timestep_us, ok = loop_rtf(seed, args.chunks)
        rows.append((sim / cpu, timestep_us / us))
        print(f"{seed:>4} {sim:8.1f} {cpu:8.1f} {sim / cpu:7.2f} {us:16.0f} {timestep_us / us:9.1f} {ok}")
    loop = np.array([r[0] for r in rows])
    physics = float(np.median([r[1] for r in rows]))
    print(f"ice_rtf loop_min={loop.min():.2f} loop_max={loop.max():.2f} physics={physics:.1f}")


if __name__ == "__main__":
    main()
