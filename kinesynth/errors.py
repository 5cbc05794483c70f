"""The exception hierarchy of kinesynth.

Every error is a ``KinesynthError``; its message names the offending input (file, field, joint,
example index) and says what would be valid.
"""

from __future__ import annotations


class KinesynthError(Exception):
    """Root of every error raised by kinesynth."""


class InvalidInputError(KinesynthError, ValueError):
    """An argument, array or file content is malformed (wrong shape, NaN, unknown name...)."""


class RobotLoadError(KinesynthError):
    """A robot model could not be found or parsed."""


class TrajectoryFileError(KinesynthError):
    """A trajectory file could not be read or written."""


class InfeasibleError(KinesynthError):
    """A solver could not reach a feasible result; ``conflicts`` names the constraints involved."""

    def __init__(self, message: str, conflicts: tuple[str, ...] = ()) -> None:
        super().__init__(message)
        self.conflicts = tuple(conflicts)


class KinesynthWarning(UserWarning):
    """A result was produced but something about it deserves the user's attention."""
