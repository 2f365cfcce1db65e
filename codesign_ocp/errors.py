"""The package's exception types: user mistakes get their own, so a CLI prints a line."""

from __future__ import annotations


class CodesignError(Exception):
    """Any error raised on purpose by codesign_ocp."""


class ProblemError(CodesignError, ValueError):
    """A problem definition is wrong: the message names the item at fault."""


class SolveError(CodesignError):
    """A solve could not be carried out (not: did not converge, which is a status)."""


class InputError(CodesignError):
    """A user input file or option is wrong: one line naming the file, the place and the fault."""

    def __init__(
        self,
        message: str,
        file: str | None = None,
        location: str | None = None,
        line: int | None = None,
    ) -> None:
        self.file, self.location, self.line, self.message = file, location, line, message
        super().__init__(str(self))

    def __reduce__(self) -> tuple:  # pickled whole (an error raised in a child process)
        return (type(self), (self.message, self.file, self.location, self.line))

    def __str__(self) -> str:
        where = self.file or "<input>"
        if self.line is not None:
            where += f":{self.line}"
        if self.location:
            where += f": {self.location}"
        return f"{where}: {self.message}"


class RunFailed(CodesignError):
    """A command failed without a result to write (exit 1; the message is one line)."""


class Stopped(RunFailed):
    """A run was stopped (Ctrl-C, a time limit) before it had a result to keep."""


class Terminated(BaseException):
    """SIGTERM: unwinds like KeyboardInterrupt, so staged output folders are removed."""
