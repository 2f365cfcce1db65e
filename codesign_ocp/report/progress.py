"""Watching IPOPT while it runs: its output captured to a log file, iterations parsed as they come.

CasADi prints IPOPT's output through Python's `sys.stdout`. During a solve `capture_ipopt` points
`sys.stdout` at a line-buffered log file (a C-level writer, so no Python code runs inside IPOPT's
prints and Ctrl-C still reaches CasADi's interrupt check) and a thread follows the file, parsing
iteration lines for a live progress line. No IPOPT callback is involved, so large NLPs pay nothing.
"""

from __future__ import annotations

import math
import re
import shutil
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TextIO

#: an IPOPT iteration line: iter[r] objective inf_pr inf_du lg(mu) ...
_ITER = re.compile(r"^\s*(\d+)(r?)\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)")
#: the first line IPOPT prints for every solve
_START = "This is Ipopt version"


@dataclass
class Iterate:
    """One IPOPT iteration; `solve` counts the IPOPT runs of one command (1, 2, ...)."""

    solve: int
    iter: int
    objective: float
    inf_pr: float
    inf_du: float
    restoration: bool = False

    def to_dict(self) -> dict:
        """One row of convergence.csv."""
        return asdict(self)


def parse_iteration(line: str, solve: int = 1) -> Iterate | None:
    """The iterate of an IPOPT iteration line, or None for any other line."""
    m = _ITER.match(line)
    if not m:
        return None
    try:
        obj, pr, du = (float(m.group(k)) for k in (3, 4, 5))
    except ValueError:
        return None
    return Iterate(solve, int(m.group(1)), obj, pr, du, m.group(2) == "r")


def iterates_from_stats(stats: dict) -> list[Iterate]:
    """Iterates from CasADi's `solver.stats()["iterations"]` (the last solve only)."""
    its = stats.get("iterations") or {}
    obj, pr, du = (list(its.get(k, [])) for k in ("obj", "inf_pr", "inf_du"))
    return [
        Iterate(1, k, float(o), float(p), float(d)) for k, (o, p, d) in enumerate(zip(obj, pr, du))
    ]


def format_iterate(it: Iterate, elapsed: float) -> str:
    """One progress line: solve, iteration, objective, infeasibilities."""
    solve = f"solve {it.solve} " if it.solve > 1 else ""
    r = "r" if it.restoration else " "
    return (
        f"{solve}iter {it.iter:4d}{r} objective {it.objective: .7e}  inf_pr {it.inf_pr:.2e}  "
        f"inf_du {it.inf_du:.2e}  [{elapsed:.1f} s]"
    )


class ProgressLine:
    """Shows the latest iterate: a rewritten line on a TTY, a plain line now and then in a log."""

    def __init__(
        self, stream: TextIO, tty: bool | None = None, interval: float | None = None
    ) -> None:
        self.stream = stream
        self.tty = stream.isatty() if tty is None else tty
        self.interval = interval if interval is not None else (0.1 if self.tty else 2.0)
        self.start = time.perf_counter()
        self._lock = threading.Lock()
        self._last_shown = -math.inf
        self._pending: Iterate | None = None
        self._width = 0

    def _emit(self, text: str) -> None:
        if self.tty:
            text = text[: shutil.get_terminal_size().columns - 1]  # wrapped lines cannot redraw
            self.stream.write("\r" + text + " " * max(self._width - len(text), 0))
            self._width = len(text)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def message(self, text: str) -> None:
        """A phase without iterates, e.g. building the NLP (on a TTY only; logs get iterates)."""
        if self.tty:
            with self._lock:
                self._emit(f"{text} [{time.perf_counter() - self.start:.1f} s]")

    def update(self, it: Iterate) -> None:
        """Show an iterate (at most every `interval` seconds, always the first)."""
        now = time.perf_counter()
        with self._lock:
            if it.iter == 0 or now - self._last_shown >= self.interval:
                self._emit(format_iterate(it, now - self.start))
                self._last_shown, self._pending = now, None
            else:
                self._pending = it

    def close(self) -> None:
        """Show the last iterate if it was held back, and end the TTY line."""
        with self._lock:
            if self._pending is not None:
                self._emit(format_iterate(self._pending, time.perf_counter() - self.start))
                self._pending = None
            if self.tty and self._width:
                self.stream.write("\n")
                self.stream.flush()
                self._width = 0


