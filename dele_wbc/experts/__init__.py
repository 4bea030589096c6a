"""Scripted experts: read the privileged state, emit ActionChunks like a policy."""

from .door import DoorExpert, DoorExpertConfig
from .ice import IceExpert, IceExpertConfig
from .microwave import MicrowaveExpert, MicrowaveExpertConfig
from .pepsi import PepsiExpert, PepsiExpertConfig

__all__ = [
    "DoorExpert",
    "DoorExpertConfig",
    "IceExpert",
    "IceExpertConfig",
    "MicrowaveExpert",
    "MicrowaveExpertConfig",
    "PepsiExpert",
    "PepsiExpertConfig",
]
