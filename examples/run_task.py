"""Run a task (or every registered task) with a policy and report the paper's metrics.

    python examples/run_task.py --task door                 # the door: the learned DELE-w0.5, 20 trials
    python examples/run_task.py --task pepsi --workers 2    # trials on 2 local worker processes
    python examples/run_task.py --task all                  # every registered task, then the macro table
    python examples/run_task.py --task door --policy expert # the door's scripted expert
    python examples/run_task.py --task door --async --latency-ms 200  # chunks switched in while the robot moves

The options are ``run_door.py``'s (it stays, for the door alone). Each trial runs
the chunk interface end to end (60-step chunks, whole-body QP, TOPP-RA, MuJoCo,
``--n-exec`` steps per chunk); trial i runs on seed ``--seed + i``. Per task it
prints each trial and the summary table (Prog., Succ., stage reach, latency);
with ``--task all`` it ends with the macro table: each task's Prog. and Succ.,
its mean completion time, and the paper's two aggregate columns, Macro Prog.
(the mean of the tasks' Prog., each task with equal weight whatever its number
of stages) and Overall Succ. (all successes over all trials), beside the paper's
DELE-w0.5 figures. A task that is not registered is not in ``all``.

Trials run on local worker processes, one per usable core by default
(``--workers``); the record is the same for any number of workers. Bad options,
an unwritable ``--json``, ``--video`` or ``--rerun`` path, ``--rerun`` without
rerun-sdk and a checkpoint that does not load stop it before the first trial
(status 2); an evaluation that ran exits 0
whatever its success rate (``--fail-under`` for a gate); Ctrl-C writes the
record of the trials that finished and exits 130 (``--help`` lists the statuses).

``--async`` executes the chunks asynchronously (docs/realtime.md): the next chunk
is requested while the current one runs and switches in ``--latency-ms`` later
(plus a seeded ``--latency-jitter-ms``, or the measured wall-clock time of the
policy, the controller and the retimer with ``--latency-measured``), in simulated
time. The fixed and seeded latencies give the same record serially, on workers and
on Ray; the measured one depends on the machine.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
# small (23-dof) QPs and splines: BLAS threads only contend with the physics loop
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from run_async import add_async_options, describe_latency, execution_from, rtc_from  # noqa: E402 (examples/ is on sys.path)
from run_support import (  # noqa: E402 (examples/: the script's own folder is on sys.path)
    EXIT_STATUSES,
    check_checkpoint,
    default_workers,
    failed,
    is_policy_error,
    move_videos,
    positive_int,
    rate,
    rerun_writer,
    seed_int,
    writable_problem,
    write_record,
)

from dele_wbc.errors import ConfigError, DeleWbcError, RolloutInterrupted  # noqa: E402
from dele_wbc.eval import EnvSpec, EvalResult, Factory, evaluate, macro_summary  # noqa: E402
from dele_wbc.eval.rerun_log import ENV_OVERRIDES as RERUN_ENV  # noqa: E402
from dele_wbc.eval.rerun_log import require_rerun  # noqa: E402
from dele_wbc.eval.seeds import NAMED as SEED_SETS  # noqa: E402
from dele_wbc.tasks import expert_path, make_env, task_names  # noqa: E402

POLICIES = ("expert", "dele", "remote")
DELE_POLICY = "dele.runner:DeleChunkPolicy"
REMOTE_POLICY = "dele_wbc.remote:RemotePolicy"
RERUN_OBSERVER = "dele_wbc.eval.rerun_log:RerunObserver"
DEFAULT_POLICY = {"door": "dele"}
"""A task's default policy where it is not the scripted expert: the door's committed
DELE checkpoint (its success rate on the final set is in docs/experiments/)."""
VIDEO_FPS = 15.0  # frames per simulated second in the videos

PAPER_DELE = {  # DELE-w0.5 on the real robot (the paper's main table and completion times)
    "door": (95.0, 80.0, 16.66),
    "pepsi": (82.0, 65.0, 45.92),
    "microwave": (85.0, 60.0, 39.50),
    "ice": (63.3, 45.0, 46.27),
}
"""task: (Prog. %, Succ. %, mean completion time of the successes [s])."""
PAPER_MACRO = (81.3, 62.5)
"""The paper's Macro Prog. and Overall Succ. over its four tasks (door, Pepsi, add ice, microwave)."""


