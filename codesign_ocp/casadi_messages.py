"""CasADi's messages of a failing evaluation, kept instead of printed.

When an integrator fails inside a CasADi Function (a design search's simulation at a trial
design that runs CVODES out of steps, say), CasADi prints SUNDIALS' warning and then the failed
call's inputs, about ten lines on stderr per failure: a search with a hundred failed trials
fills a log with a thousand lines that say nothing the search does not already count. CasADi
writes these through Python's `sys.stderr`, so they can be taken aside and summed up in one
line (`reason`).
"""

from __future__ import annotations

import contextlib
import io
import re
from collections.abc import Iterator

_RETURNED = re.compile(r'returned "([A-Z_]+)"')


@contextlib.contextmanager
def kept_messages() -> Iterator[list[str]]:
    """Within the block, what CasADi (or anything else) writes to `sys.stderr` is kept in the
    list yielded (one entry per line, filled when the block ends) instead of printed."""
    buf = io.StringIO()
    lines: list[str] = []
    try:
        with contextlib.redirect_stderr(buf):
            yield lines
    finally:
        lines.extend(buf.getvalue().splitlines())


def reason(lines: list[str], error: BaseException | None = None) -> str:
    """One line saying why an evaluation failed: the solver's return flag from the exception
    (`CV_TOO_MUCH_WORK`), with SUNDIALS' own first message (`At t = 51.56, mxstep steps taken
    before reaching tout.`); the inputs CasADi dumps are left out."""
    said = [
        s.strip()
        for s in lines
        if s.strip() and not s.startswith(("Function ", "Input ", "CasADi - "))
    ]
    flag = _RETURNED.search(str(error)) if error is not None else None
    parts = ([flag.group(1)] if flag else []) + said[:1]
    if not parts and error is not None:
        parts = [str(error).strip().splitlines()[-1]]
    return ": ".join(parts) or "no message"
