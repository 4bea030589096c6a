"""Open the door: run the door task with a policy and report the paper's metrics.

    python examples/run_door.py                       # the scripted expert, 20 trials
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
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
# small (23-dof) QPs and splines: BLAS threads only contend with the physics loop
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from dele_wbc.errors import ConfigError  # noqa: E402
from dele_wbc.eval import EnvSpec, Factory, evaluate  # noqa: E402
from dele_wbc.tasks import make_env  # noqa: E402

# built in each worker; "dele" is the learned DELE-w0.5 policy (policy/dele), from pixels
POLICIES = {"expert": "dele_wbc.experts:DoorExpert", "dele": "dele.runner:DeleChunkPolicy"}
DEFAULT_POLICY = "expert"
VIDEO_FPS = 15.0  # frames per simulated second in the videos


def policy_factory(name: str, checkpoint: Path | None = None) -> Factory:
    if name not in POLICIES:
        raise SystemExit(f"unknown policy {name!r}; available: {', '.join(POLICIES)}")
    if name == "dele":
        return Factory(POLICIES[name], {"checkpoint": None if checkpoint is None else str(checkpoint)})
    if checkpoint is not None:
        raise SystemExit(f"--checkpoint is for --policy dele, not {name!r}")
    return Factory(POLICIES[name])


def make_policy(name: str, checkpoint: Path | None = None):
    return policy_factory(name, checkpoint).build()


def run_viewer(args) -> None:
    """One trial in MuJoCo's passive viewer (needs a display)."""
    if not os.environ.get("DISPLAY"):
        print("--viewer needs a display (DISPLAY is not set); running headless instead", file=sys.stderr)
        return
    import mujoco.viewer

    env = make_env("door", image_size=None, n_exec=args.n_exec, backend=args.backend)
    policy = make_policy(args.policy, args.checkpoint)
    obs, info = env.reset(seed=args.seed)
    policy.reset(args.seed)
    with mujoco.viewer.launch_passive(env.model, env.data) as viewer:
        done = False
        while viewer.is_running() and not done:
            obs, _, terminated, truncated, info = env.step(policy.act(obs, info))
            viewer.sync()
            done = terminated or truncated
    print(f"viewer trial: stage {info['stage']}, success {info['success']}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--policy",
        default=DEFAULT_POLICY,
        choices=POLICIES,
        help=f"policy to run (default: {DEFAULT_POLICY}); dele: the learned DELE-w0.5 policy",
    )
    parser.add_argument(
        "--checkpoint",
        type=Path,
        help="DELE checkpoint folder for --policy dele (default: the committed door checkpoint)",
    )
    parser.add_argument("--trials", type=int, default=20, help="number of trials (default: 20, the paper's)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first trial; trial i uses seed + i")
    parser.add_argument("--video", type=Path, help="write trial 0's mp4 here (trial i>0: <stem>_<i>.mp4)")
    parser.add_argument("--viewer", action="store_true", help="watch one trial in MuJoCo's viewer first")
    parser.add_argument("--json", type=Path, help="write the evaluation record (eval_info.json fields)")
    parser.add_argument(
        "--n-exec", type=int, default=15, help="action steps executed per chunk before re-planning (default: 15)"
    )
    parser.add_argument("--backend", default="mink", choices=("mink", "placo"), help="controller backend")
    parser.add_argument("--image-size", type=int, default=96, help="policy camera resolution (square)")
    parser.add_argument(
        "--workers", type=int, default=1, help="run the trials on N local worker processes (default: 1, serially)"
    )
    parser.add_argument(
        "--ray",
        nargs="?",
        const=True,
        default=None,
        metavar="ADDRESS",
        help="run the trials as Ray tasks: alone, on a local Ray instance; with 'auto' or "
        "HOST:PORT, on that cluster (needs pip install 'dele-wbc[ray]')",
    )
    parser.add_argument("--max-chunks", type=int, help="stop each trial after this many chunks (smoke tests)")
    args = parser.parse_args(argv)

    if args.viewer:
        run_viewer(args)
    env = EnvSpec(
        "door",
        n_exec=args.n_exec,
        backend=args.backend,
        image_size=(args.image_size, args.image_size),
        video_fps=VIDEO_FPS if args.video else None,
    )
    video_dir = Path(tempfile.mkdtemp(prefix="dele_wbc_video_")) if args.video else None
    start = time.perf_counter()
    try:
        result = evaluate(
            policy_factory(args.policy, args.checkpoint),
            env,
            n_trials=args.trials,
            start_seed=args.seed,
            task="door",
            video_dir=video_dir,
            video_fps=VIDEO_FPS if args.video else None,
            max_chunks=args.max_chunks,
            workers=args.workers,
            ray=args.ray,
        )
    except ConfigError as exc:
        parser.error(str(exc))
    wall = time.perf_counter() - start
    print(result.table())
    how = "serially" if args.workers == 1 else f"on {args.workers} worker processes"
    if args.ray:
        how = "on Ray" + ("" if args.ray is True else f" ({args.ray})")
    print(f"Wall time {wall:.1f} s {how}")
    if args.json:
        result.write_json(args.json)
        print(f"wrote {args.json}")
    if video_dir is not None:
        args.video.parent.mkdir(parents=True, exist_ok=True)
        for i in range(args.trials):
            src = video_dir / f"eval_episode_{i}.mp4"
            if src.exists():
                dst = args.video if i == 0 else args.video.with_name(f"{args.video.stem}_{i}{args.video.suffix}")
                shutil.move(str(src), dst)
                print(f"wrote {dst}")
        shutil.rmtree(video_dir, ignore_errors=True)
    return 0 if result.n_success == result.n_trials else 1


if __name__ == "__main__":
    sys.exit(main())