class _Follower(threading.Thread):
    """Reads a growing log file line by line and parses iterates until told to stop."""

    def __init__(self, path: Path, progress: ProgressLine | None) -> None:
        super().__init__(name="ipopt-log-follower", daemon=True)
        self.path, self.progress = path, progress
        self.iterates: list[Iterate] = []
        self.stop = threading.Event()
        self._solve = 0

    def _line(self, line: str) -> None:
        if line.startswith(_START):
            self._solve += 1
        it = parse_iteration(line, max(self._solve, 1))
        if it is not None:
            self.iterates.append(it)
            if self.progress is not None:
                self.progress.update(it)

    def run(self) -> None:
        rest = ""
        with open(self.path, encoding="utf-8", errors="replace") as fh:
            while True:
                chunk = fh.read()
                if chunk:
                    *lines, rest = (rest + chunk).split("\n")
                    for line in lines:
                        self._line(line)
                elif self.stop.is_set():
                    break
                else:
                    self.stop.wait(0.1)
        if rest:
            self._line(rest)


@contextmanager
def stdout_to(log_path: str | Path) -> Iterator[None]:
    """Send everything printed to `sys.stdout` (IPOPT's output) to the end of `log_path`, line
    by line, for the duration (a solve in a child process writes the parent's log this way)."""
    log = open(log_path, "a", encoding="utf-8", buffering=1)  # noqa: SIM115 (closed below)
    saved = sys.stdout
    sys.stdout = log
    try:
        yield
    finally:
        sys.stdout = saved
        log.close()


@contextmanager
def follow_log(
    log_path: str | Path, progress: ProgressLine | None = None
) -> Iterator[list[Iterate]]:
    """Parse the iterates written to `log_path` while the block runs (shown on `progress`).

    Yields the list of iterates, filled as IPOPT runs and complete after the block."""
    follower = _Follower(Path(log_path), progress)
    follower.start()
    try:
        yield follower.iterates
    finally:
        follower.stop.set()
        follower.join()
        if progress is not None:
            progress.close()


@contextmanager
def capture_ipopt(
    log_path: str | Path, progress: ProgressLine | None = None
) -> Iterator[list[Iterate]]:
    """IPOPT's output of the block's solves to a new `log_path`, its iterates parsed as they come
    (`stdout_to` and `follow_log` together, in this process)."""
    Path(log_path).write_text("", encoding="utf-8")
    with follow_log(log_path, progress) as iterates, stdout_to(log_path):
        yield iterates


class StudyProgress(ProgressLine):
    """Points done of a study: done / total, failed, elapsed and an estimate of what is left;
    a rewritten line on a TTY, one plain line per point in a log."""

    def __init__(self, stream: TextIO, label: str, total: int, tty: bool | None = None) -> None:
        super().__init__(stream, tty, interval=0.0)
        self.label, self.total = label, total

    def point(self, done: int, failed: int, solved_now: int) -> None:
        """After a point: `done` of the total have rows, `failed` of them did not succeed,
        `solved_now` were solved by this command (the estimate's rate)."""
        elapsed = time.perf_counter() - self.start
        left = self.total - done
        estimate = (
            f", about {elapsed / solved_now * left:.0f} s left" if solved_now and left else ""
        )
        with self._lock:
            self._emit(
                f"{self.label}: {done}/{self.total} points done, {failed} failed, "
                f"{elapsed:.1f} s{estimate}"
            )
