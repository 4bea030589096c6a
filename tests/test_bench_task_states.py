"""Recorded task states for ``benchmarks/bench_wbc.py``: what the task's controller was asked, replayable."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

from task_states import RecordingController, record_task  # noqa: E402

from dele_wbc.controller import WholeBodyController  # noqa: E402


class _Controller:
    config = "the config"

    def plan(self, chunk, state, scene=None):
        return ("plan", chunk, state, scene)


def test_the_proxy_plans_with_the_controller_and_records_each_call():
    sink = []
    proxy = RecordingController(_Controller(), sink)
    assert proxy.plan("c1", "s1") == ("plan", "c1", "s1", None)
    proxy.plan("c2", "s2", "scene")
    assert [(r.chunk, r.state, r.scene, r.plan[0]) for r in sink] == [
        ("c1", "s1", None, "plan"),
        ("c2", "s2", "scene", "plan"),
    ]
    assert proxy.config == "the config"


@pytest.mark.slow
def test_a_recorded_chunk_replays_to_the_plan_the_environment_made():
    from dele_wbc.robot import load_robot

    recording = record_task("door", seed=0, max_chunks=3)
    assert recording.end == "max_chunks" and len(recording.chunks) == 3
    assert recording.config.gaze and recording.config.obstacles  # the environment's controller
    assert all(call.scene is not None and "door_leaf" in call.scene.bodies for call in recording.chunks)
    controller = WholeBodyController(load_robot(), "mink", recording.config)
    for call in recording.chunks:
        replayed = controller.plan(call.chunk, call.state, call.scene)
        # the same inputs through the same code: equal up to the rounding of the one chain
        np.testing.assert_allclose(
            replayed.q, call.plan.q, rtol=0, atol=64 * np.finfo(float).eps * np.abs(call.plan.q).max()
        )
    assert not np.allclose(recording.chunks[0].state.q, recording.chunks[-1].state.q)  # the robot moved
