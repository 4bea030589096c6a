"""Tests of dele.checkpoint: bit-exact round trip and named errors for every broken checkpoint."""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from dele.checkpoint import CONFIG_FILE, WEIGHTS_FILE, load_checkpoint, save_checkpoint
from dele.data import compute_stats
from dele.errors import CheckpointError
from dele.flow import sample_actions
from dele.synthetic import synthetic_cache
from policy_helpers import condition_inputs, randomized_model, tiny_config

DOOR = Path(__file__).resolve().parents[1] / "policy" / "dele" / "checkpoints" / "door"


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    cfg = tiny_config()
    model = randomized_model(cfg, seed=3)
    stats = compute_stats(synthetic_cache(cfg, episodes=2, frames=16), cfg)
    path = save_checkpoint(tmp_path_factory.mktemp("ckpt") / "policy", model, stats, summary={"step": 7})
    return cfg, model, stats, path


def _copy(saved, tmp_path):
    dst = tmp_path / "copy"
    shutil.copytree(saved[3], dst)
    return dst


def test_round_trip_is_bit_exact(saved):
    cfg, model, stats, path = saved
    ckpt = load_checkpoint(path)
    assert ckpt.config == cfg and ckpt.summary["step"] == 7
    assert ckpt.encoders["text"] == cfg.text_encoder and ckpt.encoders["vision"] == cfg.vision_encoder
    ref = model.state_dict()
    assert set(ckpt.weights) == set(ref)
    for k, v in ref.items():
        assert ckpt.weights[k].dtype == v.dtype and torch.equal(ckpt.weights[k], v), k
    for name in ("actions", "state", "vision"):
        a, b = getattr(ckpt.stats, name), getattr(stats, name)
        assert np.array_equal(a.mean, b.mean) and np.array_equal(a.std, b.std) and a.identity == b.identity
    loaded = ckpt.build_model()
    cond = condition_inputs(cfg)
    noise = torch.randn(2, cfg.horizon, cfg.action_dim, generator=torch.Generator().manual_seed(0))
    assert torch.equal(sample_actions(model, *cond, noise=noise), sample_actions(loaded, *cond, noise=noise))
    record = json.loads((path / CONFIG_FILE).read_text())
    assert record["normalization"]["actions"]["identity"] == [6, 13]


def test_missing_checkpoint_and_files(saved, tmp_path):
    with pytest.raises(CheckpointError, match="no such checkpoint") as err:
        load_checkpoint(tmp_path / "nowhere")
    assert err.value.path == tmp_path / "nowhere"
    dst = _copy(saved, tmp_path)
    (dst / WEIGHTS_FILE).unlink()
    with pytest.raises(CheckpointError, match="missing") as err:
        load_checkpoint(dst)
    assert err.value.path.name == WEIGHTS_FILE and WEIGHTS_FILE in str(err.value)
    (dst / CONFIG_FILE).unlink()
    with pytest.raises(CheckpointError, match="missing") as err:
        load_checkpoint(dst)
    assert err.value.path.name == CONFIG_FILE


def test_truncated_weights(saved, tmp_path):
    dst = _copy(saved, tmp_path)
    data = (dst / WEIGHTS_FILE).read_bytes()
    (dst / WEIGHTS_FILE).write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match="truncated") as err:
        load_checkpoint(dst)
    assert err.value.path == dst / WEIGHTS_FILE


def test_corrupt_weights_and_config(saved, tmp_path):
    dst = _copy(saved, tmp_path)
    data = bytearray((dst / WEIGHTS_FILE).read_bytes())
    data[-5] ^= 0xFF  # one flipped byte inside a tensor: same size, other content
    (dst / WEIGHTS_FILE).write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match="corrupt: sha256") as err:
        load_checkpoint(dst)
    assert err.value.path == dst / WEIGHTS_FILE
    # a garbled file whose record matches (written by someone else) is still caught by safetensors
    junk = b"\x00" * 64
    (dst / WEIGHTS_FILE).write_bytes(junk)
    record = json.loads((dst / CONFIG_FILE).read_text())
    import hashlib

    record["weights"].update(bytes=64, sha256=hashlib.sha256(junk).hexdigest())
    (dst / CONFIG_FILE).write_text(json.dumps(record))
    with pytest.raises(CheckpointError, match="safetensors"):
        load_checkpoint(dst)
    (dst / CONFIG_FILE).write_text('{"format": "dele-w0.5-policy", ')
    with pytest.raises(CheckpointError, match="not valid JSON") as err:
        load_checkpoint(dst)
    assert err.value.path == dst / CONFIG_FILE
    (dst / CONFIG_FILE).write_text(json.dumps({"format": "something-else"}))
    with pytest.raises(CheckpointError, match="not a DELE policy checkpoint"):
        load_checkpoint(dst)


