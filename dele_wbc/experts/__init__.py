"""Scripted experts: read the privileged state, emit ActionChunks like a policy."""

from .door import DoorExpert, DoorExpertConfig
from .microwave import MicrowaveExpert, MicrowaveExpertConfig
from .pepsi import PepsiExpert, PepsiExpertConfig

__all__ = [
    "DoorExpert",
    "DoorExpertConfig",
    "MicrowaveExpert",
    "MicrowaveExpertConfig",
    "PepsiExpert",
    "PepsiExpertConfig",
]
