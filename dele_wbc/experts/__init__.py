"""Scripted experts: read the privileged state, emit ActionChunks like a policy."""

from .door import DoorExpert, DoorExpertConfig
from .microwave import MicrowaveExpert, MicrowaveExpertConfig

__all__ = ["DoorExpert", "DoorExpertConfig", "MicrowaveExpert", "MicrowaveExpertConfig"]