def test_mismatched_config_and_weights(saved, tmp_path):
    cfg, model, stats, _ = saved
    dst = _copy(saved, tmp_path)
    record = json.loads((dst / CONFIG_FILE).read_text())
    record["model"]["hidden"] = 64
    (dst / CONFIG_FILE).write_text(json.dumps(record))
    with pytest.raises(CheckpointError, match="do not match the model config") as err:
        load_checkpoint(dst)
    assert err.value.path == dst / WEIGHTS_FILE
    record["model"]["hidden"] = cfg.hidden
    record["model"]["depth"] = cfg.depth + 1
    (dst / CONFIG_FILE).write_text(json.dumps(record))
    with pytest.raises(CheckpointError, match="missing tensors"):
        load_checkpoint(dst)
    record["model"]["depth"] = cfg.depth
    record["model"]["state_dim"] = cfg.state_dim + 1
    (dst / CONFIG_FILE).write_text(json.dumps(record))
    with pytest.raises(CheckpointError, match="'state' have 5 dimensions, the model config 6"):
        load_checkpoint(dst)
    record["model"]["heads"] = 3
    (dst / CONFIG_FILE).write_text(json.dumps(record))
    with pytest.raises(CheckpointError, match="model config invalid"):
        load_checkpoint(dst)
    with pytest.raises(CheckpointError, match="'state'"):
        save_checkpoint(tmp_path / "bad", randomized_model(tiny_config(state_dim=6)), stats)


def test_checkpoint_errors_pickle_as_themselves(saved, tmp_path):
    """A worker process sends its errors to the parent by pickle: each arrives as itself."""
    import pickle

    import dele.errors
    from dele.lerobot_v3.layout import DatasetLayoutError

    with pytest.raises(CheckpointError) as info:
        load_checkpoint(tmp_path / "missing")
    again = pickle.loads(pickle.dumps(info.value))
    assert type(again) is CheckpointError and str(again) == str(info.value)
    assert (again.path, again.problem) == (info.value.path, info.value.problem)
    for cls in (DatasetLayoutError, *(getattr(dele.errors, n) for n in dir(dele.errors) if n.endswith("Error"))):
        exc = cls(tmp_path, "bad") if issubclass(cls, dele.errors.FileProblem) else cls("bad")
        assert type(pickle.loads(pickle.dumps(exc))) is cls and str(pickle.loads(pickle.dumps(exc))) == str(exc)


def test_the_noise_layer_round_trips_and_a_config_without_it_reads_as_none(saved, tmp_path):
    cfg, _, stats, _ = saved
    with_layer = dataclasses.replace(cfg, noise_layers=1)
    model = randomized_model(with_layer, seed=4)
    path = save_checkpoint(tmp_path / "noise", model, stats)
    assert json.loads((path / CONFIG_FILE).read_text())["model"]["noise_layers"] == 1
    ckpt = load_checkpoint(path)
    assert ckpt.config == with_layer and any(k.startswith("noise_layers.0.") for k in ckpt.weights)
    cond = condition_inputs(cfg)
    noise = torch.randn(2, cfg.horizon, cfg.action_dim, generator=torch.Generator().manual_seed(0))
    assert torch.equal(
        sample_actions(model, *cond, noise=noise), sample_actions(ckpt.build_model(), *cond, noise=noise)
    )
    # a config.json written before the field existed: the architecture without the layer
    dst = _copy(saved, tmp_path)
    record = json.loads((dst / CONFIG_FILE).read_text())
    del record["model"]["noise_layers"]
    (dst / CONFIG_FILE).write_text(json.dumps(record))
    assert load_checkpoint(dst).config.noise_layers == 0
    # the layer's weights under a config without it are refused, by name
    shutil.copy(path / WEIGHTS_FILE, dst / WEIGHTS_FILE)
    record["weights"] = json.loads((path / CONFIG_FILE).read_text())["weights"]
    (dst / CONFIG_FILE).write_text(json.dumps(record))
    with pytest.raises(CheckpointError, match="unexpected tensors.*noise_layers"):
        load_checkpoint(dst)


def test_the_committed_door_checkpoint_has_no_noise_layer():
    ckpt = load_checkpoint(DOOR)
    assert "noise_layers" not in json.loads((DOOR / CONFIG_FILE).read_text())["model"]
    assert ckpt.config.noise_layers == 0 and not any(k.startswith("noise_layers.") for k in ckpt.weights)
