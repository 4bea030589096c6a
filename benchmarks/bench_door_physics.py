"""Physics speed of the door-only scene: steps per second and real-time factor.

Run: ``python benchmarks/bench_door_physics.py [--steps N]``. Three phases of
the door task are timed separately, since contacts change the cost: at rest,
pushed against the latch (bolt-keeper contact active), and swinging open
(lever held turned, door pushed).
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from dele_wbc.tasks.door import DoorConfig, door_ids, door_scene_spec


def bench(steps: int, push: float, lever_torque: float) -> tuple[float, int]:
    """Steps/s of ``mj_step`` under a constant push (+x, at the handle) and lever torque."""
    model = door_scene_spec(DoorConfig()).compile()
    data = mujoco.MjData(model)
    ids = door_ids(model)
    mujoco.mj_forward(model, data)
    force = np.array([push, 0.0, 0.0])
    arm = data.site_xpos[ids.handle_site] - data.xipos[ids.leaf_body]
    # Held constant in the leaf's closed frame: cheap, and enough for timing.
    data.xfrc_applied[ids.leaf_body] = np.concatenate([force, np.cross(arm, force)])
    data.qfrc_applied[ids.lever_dof] = lever_torque
    for _ in range(100):  # warm up, settle the contacts
        mujoco.mj_step(model, data)
    start = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, data)
    elapsed = time.perf_counter() - start
    return steps / elapsed, data.ncon


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    args = parser.parse_args()
    timestep = door_scene_spec().compile().opt.timestep
    print(f"door-only scene, timestep {timestep * 1e3:.0f} ms, {args.steps} steps per phase")
    for name, push, torque in [
        ("at rest", 0.0, 0.0),
        ("pushed, latched", 30.0, 0.0),
        ("pushed, lever turned", 30.0, 3.0),
    ]:
        rate, ncon = bench(args.steps, push, torque)
        print(f"  {name:22s} {rate:10.0f} steps/s  {rate * timestep:7.1f} x real time  ({ncon} contacts at the end)")


if __name__ == "__main__":
    main()
