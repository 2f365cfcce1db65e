"""Output folders that cannot be made, problems too large for memory, and two commands writing
to one folder at once: exit 2 with one line, before any solving work, nothing left behind."""

from __future__ import annotations

import errno
import os
import resource
import signal
import subprocess
import sys

import pytest
from cli_helpers import ACTUATOR, grid, one_error_line, summary, temp_leftovers

from codesign_ocp import atomic
from codesign_ocp.cli import main
from codesign_ocp.strategies import STRATEGIES

COMMANDS = ["solve", "sparsity", "simulate", "compare"]


def no_solving(*args, **kw):
    raise AssertionError("a solve started")  # would come back as exit 3


@pytest.fixture
def refuse_to_solve(monkeypatch):
    for name in list(STRATEGIES):
        monkeypatch.setitem(STRATEGIES, name, no_solving)


def bad_out(command: str, out: str, capsys) -> str:
    args = [command, ACTUATOR, *grid(10), "--out", out]
    if command in ("solve", "compare"):
        args.append("--quiet")
    assert main(args) == 2
    return one_error_line(capsys.readouterr().err)


@pytest.mark.parametrize("command", COMMANDS)
def test_out_inside_proc_exits_2(command, workdir, capsys, refuse_to_solve):
    line = bad_out(command, "/proc/codesign_test_out", capsys)
    assert line.startswith("/proc/codesign_test_out: cannot create the output folder here")


@pytest.mark.parametrize("command", COMMANDS)
def test_out_below_a_file_exits_2(command, workdir, capsys, refuse_to_solve):
    (workdir / "notes.txt").write_text("keep me")
    line = bad_out(command, "notes.txt/sub", capsys)
    assert "notes.txt is a file, not a folder" in line
    assert (workdir / "notes.txt").read_text() == "keep me"
    assert sorted(p.name for p in workdir.iterdir()) == ["notes.txt"]


@pytest.mark.parametrize("command", COMMANDS)
def test_out_without_write_permission_exits_2(command, workdir, capsys, monkeypatch):
    """(Tests run as root here, whom a read-only folder does not stop: the refusal the file
    system gives is simulated.)"""
    real_mkdir = os.mkdir

    def refused(path, *args, **kw):
        if ".tmp-" in os.fspath(path):
            raise PermissionError(errno.EACCES, "Permission denied", os.fspath(path))
        return real_mkdir(path, *args, **kw)

    monkeypatch.setattr(os, "mkdir", refused)
    for name in list(STRATEGIES):
        monkeypatch.setitem(STRATEGIES, name, no_solving)
    line = bad_out(command, "readonly/out", capsys)
    assert "cannot create the output folder here: Permission denied" in line
    assert not (workdir / "readonly").exists() and temp_leftovers(workdir) == []


def test_a_problem_name_too_long_for_a_folder_exits_2(workdir, capsys, refuse_to_solve):
    name = "a" * 300
    assert main(["solve", ACTUATOR, *grid(10), "--set", f"name={name}", "--quiet"]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "the folder name is 300 bytes long, more than the 255" in line
    assert not (workdir / "runs").exists()


def test_a_long_name_that_fits_gets_a_staged_folder_that_fits(workdir):
    out = "b" * 250  # the staged sibling .<name>.tmp-XXXXXXXX would exceed 255 bytes uncut
    assert main(["solve", ACTUATOR, *grid(10), "--out", out, "--quiet"]) == 0
    assert summary(workdir / out)["success"] is True
    assert temp_leftovers(workdir) == []


@pytest.mark.parametrize("command", ["solve", "check", "sparsity", "simulate", "compare"])
def test_a_problem_too_large_for_memory_exits_2_with_the_estimate(command, workdir):
    """N = 10^8: refused from its estimated size before anything is built. (In a process whose
    address space is capped at 4 GB, so that a regression fails here, not the machine.)"""

    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))

    cmd = [sys.executable, "-m", "codesign_ocp.cli", command, ACTUATOR]
    cmd += ["--set", "scenarios.0.N=100000000"]
    done = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, preexec_fn=cap)
    assert done.returncode == 2, done.stderr
    line = one_error_line(done.stderr)
    assert line.startswith(f"{ACTUATOR}: scenarios[0].N: N = 100000000 makes an NLP of about")
    assert "of memory (estimate); this machine has" in line
    assert not (workdir / "runs").exists()


def test_a_folder_in_use_by_another_command_exits_2_naming_its_pid(workdir, capsys):
    target = workdir / "runs" / "actuator_sizing"
    target.parent.mkdir()
    with atomic.folder_lock(target):  # another codesign command writing there
        assert main(["solve", ACTUATOR, *grid(10), "--quiet"]) == 2
        line = one_error_line(capsys.readouterr().err)
    assert f"in use by pid {os.getpid()}" in line
    assert not target.exists()
    assert main(["solve", ACTUATOR, *grid(10), "--quiet"]) == 0  # free again
    assert sorted(p.name for p in target.parent.iterdir()) == ["actuator_sizing"]  # no lock file


def test_a_linear_solver_missing_from_this_ipopt_exits_2_naming_the_available_ones(workdir, capsys):
    rc = main(["solve", ACTUATOR, *grid(10), "--set", "solver.ipopt.linear_solver=ma57"])
    line = one_error_line(capsys.readouterr().err)
    assert rc == 2
    assert "solver.ipopt.linear_solver: 'ma57' is not in this IPOPT build" in line
    assert "available: mumps" in line
    assert not (workdir / "runs").exists()


class _Stop(BaseException):
    """What a SIGTERM handler raises (as Terminated)."""


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_an_atomic_write_is_raised_after_it(tmp_path, sig):
    """Ctrl-C or SIGTERM arriving inside an atomic write (here between creating the temporary
    file and renaming it) is raised once the write is complete: the file whole, no temporary
    file left (a SIGTERM to a sweep once left `.sweep.json.tmp-*` behind)."""

    def handler(signum, frame):
        raise _Stop(signum)

    previous = signal.signal(sig, handler)
    target = tmp_path / "table.json"
    try:
        with pytest.raises(_Stop):
            with atomic.open_atomic(target) as fh:
                fh.write("first half, ")
                signal.raise_signal(sig)
                fh.write("second half")
        assert target.read_text() == "first half, second half"
        assert [p.name for p in tmp_path.iterdir()] == ["table.json"]
        assert signal.getsignal(sig) is handler  # the handler is back in place
        with pytest.raises(_Stop):  # and acts at once outside a write
            signal.raise_signal(sig)
    finally:
        signal.signal(sig, previous)


def test_a_signal_as_a_staged_folder_is_renamed_leaves_no_staging(tmp_path, monkeypatch):
    def handler(signum, frame):
        raise _Stop(signum)

    swap = atomic._swap_into_place

    def swap_with_a_signal(tmp, target):
        signal.raise_signal(signal.SIGTERM)
        swap(tmp, target)

    monkeypatch.setattr(atomic, "_swap_into_place", swap_with_a_signal)
    previous = signal.signal(signal.SIGTERM, handler)
    try:
        with pytest.raises(_Stop):
            with atomic.staged_folder(tmp_path / "run", "test") as d:
                (d / "summary.json").write_text("{}")
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert (tmp_path / "run" / "summary.json").is_file()
    assert not [p for p in tmp_path.iterdir() if atomic.TEMP_TAG in p.name]
