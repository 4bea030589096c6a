"""Tests of ``python -m dele.serve``: its options, a bad checkpoint, and the command end to end."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
from dele.serve.__main__ import main, parse_args

ROOT = Path(__file__).resolve().parents[1]


def test_the_options_and_their_defaults():
    args = parse_args(["--checkpoint", "ck", "--port", "0", "--rtc-guidance", "vjp"])
    assert (args.checkpoint, args.port, args.host, args.rtc_guidance, args.rtc_beta) == (
        "ck",
        0,
        "127.0.0.1",
        "vjp",
        1.0,
    )


def test_a_missing_checkpoint_exits_2_naming_it(tmp_path, capsys):
    assert main(["--checkpoint", str(tmp_path / "nowhere"), "--port", "0"]) == 2
    assert "nowhere" in capsys.readouterr().err


def test_a_bad_rtc_option_exits_2_naming_it(capsys):
    assert main(["--rtc-schedule", "cubic", "--port", "0"]) == 2
    assert "schedule" in capsys.readouterr().err


@pytest.mark.slow
def test_the_command_serves_the_committed_checkpoint_to_remote_policy():
    from serve_helpers import observation

    from dele_wbc.remote import RemotePolicy, server_healthy

    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(ROOT / "policy")])}
    proc = subprocess.Popen(
        [sys.executable, "-m", "dele.serve", "--port", "0"], stderr=subprocess.PIPE, text=True, env=env
    )
    try:
        url, deadline = None, time.monotonic() + 120
        while url is None and time.monotonic() < deadline:
            line = proc.stderr.readline()
            assert line, "the server exited before listening"
            found = re.search(r"on (ws://127\.0\.0\.1:\d+)", line)
            url = found.group(1) if found else None
        assert url and server_healthy(url)
        with RemotePolicy(url) as policy:
            assert policy.name == "remote[dele[door]]"
            policy.reset(0)
            assert policy.act(observation()).horizon == 60
    finally:
        proc.terminate()
        proc.wait(30)
