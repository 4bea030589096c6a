"""A scripted whole-body add-ice expert that speaks the policy's chunk interface.

Modules, one concept each:

- ``config``: ``LEFT_PHASES``, ``RIGHT_PHASES`` and ``IceExpertConfig``, the speeds,
  offsets and angles.
- ``expert``: ``IceExpert``, the two hands' phase machines, their goals and the chunks
  (what each phase does: its module docstring).
"""

from .config import LEFT_PHASES, RIGHT_PHASES, IceExpertConfig
from .expert import IceExpert

__all__ = ["LEFT_PHASES", "RIGHT_PHASES", "IceExpert", "IceExpertConfig"]
