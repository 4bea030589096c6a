"""The command line of asynchronous execution, shared by ``run_task.py`` and ``run_door.py``.

``--async`` runs the chunks asynchronously (docs/realtime.md); ``--latency-ms``,
``--latency-jitter-ms``, ``--latency-measured``, ``--request-steps`` and ``--no-rtc`` configure it and
need it. :func:`execution_from` turns them into an
:class:`~dele_wbc.realtime.AsyncExecution`, checked against ``--n-exec`` and the
environment's chunk length before any trial runs. The ``--rtc-*`` options set the DELE
sampler's real-time chunking (``dele.rtc.RtcConfig``'s fields); :func:`rtc_from` reads them.
"""

from __future__ import annotations

import argparse
import inspect

from dele_wbc.controller import ControllerConfig
from dele_wbc.errors import ConfigError
from dele_wbc.realtime import AsyncExecution, LatencyModel
from dele_wbc.tasks.task_env import TaskEnv

__all__ = ["RTC_SCHEDULES", "RTC_GUIDANCE", "add_async_options", "describe_latency", "execution_from", "rtc_from"]

RTC_SCHEDULES = ("exp", "linear", "ones", "zeros")
"""``dele.rtc.SCHEDULES``, spelled here so that the command line needs no torch."""
RTC_GUIDANCE = ("identity", "vjp")
"""``dele.rtc.GUIDANCE``."""
_RTC_FIELDS = {
    "--rtc-beta": "rtc_beta",
    "--rtc-schedule": "rtc_schedule",
    "--rtc-execution-horizon": "rtc_execution_horizon",
    "--rtc-guidance": "rtc_guidance",
}


def add_async_options(parser: argparse.ArgumentParser) -> None:
    """``--async`` and the latency options."""
    parser.add_argument(
        "--async",
        dest="async_execution",
        action="store_true",
        help="execute the chunks asynchronously: the next chunk is requested while the current one runs "
        "and switches in after the latency (docs/realtime.md); without it, synchronously",
    )
    parser.add_argument(
        "--latency-ms", type=float, default=None, metavar="MS", help="with --async: the fixed latency [ms] (default 0)"
    )
    parser.add_argument(
        "--latency-jitter-ms",
        type=float,
        default=None,
        metavar="MS",
        help="with --async: add a seeded random latency, uniform in [0, MS) per chunk (reproducible)",
    )
    parser.add_argument(
        "--latency-measured",
        action="store_true",
        help="with --async: add the measured wall-clock time of the previous request (policy, controller, "
        "retimer); the records then depend on the machine",
    )
    parser.add_argument(
        "--request-steps",
        type=int,
        default=None,
        metavar="R",
        help="with --async: request the next chunk when R steps of the current one's window remain "
        "(default: the delay, so every chunk executes --n-exec steps)",
    )
    parser.add_argument(
        "--no-rtc",
        action="store_true",
        help="with --async: ask the policy without telling it what runs while it computes "
        "(no real-time chunking; the delay's rows are replaced all the same)",
    )
    parser.add_argument(
        "--rtc-beta",
        type=float,
        default=None,
        metavar="BETA",
        help="with --async and --policy dele: real-time chunking's largest guidance weight, in [0, 1000]"
        " (default 1, chosen on validation: docs/realtime.md)",
    )
    parser.add_argument(
        "--rtc-schedule", choices=RTC_SCHEDULES, default=None, help="with --async: the soft mask's decay (default exp)"
    )
    parser.add_argument(
        "--rtc-execution-horizon",
        type=int,
        default=None,
        metavar="S",
        help="with --async: the soft mask ends at H - S (default: where the running chunk's rows end)",
    )
    parser.add_argument(
        "--rtc-guidance",
        choices=RTC_GUIDANCE,
        default=None,
        help="with --async: identity (no backward pass, the default) or vjp (a backward pass through the model)",
    )


def execution_from(args) -> AsyncExecution | None:
    """The ``--async`` options as an :class:`AsyncExecution` (None without ``--async``),
    checked against ``--n-exec`` and the environment's chunk length.

    Raises:
        ConfigError: a latency option without ``--async``, or a bad value (named).
    """
    latency_options = {
        "--latency-ms": args.latency_ms is not None,
        "--latency-jitter-ms": args.latency_jitter_ms is not None,
        "--latency-measured": args.latency_measured,
        "--request-steps": args.request_steps is not None,
        "--no-rtc": args.no_rtc,
        **{name: getattr(args, dest) is not None for name, dest in _RTC_FIELDS.items()},
    }
    if not args.async_execution:
        given = [name for name, set_ in latency_options.items() if set_]
        if given:
            raise ConfigError(f"{', '.join(given)} requires --async (synchronous execution has no latency)")
        return None
    rtc_given = [name for name, dest in _RTC_FIELDS.items() if getattr(args, dest) is not None]
    if args.no_rtc and rtc_given:
        raise ConfigError(f"{', '.join(rtc_given)} and --no-rtc contradict each other")
    latency = LatencyModel(
        fixed_ms=0.0 if args.latency_ms is None else args.latency_ms,
        jitter_ms=0.0 if args.latency_jitter_ms is None else args.latency_jitter_ms,
        measured=args.latency_measured,
    )
    execution = AsyncExecution(latency=latency, request_steps=args.request_steps, share_prefix=not args.no_rtc)
    horizon = inspect.signature(TaskEnv).parameters["horizon"].default
    execution.check(args.n_exec, horizon, ControllerConfig().action_rate)
    return execution


def rtc_from(args) -> dict[str, object]:
    """The ``--rtc-*`` options given, as ``RtcConfig`` fields (empty: the sampler's defaults).

    Raises:
        ConfigError: a beta outside [0, 1000] or a negative execution horizon (named).
    """
    rtc = {dest.removeprefix("rtc_"): getattr(args, dest) for dest in _RTC_FIELDS.values()}
    rtc = {key: value for key, value in rtc.items() if value is not None}
    beta = rtc.get("beta")
    if beta is not None and not 0.0 <= beta <= 1e3:
        raise ConfigError(f"--rtc-beta must be in [0, 1000], got {beta}")
    horizon = rtc.get("execution_horizon")
    if horizon is not None and horizon < 0:
        raise ConfigError(f"--rtc-execution-horizon must be >= 0, got {horizon}")
    return rtc


def describe_latency(latency: LatencyModel) -> str:
    """The latency in words: the fixed part, then the seeded range and ``measured`` where set."""
    text = f"latency {latency.fixed_ms:g} ms"
    if latency.jitter_ms:
        text += f" + U[0, {latency.jitter_ms:g}) ms seeded"
    if latency.measured:
        text += " + measured"
    return text
