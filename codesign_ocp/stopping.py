"""When the solves of this process stop early: Ctrl-C, a parent process, a wall-clock limit.

`STOP` is the one process-wide request that every `Solver`'s IPOPT iteration callback checks:
once it holds a reason, IPOPT stops at its next iteration with the point it has, and the solve
raises `SolveInterrupted` with that point. It is set by Ctrl-C during a solve (a flag, never an
exception thrown through CasADi), by a parent process through shared memory (a solve run in a
child process, `strategies.isolated`), or by a deadline (`time_limit`). A solve that has
already converged when the request comes keeps its result.

The callback can also hand each iterate to a `sink` (the parent's shared copy of the last
iterate, for a child that has to be killed inside a factorization).
"""

from __future__ import annotations

import math
import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

INTERRUPTED = "interrupted"
#: a SIGTERM (a job scheduler's wall time, `kill`, `timeout`): stopped like Ctrl-C
TERMINATED = "terminated (SIGTERM)"
#: codes a parent process writes into the shared stop value
CODES = {1: INTERRUPTED, 2: "time limit", 3: TERMINATED}


def time_limit_reason(limit_s: float) -> str:
    return f"time limit ({limit_s:g} s) reached"


class StopRequest:
    """Why this process's solves should stop now (None: they should not)."""

    def __init__(self) -> None:
        self.reason: str | None = None
        self.deadline: float | None = None  # time.monotonic()
        self.limit_s: float | None = None
        #: a multiprocessing value a parent process sets (a key of CODES)
        self.shared: Any = None
        #: a multiprocessing value this process sets to 1 once it has seen the parent's request
        #: (it is then winding up: the parent gives it longer before killing it)
        self.seen: Any = None
        #: called with (nlp, w, p, iteration, objective) at every IPOPT iteration
        self.sink: Callable[..., None] | None = None
        #: how many `time_limit` blocks are open (0: a lone solve owns the request)
        self.depth = 0

    def check(self) -> str | None:
        """The reason to stop, if there is one now."""
        if self.reason is None and self.shared is not None and self.shared.value:
            code = int(self.shared.value)
            self.reason = (
                time_limit_reason(self.limit_s or math.nan)
                if code == 2
                else CODES.get(code, INTERRUPTED)
            )
            if self.seen is not None:
                self.seen.value = 1
        if self.reason is None and self.deadline is not None and time.monotonic() >= self.deadline:
            self.reason = time_limit_reason(self.limit_s or math.nan)
        return self.reason

    def request(self, reason: str = INTERRUPTED) -> None:
        if self.reason is None:
            self.reason = reason


STOP = StopRequest()


@contextmanager
def time_limit(limit_s: float | None) -> Iterator[StopRequest]:
    """Within this block the solves stop when `limit_s` seconds have passed (None: no limit),
    and a stop request from before the block is forgotten."""
    if limit_s is not None and not (limit_s > 0 and math.isfinite(limit_s)):
        raise ValueError(f"time limit must be a positive number of seconds, got {limit_s}")
    saved = (STOP.reason, STOP.deadline, STOP.limit_s)
    STOP.reason = None
    if limit_s is not None:
        STOP.deadline, STOP.limit_s = time.monotonic() + float(limit_s), float(limit_s)
    STOP.depth += 1
    try:
        yield STOP
    finally:
        STOP.depth -= 1
        STOP.reason, STOP.deadline, STOP.limit_s = saved


class counting_sigint:  # noqa: N801 (a context manager, named as one)
    """Within the block, Ctrl-C is counted (`count`) instead of raising KeyboardInterrupt, and
    with `sigterm=True` SIGTERM too (`terminated`) instead of its handler's action (main
    thread only; elsewhere signals are left alone)."""

    def __init__(self, sigterm: bool = False) -> None:
        self.count = 0
        self.terminated = 0
        self.sigterm = sigterm
        self.previous: dict[int, Any] = {}

    def __enter__(self) -> counting_sigint:
        if threading.current_thread() is threading.main_thread():
            self.previous[signal.SIGINT] = signal.signal(signal.SIGINT, self._handler)
            if self.sigterm:
                self.previous[signal.SIGTERM] = signal.signal(signal.SIGTERM, self._handler)
        return self

    def _handler(self, signum: int, frame: Any) -> None:
        if signum == signal.SIGTERM:
            self.terminated += 1
        else:
            self.count += 1

    def __exit__(self, *exc: Any) -> None:
        for signum, previous in self.previous.items():
            signal.signal(signum, previous)
