"""DELE-w0.5: the paper's dual-stream flow-matching policy, in torch.

Modules (one concept each):

- ``config``: ``DeleConfig`` (model sizes, token counts) and ``TrainConfig``;
  the named configs ``small`` (the default, trains on a 2-core CPU) and
  ``paper`` (hidden 1024).
- ``encoders``: the frozen text (all-MiniLM-L6-v2) and vision
  (EfficientNet-Lite0) encoders, with their weights inside PyPI wheels.
- ``embeddings``: the paper's timestep embedding.
- ``attention``: RMSNorm, QKNorm, the block mask and masked attention.
- ``model``: ``DeleModel`` (condition stream, noise stream, joint blocks,
  velocity heads), the condition stream's cached keys and values and the
  steps' precomputed time conditioning.
- ``flow``: the flow-matching loss and Euler sampling.
- ``normalize``: per-dimension statistics and the action decoding (gripper
  bits thresholded).
- ``checkpoint``: safetensors weights plus a JSON config holding the
  normalisation statistics and the encoders' names.
- ``data``: the training dataset interface over cached encoder features.
- ``synthetic``: a small learnable feature cache for tests and smoke runs.
- ``train``: ``python -m dele.train --data DIR --out CKPT``.
- ``inference``: ``DelePolicy``, a checkpoint and its encoders: raw
  observation (three views, q_t, instruction) -> one (H, 14) chunk.
- ``rtc``: real-time chunking (the sampler guided towards the steps that
  still run while it computes).
- ``runner``: ``DeleChunkPolicy``, the evaluation's chunk interface.
- ``serve``: ``python -m dele.serve --checkpoint CKPT --port 8000``, the
  policy behind openpi's websocket protocol.

``dele_wbc`` never imports this package (nor torch); the chunks this package
emits are what ``dele_wbc.actions.ActionChunk.from_array`` validates.

Importing the package imports none of its modules: the names below load their
module on first use, so that a command line (``python -m dele.collect``) sets
its process's environment before numpy is loaded.
"""

import importlib

_HOMES = {
    "CONFIGS": "config",
    "DeleConfig": "config",
    "TrainConfig": "config",
    "named_config": "config",
    "CheckpointError": "errors",
    "DatasetError": "errors",
    "DelePolicyError": "errors",
    "EncoderError": "errors",
    "PolicyConfigError": "errors",
    "RequestError": "errors",
}

__all__ = [
    "CONFIGS",
    "CheckpointError",
    "DatasetError",
    "DeleConfig",
    "DelePolicyError",
    "EncoderError",
    "PolicyConfigError",
    "RequestError",
    "TrainConfig",
    "named_config",
]


def __getattr__(name: str):
    if name in _HOMES:
        return getattr(importlib.import_module(f".{_HOMES[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
