"""A solve whose process crashes (a segmentation fault in native code: IPOPT's linear solver,
say) takes neither the command down silently nor with a traceback: one line says how and when
it ended, the exit code is 1, and what there is is written (the last IPOPT iterate, marked;
before any, IPOPT's log and the configuration)."""

from __future__ import annotations

import ctypes
import faulthandler

from cli_helpers import CART_POLE, grid, one_error_line, summary, temp_leftovers
from test_cli_interrupts import ENDLESS, strategy_with

from codesign_ocp.cli import main
from codesign_ocp.report import run_folder as rf
from codesign_ocp.strategies import STRATEGIES


def segfault(*_, **__) -> None:
    """A read of address 0 in native code: SIGSEGV, as a crash inside IPOPT would be (pytest's
    fault handler off: it would print the child's Python stack first)."""
    faulthandler.disable()
    ctypes.string_at(0)


def solve(*args: str) -> int:
    return main(["solve", CART_POLE, *grid(60), "--quiet", *args])


def test_a_crash_before_any_iterate_is_one_line_and_keeps_the_log(workdir, monkeypatch, capsys):
    monkeypatch.setitem(STRATEGIES, "crash", segfault)
    assert solve("--strategy", "crash") == 1
    line = one_error_line(capsys.readouterr().err)
    assert "crashed (SIGSEGV: segmentation fault) after" in line
    assert "no IPOPT iterate" in line and "runs/cart_pole" in line
    run = workdir / "runs" / "cart_pole"
    s = summary(run)
    assert s["crashed"] is True and s["success"] is False and s["design"] is None
    assert s["status"].startswith("the solve's process crashed (SIGSEGV")
    assert (run / rf.IPOPT_LOG).is_file() and (run / "config.resolved.yaml").is_file()
    assert temp_leftovers(workdir) == []
    assert s["stages"][-1]["stage"] == rf.NLP_NOT_FINISHED  # nothing finished before it
    # such a folder has no design to simulate: one line, exit 2 (it was an internal error)
    assert main(["simulate", CART_POLE, "--design", str(run)]) == 2
    assert "the run has no design" in one_error_line(capsys.readouterr().err)


def test_a_crash_after_iterations_writes_the_last_iterate_marked(workdir, monkeypatch):
    monkeypatch.setitem(STRATEGIES, "crash", strategy_with(segfault, at=3))
    assert solve(*ENDLESS, "--strategy", "crash") == 1
    s = summary(workdir / "runs" / "cart_pole")
    assert s["success"] is False and s["interrupted"] is True
    assert s["status"].startswith("crashed (SIGSEGV: segmentation fault) after")
    assert s["iterations"] == 3
    assert s["objective"] is not None and s["design"] is not None
