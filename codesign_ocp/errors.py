"""The package's exception types: one for user mistakes, so a CLI can print a line, not a traceback."""

from __future__ import annotations


class CodesignError(Exception):
    """Any error raised on purpose by codesign_ocp."""


class ProblemError(CodesignError, ValueError):
    """A problem definition is wrong: the message names the item at fault."""


class SolveError(CodesignError):
    """A solve could not be carried out (not: did not converge, which is a status)."""
