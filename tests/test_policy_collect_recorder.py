"""Tests of dele.collect.recorder: the observer's preconditions, and an episode written and read back."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from collect_helpers import HORIZON, N_STEPS, steps
from dele.collect.config import CollectError
from dele.collect.recorder import EPISODE_FILE, EPISODE_META, EpisodeRecorder, read_episode

RECORD = dict(
    seed=10003,
    episode_ix=3,
    success=False,
    end="max_chunks",
    highest_stage=1,
    completion_time=None,
    sim_time=0.2,
    unsafe=False,
    error=None,
    n_chunks=2,
    wall_s=1.5,
)


def test_recorder_needs_a_directory_and_recorded_steps(tmp_path):
    recorder = EpisodeRecorder()

    class Trial:
        directory = None

    with pytest.raises(CollectError, match="record_dir"):
        recorder.start(Trial(), {}, {})
    recorder.start(SimpleNamespace(directory=str(tmp_path)), {"instruction": "open the door"}, {})
    with pytest.raises(CollectError, match="record_steps=True"):
        recorder.chunk(np.zeros((HORIZON, 14)), {}, 0.0, {})


def test_an_episode_is_written_and_read_back(tmp_path):
    recorder = EpisodeRecorder(horizon=HORIZON)
    recorder.start(SimpleNamespace(directory=str(tmp_path)), {"instruction": "open the door"}, {})
    records = steps()
    recorder.chunk(np.zeros((HORIZON, 14)), {}, 0.0, {"steps": records[:3]})
    recorder.chunk(np.ones((HORIZON, 14)), {}, 0.0, {"steps": records[3:]})
    assert recorder.finish(SimpleNamespace(**RECORD)) == {"directory": str(tmp_path), "length": N_STEPS}
    meta, arrays = read_episode(tmp_path)
    assert meta["seed"] == 10003 and meta["instruction"] == "open the door" and np.isnan(meta["completion_time"])
    np.testing.assert_array_equal(arrays["chunk_starts"], [0, 3])
    np.testing.assert_array_equal(arrays["expert_chunks"][1], np.ones((HORIZON, 14)))
    assert arrays["action"].shape == (N_STEPS, HORIZON, 14)


def test_an_empty_trial_writes_its_outcome_only(tmp_path):
    recorder = EpisodeRecorder()
    recorder.start(SimpleNamespace(directory=str(tmp_path)), {}, {})
    assert recorder.finish(SimpleNamespace(**RECORD))["length"] == 0
    assert (tmp_path / EPISODE_META).is_file() and not (tmp_path / EPISODE_FILE).exists()
    meta, arrays = read_episode(tmp_path)
    assert meta["length"] == 0 and arrays is None
    with pytest.raises(CollectError, match="unreadable"):
        read_episode(tmp_path / "missing")


def _perturbed_pair():
    from dele.collect.perturb import perturb_chunk

    from dele_wbc.actions import ActionChunk

    clean = ActionChunk.hold(HORIZON)
    drift = np.zeros((2, 6))
    drift[0, 0] = 0.02
    return clean, perturb_chunk(clean, drift, 3)


@pytest.mark.parametrize("fault, moved", [(None, True), ("planning failed, holding: ...", False)])
def test_a_perturbed_chunk_is_recorded_with_the_clean_targets_unless_it_faulted(tmp_path, fault, moved):
    clean, noisy = _perturbed_pair()
    policy = SimpleNamespace(last_clean=clean)
    recorder = EpisodeRecorder(horizon=HORIZON)
    start = steps(1)[0]["observation"]
    recorder.start(SimpleNamespace(directory=str(tmp_path), policy=policy), start, {})
    records = steps(3)
    recorder.chunk(noisy, records[-1]["observation"], 0.0, {"steps": records, "fault": fault})
    recorder.finish(SimpleNamespace(**RECORD))
    meta, arrays = read_episode(tmp_path)
    recorded = np.stack([r["target_poses"] for r in records])
    shift = arrays["targets"][:, 0, :3, 3] - recorded[:, 0, :3, 3]
    if moved:  # the drift taken back: 2 cm over 3 steps, along the chassis x (yaw 0)
        np.testing.assert_allclose(shift[:, 0], [-0.02 / 3, -0.04 / 3, -0.02], atol=1e-12)
        np.testing.assert_array_equal(arrays["expert_chunks"][0], clean.to_array())
    else:
        np.testing.assert_array_equal(arrays["targets"], recorded)
    assert meta["perturbed_chunks"] == int(moved)


def test_a_masked_chunk_is_flagged_in_every_label_that_contains_its_steps(tmp_path):
    recorder = EpisodeRecorder(horizon=HORIZON)
    policy = SimpleNamespace(last_masked=False)
    recorder.start(SimpleNamespace(directory=str(tmp_path), policy=policy), {"instruction": "open the door"}, {})
    records = steps()
    recorder.chunk(np.zeros((HORIZON, 14)), {}, 0.0, {"steps": records[:2]})
    policy.last_masked = True
    recorder.chunk(np.zeros((HORIZON, 14)), {}, 0.0, {"steps": records[2:4]})
    policy.last_masked = False
    recorder.chunk(np.zeros((HORIZON, 14)), {}, 0.0, {"steps": records[4:]})
    recorder.finish(SimpleNamespace(**RECORD))
    meta, arrays = read_episode(tmp_path)
    assert meta["masked_chunks"] == 1
    pad = arrays["action_is_pad"]
    assert pad[0].tolist() == [False, False, True, True], "steps 2, 3 and the step after them"
    assert pad[4].tolist() == [False, False, True, True], "an unmasked frame pads past the end only"
