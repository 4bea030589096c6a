"""Tests of dele_wbc.actions (the package): every public name is re-exported from its module."""

from __future__ import annotations

import importlib

import dele_wbc
import dele_wbc.actions as actions

# Where each public name lives since the split of the former actions.py.
HOMES = {
    "layout": [
        "ACTION_DIM",
        "ARM_DIM",
        "DELTA_DIM",
        "ARMS",
        "ARM_SLICES",
        "TRANSLATION",
        "ROTATION",
        "GRIPPER",
        "COMPONENTS",
    ],
    "euler": ["euler_to_matrix", "matrix_to_euler"],
    "spec": ["DeltaMode", "ActionSpec"],
    "chunk": ["ActionChunk", "chunk_or_raw"],
    "anchor": ["ChunkAnchor"],
    "targets": ["chunk_to_targets"],
    "from_poses": ["chunk_from_poses"],
    "prefix": ["ChunkPrefix"],
}


def test_every_public_name_is_reexported_from_its_module():
    names = [name for group in HOMES.values() for name in group]
    assert sorted(actions.__all__) == sorted(names) and len(names) == 19
    for module, group in HOMES.items():
        home = importlib.import_module(f"dele_wbc.actions.{module}")
        for name in group:
            assert getattr(actions, name) is getattr(home, name), (module, name)


def test_top_level_package_names_are_the_same_objects():
    for name in ("ActionChunk", "ActionSpec", "ChunkAnchor", "DeltaMode", "chunk_from_poses"):
        assert getattr(dele_wbc, name) is getattr(actions, name)
    assert actions.DELTA_DIM == 6 and actions.ARM_DIM == 2 * 3 + 1
