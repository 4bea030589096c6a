"""``examples/run_async.py``: the asynchronous options of the evaluation command lines."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
import run_async  # noqa: E402

from dele_wbc.errors import ConfigError  # noqa: E402
from dele_wbc.realtime import LatencyModel  # noqa: E402


def parse(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    parser.add_argument("--n-exec", type=int, default=15)
    run_async.add_async_options(parser)
    return parser.parse_args(argv)


def test_without_async_there_is_no_execution():
    assert run_async.execution_from(parse()) is None


def test_the_options_make_the_execution():
    execution = run_async.execution_from(parse("--async", "--latency-ms", "100", "--request-steps", "4"))
    assert execution.latency == LatencyModel(fixed_ms=100.0) and execution.request_steps == 4
    measured = run_async.execution_from(parse("--async", "--latency-measured"))
    assert measured.latency.measured and measured.latency.fixed_ms == 0.0
    assert measured.share_prefix and not run_async.execution_from(parse("--async", "--no-rtc")).share_prefix


def test_latency_options_need_async_and_fit_the_chunks():
    with pytest.raises(ConfigError, match=r"^--latency-jitter-ms requires --async"):
        run_async.execution_from(parse("--latency-jitter-ms", "5"))
    with pytest.raises(ConfigError, match=r"^--no-rtc requires --async"):
        run_async.execution_from(parse("--no-rtc"))
    with pytest.raises(ConfigError, match=r"^AsyncExecution\.latency = .* n_exec = 5$"):
        run_async.execution_from(parse("--async", "--latency-ms", "200", "--n-exec", "5"))


def test_the_latency_in_words():
    assert run_async.describe_latency(LatencyModel(fixed_ms=200.0)) == "latency 200 ms"
    seeded = run_async.describe_latency(LatencyModel(fixed_ms=100.0, jitter_ms=50.0))
    assert seeded == "latency 100 ms + U[0, 50) ms seeded"
    assert run_async.describe_latency(LatencyModel(measured=True)) == "latency 0 ms + measured"


def test_the_rtc_options_are_the_sampler_fields_given():
    assert run_async.rtc_from(parse("--async")) == {}
    given = parse("--async", "--rtc-beta", "1", "--rtc-schedule", "zeros", "--rtc-execution-horizon", "39")
    assert run_async.rtc_from(given) == {"beta": 1.0, "schedule": "zeros", "execution_horizon": 39}
    assert run_async.rtc_from(parse("--async", "--rtc-guidance", "vjp")) == {"guidance": "vjp"}


def test_the_rtc_options_need_async_and_real_time_chunking():
    with pytest.raises(ConfigError, match=r"^--rtc-beta requires --async"):
        run_async.execution_from(parse("--rtc-beta", "1"))
    with pytest.raises(ConfigError, match=r"^--rtc-schedule and --no-rtc contradict each other$"):
        run_async.execution_from(parse("--async", "--no-rtc", "--rtc-schedule", "ones"))
    with pytest.raises(ConfigError, match=r"^--rtc-beta must be in \[0, 1000\], got -1\.0$"):
        run_async.rtc_from(parse("--async", "--rtc-beta", "-1"))
    with pytest.raises(ConfigError, match=r"^--rtc-execution-horizon must be >= 0, got -2$"):
        run_async.rtc_from(parse("--async", "--rtc-execution-horizon", "-2"))


def test_the_rtc_names_are_the_samplers():
    rtc = pytest.importorskip("dele.rtc", reason="the policy package (torch) is not installed")
    assert run_async.RTC_SCHEDULES == rtc.SCHEDULES and run_async.RTC_GUIDANCE == rtc.GUIDANCE
