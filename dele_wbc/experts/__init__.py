"""Scripted experts: read the privileged state, emit ActionChunks like a policy."""

from .door import DoorExpert, DoorExpertConfig

__all__ = ["DoorExpert", "DoorExpertConfig"]
