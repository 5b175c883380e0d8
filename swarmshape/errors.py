"""Exceptions raised for bad user input.

Every user-facing problem is reported as ``field.path: reason``; a command that
meets one prints each problem on its own line and exits with status 2.
"""

from __future__ import annotations


class SwarmshapeError(Exception):
    """Base class of the errors swarmshape reports to users."""


class ScenarioError(SwarmshapeError):
    """A scenario file, override or parameter set is invalid.

    Parameters
    ----------
    problems
        One ``field.path: reason`` string per problem found.
    """

    def __init__(self, problems: list[str] | str):
        if isinstance(problems, str):
            problems = [problems]
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class ParameterError(ScenarioError):
    """A strategy, tuner or sweep parameter is unknown or out of range."""
