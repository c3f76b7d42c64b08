"""The errors a user of the sandbox can meet, each meant to be read as one line."""


class SandboxError(Exception):
    """Base class of every error the sandbox raises on purpose."""


class ParamError(SandboxError, ValueError):
    """A parameter value (or combination) that the lesson does not accept.

    The message names the parameter, the value and what is allowed.
    """


class InstabilityError(SandboxError, ArithmeticError):
    """The instability guard stopped a simulation.

    Attributes: ``frame`` (the frame that failed), ``metric`` (what was out of bounds),
    ``value`` and ``limit`` (the lesson's stability limit in words, or None).
    """

    def __init__(self, message, *, frame, metric, value=None, limit=None):
        super().__init__(message)
        self.frame = frame
        self.metric = metric
        self.value = value
        self.limit = limit


class RuntimeConflict(SandboxError, RuntimeError):
    """``sandbox.init`` was called again with settings other than the first call's."""
