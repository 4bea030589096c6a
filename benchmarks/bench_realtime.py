"""Real-time execution on the door: the robot's idle time per chunk and the chunk joins, for
synchronous execution, asynchronous execution without real-time chunking and with it, at
latencies of 0, 100, 200 and 300 milliseconds; and the policy server's round trip beside
in-process inference.

Two measurements, both on the door from ``--seed``, ``--chunks`` chunks per setting:

- **joins**, in simulated time (deterministic): ``TaskEnv(execution=AsyncExecution(
  LatencyModel(L)))``; synchronous is the same environment at zero latency (which reproduces
  the synchronous record exactly). Per setting the largest jump at a join of the commanded
  joint position, velocity (``|dqd_i| / v_i``) and acceleration (``|dqdd_i| / a_i``),
  against the robot's limits (1 = the limit);
- **idle time**, on the wall clock: asynchronous rows run the
  :class:`~dele_wbc.realtime.ThreadedRunner` on the door's MuJoCo model advanced by the
  wall clock, the latency injected as a sleep added to each request; the idle time is the
  servo time spent at rest at a trajectory's end waiting for the next (the first chunk's
  start aside), and the peaks of the commanded joint velocity and acceleration over every
  servo sample, against the limits. Synchronous execution waits for every request: its idle
  time per chunk is the measured policy, controller and retimer time plus the injected latency.

"With RTC" needs a policy with ``act_with_prefix`` (the DELE policy's real-time chunking);
"without RTC" asks the same policy with ``act``. Rows a policy cannot give print ``n/a``.
The server row needs ``dele.serve`` (``round_trip_overhead``); without it, ``n/a``.

Policies: ``--policy dele`` (the default: the committed DELE door checkpoint, torch on one
thread) or ``--policy expert`` (the door's scripted expert, privileged, no RTC). Last line::

    realtime idle_ms_sync=X idle_ms_async=Y join_jump_ratio=Z server_overhead_ms=W

X: synchronous idle time per chunk at zero latency; Y: the largest asynchronous idle time per chunk
over every latency, with and without RTC; Z: the largest commanded-velocity jump at an
asynchronous join against the velocity limits; W: the server's median overhead per chunk
on the loopback (round trip less the policy's own time).
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

from dele_wbc.eval import Factory, run_trial  # noqa: E402
from dele_wbc.realtime import AsyncExecution, LatencyModel, ThreadedRunner, WallClockRobot  # noqa: E402
from dele_wbc.tasks import expert_path, make_env  # noqa: E402

LATENCIES = (0.0, 100.0, 200.0, 300.0)


class WithoutRTC:
    """The policy asked with ``act`` only (no ``act_with_prefix``)."""

    def __init__(self, policy):
        self.policy = policy
        self.name = policy.name if hasattr(policy, "name") else type(policy).__name__
        self.privileged = bool(getattr(policy, "privileged", False))

    def reset(self, seed):
        self.policy.reset(seed)

    def act(self, obs, info):
        return self.policy.act(obs, info)


class Slowed:
    """A policy whose every request takes ``latency_ms`` longer (the injected latency)."""

    def __init__(self, policy, latency_ms: float):
        self.policy, self.latency_s = policy, latency_ms / 1e3
        self.name = getattr(policy, "name", "policy")
        self.privileged = bool(getattr(policy, "privileged", False))
        if callable(getattr(policy, "act_with_prefix", None)):
            self.act_with_prefix = self._act_with_prefix

    def reset(self, seed):
        self.policy.reset(seed)

    def act(self, obs, info):
        time.sleep(self.latency_s)
        return self.policy.act(obs, info)

    def _act_with_prefix(self, obs, info, prefix):
        time.sleep(self.latency_s)
        return self.policy.act_with_prefix(obs, info, prefix)


class Joins:
    """A trial observer that keeps every chunk's ``info["join"]``."""

    def __init__(self):
        self.joins = []

    def start(self, trial, obs, info):
        pass

    def chunk(self, chunk, obs, reward, info):
        if info.get("join") is not None:
            self.joins.append(info["join"])

    def finish(self, record):
        return None


def build_policy(name: str):
    if name == "dele":
        import torch

        torch.set_num_threads(1)
        return Factory("dele.runner:DeleChunkPolicy").build()
    return Factory(expert_path("door")).build()


def env_options(name: str) -> dict:
    return {"image_size": None} if name == "expert" else {}


def sim_time_joins(policy, name: str, latency_ms: float, chunks: int, seed: int):
    """``(largest jumps (position, velocity ratio, acceleration ratio), run)`` of one setting in simulated time."""
    env = make_env("door", n_exec=15, execution=AsyncExecution(LatencyModel(latency_ms)), **env_options(name))
    observer = Joins()
    try:
        run = run_trial(policy, env, seed, 0, max_chunks=chunks, observer=observer)
    finally:
        env.close()
    joins = observer.joins
    if not joins:
        return (float("nan"),) * 3, run
    worst = (
        max(j.position_jump for j in joins),
        max(j.velocity_ratio for j in joins),
        max(j.acceleration_ratio for j in joins),
    )
    return worst, run