def policy_factory(
    name: str | None,
    task: str,
    checkpoint: Path | None = None,
    euler_steps: int | None = None,
    server: str | None = None,
    rtc: dict[str, object] | None = None,
) -> Factory:
    """The policy ``name`` for ``task`` (None: the task's default, ``DEFAULT_POLICY`` or its
    expert; ``remote``: the policy server at ``server``); ``rtc``: the DELE sampler's
    real-time chunking fields (``--rtc-*``), for ``dele`` only."""
    name = ("remote" if server is not None else DEFAULT_POLICY.get(task, "expert")) if name is None else name
    if (name == "remote") != (server is not None):
        raise ConfigError("--policy remote and --server ws://HOST:PORT go together")
    if rtc and name != "dele":
        raise ConfigError(f"the --rtc-* options set the DELE sampler; policy {name!r} has none here")
    if name == "remote":
        if checkpoint is not None or euler_steps is not None:
            raise ConfigError("--checkpoint and --euler-steps are the server's (python -m dele.serve)")
        return Factory(REMOTE_POLICY, {"url": server})
    if name == "dele":
        if euler_steps is not None and euler_steps < 1:
            raise ConfigError(f"--euler-steps must be a positive int, got {euler_steps}")
        kwargs = {"checkpoint": None if checkpoint is None else str(checkpoint), "steps": euler_steps}
        return Factory(DELE_POLICY, {**kwargs, "rtc": dict(rtc)} if rtc else kwargs)
    if checkpoint is not None or euler_steps is not None:
        raise ConfigError(f"--checkpoint and --euler-steps are for --policy dele, not {name!r}")
    path = expert_path(task)
    if path is None:
        raise ConfigError(f"task {task!r} has no scripted expert")
    return Factory(path)


def run_viewer(task: str, args) -> None:
    """One trial in MuJoCo's passive viewer (needs a display)."""
    if not os.environ.get("DISPLAY"):
        print("--viewer needs a display (DISPLAY is not set); running headless instead", file=sys.stderr)
        return
    import mujoco.viewer

    env = make_env(task, image_size=None, n_exec=args.n_exec, backend=args.backend)
    policy = policy_factory(args.policy, task, args.checkpoint, args.euler_steps, args.server, args.rtc).build()
    obs, info = env.reset(seed=args.seed)
    policy.reset(args.seed)
    with mujoco.viewer.launch_passive(env.model, env.data) as viewer:
        done = False
        while viewer.is_running() and not done:
            obs, _, terminated, truncated, info = env.step(policy.act(obs, info))
            viewer.sync()
            done = terminated or truncated
    print(f"viewer trial: stage {info['stage']}, success {info['success']}")


def run_one(task: str, args, video: Path | None, rrd: Path | None = None) -> EvalResult:
    """Evaluate the policy on one task; videos to ``video``, Rerun recordings to ``rrd``
    (trial i > 0: ``<stem>_<i>``).

    The videos of the trials that finished are moved there even when the run
    stops (Ctrl-C, an error); one that cannot be moved stays in a temporary
    folder, which a line on stderr names (``args.problems`` counts it). Each
    recording is written as its trial finishes.
    """
    env = EnvSpec(
        task,
        overrides=RERUN_ENV if rrd else {},
        n_exec=args.n_exec,
        backend=args.backend,
        image_size=(args.image_size, args.image_size),
        video_fps=VIDEO_FPS if video else None,
        execution=args.execution,
    )
    video_dir = Path(tempfile.mkdtemp(prefix="dele_wbc_video_")) if video else None
    try:
        return evaluate(
            policy_factory(args.policy, task, args.checkpoint, args.euler_steps, args.server, args.rtc),
            env,
            n_trials=args.trials,
            start_seed=args.seed,
            task=task,
            video_dir=video_dir,
            video_fps=VIDEO_FPS if video else None,
            max_chunks=args.max_chunks,
            workers=args.workers,
            ray=args.ray,
            observer=Factory(RERUN_OBSERVER) if rrd else None,
            on_trial=rerun_writer(rrd, args) if rrd else None,
        )
    finally:
        if video_dir is not None:
            args.problems += move_videos(video_dir, video, args.trials)


