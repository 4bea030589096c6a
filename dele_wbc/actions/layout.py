"""The action layout: the one place that knows where each number of a step lives.

A policy emits a chunk of ``H`` steps, each 14 numbers::

    [left:  dx dy dz droll dpitch dyaw g,
     right: dx dy dz droll dpitch dyaw g]

per arm a translation delta ``dp = (dx, dy, dz)`` [m], an Euler rotation delta
``d = (droll, dpitch, dyaw)`` [rad] (see ``euler``) and a gripper bit ``g``
(1 = close, 0 = open). Step indices in messages are 0-based rows of the chunk.
"""

from __future__ import annotations

ACTION_DIM = 14
"""Numbers per action step (both arms)."""
ARM_DIM = 7
"""Numbers per arm per step: 3 translation, 3 rotation, 1 gripper."""
DELTA_DIM = 6
"""Pose-delta numbers per arm per step (translation + rotation)."""
ARMS = ("left", "right")
"""Arm order within a step and along the arm axis of every array here."""
ARM_SLICES = (slice(0, ARM_DIM), slice(ARM_DIM, 2 * ARM_DIM))
"""Columns of each arm (ordered like ``ARMS``) in a 14-number step."""
TRANSLATION = slice(0, 3)
"""Translation offsets within an arm's 7 (and within ``ActionChunk.deltas``' last axis)."""
ROTATION = slice(3, 6)
"""Euler rotation offsets within an arm's 7 (and within ``ActionChunk.deltas``' last axis)."""
GRIPPER = 6
"""Gripper offset within an arm's 7."""
COMPONENTS = ("dx", "dy", "dz", "droll", "dpitch", "dyaw", "gripper")
"""Names of an arm's 7 numbers, as error messages and clip reports use them."""
