"""Door task speed: physics alone and the whole loop, against real time.

Prints, for the robot + door scene on this machine: raw MuJoCo stepping (the robot
holding home, no rendering), and the full receding-horizon loop with the scripted
expert (controller + retiming + physics + monitor, no rendering), as a real-time
factor (simulated seconds per wall second; 1.0 = real time). Last line:
`door_speed physics_rtf=X loop_rtf=Y`.
"""

from __future__ import annotations

import argparse
import time

import mujoco

from dele_wbc.experts import DoorExpert
from dele_wbc.tasks import make_env


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds of raw physics")
    parser.add_argument("--trials", type=int, default=3, help="expert trials for the loop figure")
    args = parser.parse_args()

    env = make_env("door", image_size=None, n_exec=15)
    env.reset(seed=0)
    steps = int(args.seconds / env.model.opt.timestep)
    t0 = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(env.model, env.data)
    physics_wall = time.perf_counter() - t0
    physics_rtf = args.seconds / physics_wall

    sim_time = wall = 0.0
    for seed in range(args.trials):
        obs, info = env.reset(seed=seed)
        expert = DoorExpert()
        t0 = time.perf_counter()
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(expert.act(obs, info))
            done = terminated or truncated
        wall += time.perf_counter() - t0
        sim_time += info["sim_time"]
    loop_rtf = sim_time / wall

    print(f"{'what':44s} {'sim s':>8s} {'wall s':>8s} {'x real time':>12s}")
    print(f"{'real time (baseline)':44s} {'':>8s} {'':>8s} {1.0:12.1f}")
    label = "physics only (robot + door, 2 ms steps)"
    print(f"{label:44s} {args.seconds:8.1f} {physics_wall:8.2f} {physics_rtf:12.1f}")
    print(f"{'expert loop (QP + TOPP-RA + physics + monitor)':44s} {sim_time:8.1f} {wall:8.2f} {loop_rtf:12.1f}")
    print(f"door_speed physics_rtf={physics_rtf:.1f} loop_rtf={loop_rtf:.1f}")


if __name__ == "__main__":
    main()
