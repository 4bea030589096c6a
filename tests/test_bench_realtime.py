"""``benchmarks/bench_realtime.py``: one short setting end to end, and its last line."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import bench_realtime  # noqa: E402


def test_the_wrappers_hide_or_keep_act_with_prefix():
    class WithPrefix:
        name, privileged = "p", False

        def reset(self, seed):
            pass

        def act(self, obs, info):
            return "act"

        def act_with_prefix(self, obs, info, prefix):
            return "prefix"

    assert not hasattr(bench_realtime.WithoutRTC(WithPrefix()), "act_with_prefix")
    slowed = bench_realtime.Slowed(WithPrefix(), 0.0)
    assert slowed.act_with_prefix(None, None, None) == "prefix" and slowed.act(None, None) == "act"
    assert not hasattr(bench_realtime.Slowed(bench_realtime.WithoutRTC(WithPrefix()), 0.0), "act_with_prefix")


@pytest.mark.slow
def test_a_short_run_prints_every_setting_and_the_last_line(monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", ["bench_realtime.py", "--policy", "expert", "--chunks", "2", "--latencies", "100"])
    bench_realtime.main()
    lines = capsys.readouterr().out.strip().splitlines()
    assert any(line.startswith("sync ") for line in lines) and any(line.startswith("async ") for line in lines)
    last = r"realtime idle_ms_sync=\d+\.\d idle_ms_async=\d+\.\d join_jump_ratio=\d\.\d{3} "
    assert re.fullmatch(last + r"server_overhead_ms=(n/a|\d+\.\d\d)", lines[-1]), lines[-1]