def macro_table(results: list[EvalResult]) -> str:
    """Per task Prog., Succ., mean completion time; then Macro Prog. and Overall Succ.; the paper's beside."""
    summary = macro_summary(results)
    lines = [
        f"{'task':<11} {'Prog. %':>8} {'Succ. %':>8} {'succ':>7} {'95 % interval':>13} {'time [s]':>9}   "
        f"{'paper Prog.':>11} {'Succ.':>6} {'time [s]':>9}",
    ]

    def interval(low: float, high: float) -> str:
        return f"{f'{low:.1f}-{high:.1f}':>13}"

    for r in results:
        ct = r.completion_time_mean
        time_s = f"{ct:9.2f}" if ct is not None else f"{'-':>9}"
        paper = PAPER_DELE.get(r.task)
        ref = f"{paper[0]:11.1f} {paper[1]:6.1f} {paper[2]:9.2f}" if paper else f"{'-':>11} {'-':>6} {'-':>9}"
        count = f"{r.n_success}/{r.n_trials}"
        lines.append(
            f"{r.task:<11} {r.progress:8.1f} {r.success_rate:8.1f} {count:>7} "
            f"{interval(*r.success_interval)} {time_s}   {ref}"
        )
    count = f"{summary['n_success']}/{summary['n_trials']}"
    lines += [
        f"{'Macro Prog.':<11} {summary['macro_progress']:8.1f} {'':>8} {'':>7} {'':>13} {'':>9}   "
        f"{PAPER_MACRO[0]:11.1f}   (paper: its 4 tasks)",
        f"{'Overall':<11} {'':>8} {summary['overall_success']:8.1f} {count:>7} "
        f"{interval(*summary['overall_success_ci95'])} {'':>9}   {'':>11} {PAPER_MACRO[1]:6.1f}",
    ]
    return "\n".join(lines)