def wall_clock_idle(policy, name: str, latency_ms: float, chunks: int, seed: int):
    """``(idle ms per chunk, late chunks, median request ms, peak |qd| / v, peak |qdd| / a)`` of the
    threaded runner on the wall clock (the peaks over every commanded servo sample)."""
    env = make_env("door", n_exec=15, **env_options(name))
    try:
        env.reset(seed=seed)
        policy.reset(seed)
        wall = WallClockRobot(env.sim)

        def observe():
            with wall.lock:
                obs = env._observe()
                info = env._info({}) if getattr(policy, "privileged", False) else None
            return obs, info

        runner = ThreadedRunner(
            env.robot,
            env.controller,
            wall,
            Slowed(policy, latency_ms),
            observe,
            action_spec=env.action_spec,
            horizon=env.horizon,
            n_exec=env.n_exec,
            action_rate=env.action_rate,
            latency_ms=latency_ms,
        )
        report = runner.run(n_chunks=chunks + 1, timeout_s=60.0 + 2.0 * chunks)
    finally:
        env.close()
    idle_ms = 1e3 * report.idle_ticks * wall.servo_dt / max(1, report.chunks - 1)
    request = float(np.median(report.request_ms)) if report.request_ms else float("nan")
    limits = env.robot.limits
    peak_v = float((np.abs(np.array(report.qd_cmd)) / limits.velocity).max())
    peak_a = float((np.abs(np.array(report.qdd_cmd)) / limits.acceleration).max())
    return idle_ms, report.late, request, peak_v, peak_a


def server_overhead(chunks: int):
    """``(overhead, in-process, round trip)`` medians [ms], or None without ``dele.serve``."""
    try:
        from dele.serve.overhead import round_trip_overhead
    except ImportError:
        return None
    result = round_trip_overhead(chunks=chunks)
    return result.overhead_ms, result.in_process_ms, result.remote_ms


def fmt(x: float | None, digits: int = 2) -> str:
    return "n/a" if x is None or (isinstance(x, float) and np.isnan(x)) else f"{x:.{digits}f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--policy", choices=("expert", "dele"), default="dele")
    parser.add_argument("--chunks", type=int, default=4, help="chunks per setting (default 4)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--latencies", type=float, nargs="+", default=list(LATENCIES), metavar="MS")
    parser.add_argument("--server-chunks", type=int, default=10, help="chunks each way for the server row")
    args = parser.parse_args()

    policy = build_policy(args.policy)
    has_rtc = callable(getattr(policy, "act_with_prefix", None))
    modes = {"async": WithoutRTC(policy), "async+rtc": policy if has_rtc else None}
    print(f"door, policy {args.policy}, seed {args.seed}, {args.chunks} chunks per setting")
    header = (
        f"{'mode':<10} {'latency':>8} {'idle/chunk':>11} {'late':>5} {'request':>8} "
        f"{'pos jump':>9} {'vel jump':>9} {'acc jump':>9} {'peak vel':>9} {'peak acc':>9}"
    )
    print(header)
    print(
        f"{'':<10} {'[ms]':>8} {'[ms]':>11} {'':>5} {'[ms]':>8} {'[rad|m]':>9} {'/ limit':>9} {'/ limit':>9} "
        f"{'/ limit':>9} {'/ limit':>9}"
    )

    (sync_pos, sync_vel, sync_acc), sync_run = sim_time_joins(
        WithoutRTC(policy), args.policy, 0.0, args.chunks, args.seed
    )
    lat = sync_run.latency
    compute = [p + c + r for p, c, r in zip(lat["policy"], lat["controller"], lat["retiming"], strict=False)]
    sync_compute = float(np.mean(compute)) if compute else float("nan")
    for latency in args.latencies:
        print(
            f"{'sync':<10} {latency:8.0f} {sync_compute + latency:11.1f} {'-':>5} {sync_compute:8.1f} "
            f"{sync_pos:9.2e} {sync_vel:9.2e} {sync_acc:9.3f} {'-':>9} {'-':>9}"
        )
    idle_async, vel_async = [], []
    for mode, asked in modes.items():
        for latency in args.latencies:
            if asked is None:
                print(f"{mode:<10} {latency:8.0f} {'n/a':>11} {'n/a':>5} {'n/a':>8}" + f" {'n/a':>9}" * 5)
                continue
            (pos, vel, acc), _ = sim_time_joins(asked, args.policy, latency, args.chunks, args.seed)
            idle, late, request, peak_v, peak_a = wall_clock_idle(asked, args.policy, latency, args.chunks, args.seed)
            idle_async.append(idle)
            if not np.isnan(vel):
                vel_async.append(vel)
            print(
                f"{mode:<10} {latency:8.0f} {idle:11.1f} {late:5d} {request:8.1f} {pos:9.2e} {vel:9.2e} {acc:9.3f} "
                f"{peak_v:9.3f} {peak_a:9.3f}"
            )

    server = server_overhead(args.server_chunks)
    if server is None:
        print("server: n/a (dele.serve is not installed)")
    else:
        overhead, local, remote = server
        print(f"server: overhead {overhead:.2f} ms per chunk (in process {local:.1f} ms, round trip {remote:.1f} ms)")
    print(
        f"realtime idle_ms_sync={fmt(sync_compute, 1)} idle_ms_async={fmt(max(idle_async) if idle_async else None, 1)} "
        f"join_jump_ratio={fmt(max(vel_async) if vel_async else None, 3)} "
        f"server_overhead_ms={fmt(None if server is None else server[0])}"
    )


if __name__ == "__main__":
    main()
