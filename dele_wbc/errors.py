"""Named exception types of the stack.

Every error a user can trigger with bad input is one of these, so callers can
catch the family (``DeleWbcError``) or the precise kind.
"""


class DeleWbcError(Exception):
    """Base class of every error raised by dele_wbc."""


class RobotDescriptionError(DeleWbcError):
    """A robot description is missing, unknown or malformed."""


class UnknownRobotError(RobotDescriptionError):
    """``load_robot`` was asked for a robot the project does not ship."""


class ActionError(DeleWbcError, ValueError):
    """An action chunk is malformed: shape, dtype, non-finite or out-of-bounds values."""


class ControllerError(DeleWbcError):
    """A programming error at the controller's interface (wrong state size, wrong robot)."""


class RetimingError(DeleWbcError):
    """A plan cannot be retimed because its input is malformed (not a TOPP-RA failure)."""


class ConfigError(DeleWbcError, ValueError):
    """A configuration value is unknown or outside its documented range."""


class UnknownTaskError(DeleWbcError, KeyError):
    """``make_env`` was asked for a task the project does not ship."""


class RolloutError(DeleWbcError):
    """Trials could not be run at all: a worker process that cannot start, no trial that finished."""


class RolloutInterrupted(KeyboardInterrupt):
    """Ctrl-C stopped a rollout; the trials that had finished travel with it.

    A ``KeyboardInterrupt`` (``except Exception`` does not catch it), raised by
    the runner after every worker has stopped.

    Attributes:
        outcomes: the finished trials' outcomes (``TrialOutcome``), in seed order.
        n_trials: how many trials the rollout had.
        result: the ``EvalResult`` of the finished trials, set by ``evaluate``
            (None when none finished or no trial reported its stages).
    """

    def __init__(self, outcomes: list, n_trials: int, result: object = None) -> None:
        self.outcomes = list(outcomes)
        self.n_trials = n_trials
        self.result = result
        super().__init__(f"KeyboardInterrupt after {len(self.outcomes)} of {n_trials} trials had finished")

    def __reduce__(self):
        return type(self), (self.outcomes, self.n_trials, self.result)