def build_parser(task: str | None = None, description: str | None = None) -> argparse.ArgumentParser:
    """The options; with ``task`` set, no ``--task`` option (``run_door.py``)."""
    names = task_names()
    parser = argparse.ArgumentParser(
        description=description or __doc__.split("\n\n")[0],
        epilog=EXIT_STATUSES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    if task is None:
        parser.add_argument(
            "--task",
            required=True,
            choices=(*names, "all"),
            help=f"the task to run, or all of them (registered: {', '.join(names)})",
        )
    parser.add_argument(
        "--policy",
        default=None,
        choices=POLICIES,
        help="policy to run (default: dele, the learned DELE-w0.5, for the door; the task's scripted "
        "expert for the others; remote: a policy server, see --server)",
    )
    parser.add_argument(
        "--server",
        metavar="ws://HOST:PORT",
        help="run the policy served there (python -m dele.serve, or any server of openpi's websocket protocol)",
    )
    parser.add_argument(
        "--checkpoint",
        type=Path,
        help="DELE checkpoint folder for --policy dele (default: the committed door checkpoint); "
        "checked before any trial runs",
    )
    parser.add_argument(
        "--euler-steps",
        type=positive_int,
        help="Euler steps per chunk for --policy dele (default: the checkpoint's config); how the "
        "success rate depends on it is measured in docs/benchmarks.md",
    )
    parser.add_argument("--trials", type=positive_int, help="trials per task (default: 20, the paper's)")
    parser.add_argument(
        "--seed", type=seed_int, help="seed of the first trial, >= 0 (default: 0); trial i uses seed + i"
    )
    parser.add_argument(
        "--seed-set",
        choices=tuple(SEED_SETS),
        help="run a named seed set of docs/evaluation.md instead of --seed and --trials: validation "
        f"({SEED_SETS['validation'].start}-{SEED_SETS['validation'].stop - 1}, where choices are made) or "
        f"final ({SEED_SETS['final'].start}-{SEED_SETS['final'].stop - 1}, once per reported checkpoint)",
    )
    parser.add_argument(
        "--video", type=Path, help="write trial 0's mp4 here (trial i>0: <stem>_<i>.mp4; with all: <stem>_<task>...)"
    )
    parser.add_argument(
        "--rerun",
        type=Path,
        metavar="FILE.rrd",
        help="log trial 0 for Rerun here (trial i>0: <stem>_<i>.rrd; with all: <stem>_<task>...); "
        "open it with: rerun FILE.rrd; needs pip install 'dele-wbc[rerun]'",
    )
    parser.add_argument("--viewer", action="store_true", help="watch one trial in MuJoCo's viewer first")
    parser.add_argument(
        "--json", type=Path, help="write the evaluation record (eval_info.json fields; all: each task's and the macro)"
    )
    parser.add_argument(
        "--n-exec",
        type=positive_int,
        default=15,
        help="action steps executed per chunk before re-planning (default: 15)",
    )
    parser.add_argument("--backend", default="mink", choices=("mink", "placo"), help="controller backend")
    parser.add_argument(
        "--image-size", type=positive_int, default=96, help="policy camera resolution in pixels, square (default: 96)"
    )
    parser.add_argument(
        "--workers",
        type=positive_int,
        default=None,
        metavar="N",
        help="run the trials on N local worker processes (default: this machine's usable cores, at most one "
        "per trial; 1 runs them serially); the records are the same for every N",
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
    parser.add_argument("--max-chunks", type=positive_int, help="stop each trial after this many chunks (smoke tests)")
    add_async_options(parser)
    parser.add_argument(
        "--fail-under",
        type=rate,
        metavar="RATE",
        help="exit with status 1 when the success rate (with all: every task's successes over every "
        "trial) is below RATE, a fraction in [0, 1] (0.9: nine trials in ten)",
    )
    return parser


def main(argv: list[str] | None = None, task: str | None = None, description: str | None = None) -> int:
    """The command line; with ``task`` set, that task alone and no ``--task`` option
    (``run_door.py`` is ``main(argv, task="door")``). Returns the exit status (``EXIT_STATUSES``)."""
    parser = build_parser(task, description)
    args = parser.parse_args(argv)
    args.command = list(sys.argv[1:] if argv is None else argv)
    try:
        return checked_run(parser, args, task)
    except KeyboardInterrupt:  # outside the trials (their Ctrl-C is RolloutInterrupted, handled in run)
        print("interrupted outside the trials; nothing more written", file=sys.stderr)
        return 130


def checked_run(parser: argparse.ArgumentParser, args, task: str | None) -> int:
    """Check what can be checked before the first trial (usage errors, status 2), then :func:`run`."""
    if args.seed_set is not None:
        if args.seed is not None or args.trials is not None:
            parser.error(f"--seed-set {args.seed_set} names its seeds: give it without --seed and --trials")
        seeds = SEED_SETS[args.seed_set]
        args.seed, args.trials = seeds.start, len(seeds)
    args.seed = 0 if args.seed is None else args.seed
    args.trials = 20 if args.trials is None else args.trials
    try:
        args.execution = execution_from(args)
        args.rtc = rtc_from(args)
    except ConfigError as exc:
        parser.error(str(exc))
    chosen = task or args.task
    tasks = task_names() if chosen == "all" else (chosen,)
    several = len(tasks) > 1 or chosen == "all"
    if args.ray and args.workers not in (None, 1):
        parser.error(f"choose --workers {args.workers} or --ray, not both (Ray places tasks on its own CPUs)")
    if args.workers is None:
        args.workers = 1 if args.ray else default_workers(args.trials)
    args.workers = min(args.workers, args.trials)
    videos = {t: video_for(args.video, t, several) for t in tasks} if args.video else {}
    args.rerun_files = {t: video_for(args.rerun, t, several) for t in tasks} if args.rerun else {}
    if args.rerun:
        if args.execution is not None:
            parser.error("--rerun logs the steps of the synchronous execution; give it without --async")
        try:
            require_rerun()
        except ImportError as exc:
            parser.error(str(exc))
    outputs = [(v, "--video") for v in videos.values()] + [(r, "--rerun") for r in args.rerun_files.values()]
    for path, option in [(args.json, "--json")] + outputs:
        problem = writable_problem(path, option) if path is not None else None
        if problem:
            parser.error(problem)
    for t in tasks:
        try:
            policy_factory(args.policy, t, args.checkpoint, args.euler_steps, args.server, args.rtc)
        except ConfigError as exc:
            parser.error(str(exc))
        if (args.policy or DEFAULT_POLICY.get(t, "expert")) == "dele":
            problem = check_checkpoint(args.checkpoint)
            if problem:
                parser.error(problem)
    args.problems = 0  # outputs that could not go where asked (written elsewhere)
    return run(parser, args, tasks, several, videos)


def video_for(video: Path, task: str, several: bool) -> Path:
    """Trial 0's video (or recording) of ``task``: ``video``, or ``<stem>_<task>`` when several tasks run."""
    return video.with_name(f"{video.stem}_{task}{video.suffix}") if several else video


def run(parser: argparse.ArgumentParser, args, tasks: tuple[str, ...], several: bool, videos: dict) -> int:
    """Evaluate every task, print and write the records; the exit status."""
    if args.viewer:
        run_viewer(tasks[0], args)
    results: list[EvalResult] = []
    interrupted: RolloutInterrupted | None = None
    error: Exception | None = None  # reported after what ran is written
    start = time.perf_counter()
    for t in tasks:
        try:
            result = run_one(t, args, videos.get(t), args.rerun_files.get(t))
        except RolloutInterrupted as exc:
            interrupted, result = exc, exc.result
        except Exception as exc:
            error = exc
            break
        if result is not None:
            print(result.table())
            print()
            results.append(result)
        if interrupted is not None:
            break
    wall = time.perf_counter() - start
    if several and results:
        print(macro_table(results))
    how = "serially" if args.workers == 1 else f"on {args.workers} worker processes"
    if args.ray:
        how = "on Ray" + ("" if args.ray is True else f" ({args.ray})")
    if args.execution is not None:
        how += f", asynchronous ({describe_latency(args.execution.latency)})"
    print(f"Wall time {wall:.1f} s {how}")
    written = None
    if args.json and results:
        if several:
            record = {"tasks": {r.task: r.to_json() for r in results}, "macro": macro_summary(results)}
        else:
            record = results[0].to_json()
        record["command"] = args.command
        if interrupted is not None:
            record["interrupted"] = True
        written, problem = write_record(record, args.json)
        if problem:
            print(f"error: --json {problem}; the record is in {written}", file=sys.stderr)
            args.problems += 1
        else:
            print(f"wrote {written}")
    if interrupted is not None:
        finished = sum(r.n_trials for r in results)
        where = f"its record is in {written}" if written else "the table above is its record (no --json)"
        if not finished:
            where = "nothing written"
        print(f"interrupted: {finished} of {args.trials * len(tasks)} trials finished; {where}", file=sys.stderr)
        return 130
    if error is not None:
        # a ConfigError, or a CheckpointError from a worker, is a usage error as in this process
        if isinstance(error, ConfigError) or is_policy_error(error):
            parser.error(str(error))
        if isinstance(error, (DeleWbcError, ImportError)):  # ImportError: Ray or imageio-ffmpeg, with how to install
            return failed(error)
        raise error
    if args.problems:
        return 1
    if args.fail_under is not None:
        n_success, n_trials = sum(r.n_success for r in results), sum(r.n_trials for r in results)
        if n_success < args.fail_under * n_trials:
            print(f"success rate {n_success / n_trials:.3f} is below --fail-under {args.fail_under:g}", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
