"""The policy package's exception types (all ``DelePolicyError``)."""

from __future__ import annotations

from pathlib import Path

from dele_wbc.errors import ConfigError


class DelePolicyError(Exception):
    """Base class of every error this package raises on purpose."""


class PolicyConfigError(DelePolicyError, ConfigError):
    """A ``DeleConfig`` or ``TrainConfig`` field is outside its documented range (a
    ``ConfigError``, as a bad field of every config of the project is)."""


class EncoderError(DelePolicyError, RuntimeError):
    """A frozen encoder cannot be loaded or is given input of the wrong form."""


class DatasetError(DelePolicyError, ValueError):
    """A training dataset is missing, malformed or does not match the config."""


class RequestError(DelePolicyError, ValueError):
    """A request to the policy server is malformed: the message names the key and the problem."""


class FileProblem:
    """Mixin of the errors about one file: ``"<path>: <problem>"``.

    Attributes:
        path: the file (or folder) at fault.
        problem: what is wrong with it, in words.
    """

    def __init__(self, path: str | Path, problem: str) -> None:
        self.path = Path(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")

    def __reduce__(self):
        # rebuilt from (path, problem), not from the joined message: an error raised in a
        # worker process arrives in the parent as itself
        return type(self), (self.path, self.problem)


class CheckpointError(FileProblem, DelePolicyError, ValueError):
    """A checkpoint is missing, corrupt, truncated or does not match the model (``path``, ``problem``)."""
