"""The policy's action interface: validated action chunks and their pose targets.

A policy emits a chunk of ``H`` steps, each 14 numbers::

    [left:  dx dy dz droll dpitch dyaw g,
     right: dx dy dz droll dpitch dyaw g]

per arm a translation delta ``dp = (dx, dy, dz)`` [m], an Euler rotation delta
``d = (droll, dpitch, dyaw)`` [rad] and a gripper bit ``g`` (1 = close,
0 = open). Step indices in messages are 0-based rows of the chunk.

Rotation convention (extrinsic x-y-z, i.e. yaw-pitch-roll about fixed axes)::

    R(r, p, y) = Rz(y) @ Ry(p) @ Rx(r)

A chunk is turned into world-frame EE targets with the anchor measured at
chunk start (the EE poses ``T_ee`` and the chassis pose ``T_b``, fixed for the
whole chunk). The anchor's EE poses are first expressed in the chunk-start
chassis frame, ``P_0 = T_b^-1 T_ee``; the mode's recursion runs there
(``p`` and ``R`` below are base-frame position and rotation of ``P_k``), and
the targets are ``T_b P_k``, k = 1..H. See ``DeltaMode`` for the recursions.

Errors: everything in this package that reads user input (chunks, anchors,
poses, gripper bits) raises ``ActionError`` (a ``ValueError``) and nothing
else; ``ActionSpec`` raises ``ConfigError`` for a bad field.

Modules, one concept each (the math is in each one's docstring):

- ``layout``: where each of a step's 14 numbers lives (``ACTION_DIM``,
  ``ARMS``, ``TRANSLATION``, ``ROTATION``, ``GRIPPER``, ...).
- ``euler``: the Euler convention, ``euler_to_matrix`` / ``matrix_to_euler``.
- ``spec``: ``DeltaMode`` and ``ActionSpec``, the bounds and semantics.
- ``bounds``: finding bound violations and clipping to the bounds (per step,
  or on the step-to-step change in chunk-relative mode).
- ``chunk``: ``ActionChunk`` (``from_array``, ``hold``, ``to_array``,
  ``violations``, ``to_targets``) and ``chunk_or_raw``.
- ``anchor``: ``ChunkAnchor``, the EE and chassis poses at chunk start.
- ``targets``: ``chunk_to_targets``, the ``DeltaMode`` recursions.
- ``from_poses``: ``chunk_from_poses``, their inverse (dataset labels).
- ``prefix``: ``ChunkPrefix``, the steps that still run while the next chunk is computed
  (``splice`` writes them into a chunk).
- ``_read``, ``_rigid``: private input readers (arrays, gripper bits, rigid
  4x4 poses), every failure an ``ActionError``.
"""

from .anchor import ChunkAnchor
from .chunk import ActionChunk, chunk_or_raw
from .euler import euler_to_matrix, matrix_to_euler
from .from_poses import chunk_from_poses
from .layout import (
    ACTION_DIM,
    ARM_DIM,
    ARM_SLICES,
    ARMS,
    COMPONENTS,
    DELTA_DIM,
    GRIPPER,
    ROTATION,
    TRANSLATION,
)
from .prefix import ChunkPrefix
from .spec import ActionSpec, DeltaMode
from .targets import chunk_to_targets

__all__ = [
    "ACTION_DIM",
    "ARMS",
    "ARM_DIM",
    "ARM_SLICES",
    "COMPONENTS",
    "DELTA_DIM",
    "GRIPPER",
    "ROTATION",
    "TRANSLATION",
    "ActionChunk",
    "ActionSpec",
    "ChunkAnchor",
    "ChunkPrefix",
    "DeltaMode",
    "chunk_from_poses",
    "chunk_or_raw",
    "chunk_to_targets",
    "euler_to_matrix",
    "matrix_to_euler",
]
