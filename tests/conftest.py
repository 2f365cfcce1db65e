"""Test session set-up shared by every directory."""

import os
import signal

# CasADi's virtual machine for every test but those of the compiled path, which set
# CODESIGN_JIT themselves: a compile takes seconds per function (codesign_ocp/compiled.py)
os.environ.setdefault("CODESIGN_JIT", "0")


def pytest_configure(config):
    """A shell starts background jobs with Ctrl-C ignored (SIG_IGN), which Python then leaves
    alone: the interrupt tests, which press Ctrl-C on this process, would see nothing happen.
    The suite runs as from a terminal, wherever it is started."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
