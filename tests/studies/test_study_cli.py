"""The study commands: bad input is one line and exit 2 with nothing written; Ctrl-C and a
killed worker lose no point."""

from __future__ import annotations

import csv
import io
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from studies_helpers import ACTUATOR, SHORT

from codesign_ocp.cli import main
from codesign_ocp.report.progress import StudyProgress
from codesign_ocp.studies import engine as engine_module
from codesign_ocp.studies import sweep
from codesign_ocp.studies.engine import Engine

#: how long a test waits for a subprocess at most (a safety net, not a measured limit)
PATIENCE_S = 300


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize(
    ("args", "fault"),
    [
        (["--vary", "parameters.nope=1,2"], "--vary parameters.nope: 'nope' is not declared"),
        (["--vary", "scenarios.0.N=a,b"], "--vary scenarios.0.N"),
        (["--vary", "parameters.c="], "--vary parameters.c: no values given"),
        (["--vary", "bogus.key=1,2"], "--vary bogus"),
        (["--vary", "parameters.c=1,2", "--vary", "parameters.c=3"], "varied twice"),
        (["--vary", "parameters.c=1,2", "--vary", "scenarios.0.N=10", "--zip"], "--zip"),
        (["--vary", "parameters.c=1", "--strategy", "nope"], "unknown strategy"),
        (["--vary", "parameters.c=1", "--workers", "0"], "--workers"),
        (["--vary", "solver.ipopt.nonsense=1,2"], "nonsense: no such IPOPT option"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_nothing_written(
    tmp_path: Path, capsys: pytest.CaptureFixture, args: list[str], fault: str
) -> None:
    out = tmp_path / "study"
    code = main(["sweep", ACTUATOR, "--out", str(out), *args])
    line = one_line(capsys.readouterr().err)
    assert code == 2
    assert fault in line
    assert not out.exists()


def test_a_model_component_refuses_an_unknown_setting(tmp_path: Path, capsys) -> None:
    out = tmp_path / "study"
    code = main(["sweep", SHORT, "--vary", "parameters.nope=1,2", "--out", str(out)])
    line = one_line(capsys.readouterr().err)
    assert code == 2 and "'nope' is not a setting of the suspension model" in line
    assert not out.exists()
    code = main(
        ["sweep", SHORT, "--vary", "model.options.roads.1.speed=10,fast", "--out", str(out)]
    )
    line = one_line(capsys.readouterr().err)
    assert code == 2 and "--vary model.options.roads.1.speed=fast" in line
    assert "expected a finite number" in line and not out.exists()


def test_unreachable_scheduler_is_one_line(
    tmp_path: Path, capsys, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(engine_module, "CONNECT_TIMEOUT_S", 1.0)
    out = tmp_path / "study"
    code = main(
        ["sweep", ACTUATOR, "--vary", "parameters.c=1,2", "--scheduler", "tcp://127.0.0.1:9"]
        + ["--out", str(out)]
    )
    line = one_line(capsys.readouterr().err)
    assert code == 2 and "--scheduler tcp://127.0.0.1:9: cannot reach the scheduler" in line
    assert not out.exists()


def test_sweep_command_on_an_existing_scheduler(engine, tmp_path: Path, capsys) -> None:
    address = engine.client.scheduler.address
    out = tmp_path / "study"
    code = main(
        ["sweep", ACTUATOR, "--vary", "solver.ipopt.max_iter=3,3000", "--scheduler", address]
        + ["--out", str(out)]
    )
    text = capsys.readouterr().out
    assert code == 1  # one point did not converge: said by the exit code, kept as a row
    assert "2 of 2 points: 2 solved, 0 already done, 1 not successful" in text
    data = json.loads((out / "sweep.json").read_text())
    assert data["engine"]["scheduler"] == address and data["engine"]["workers"] == 2
    assert (
        main(
            ["sweep", ACTUATOR, "--vary", "parameters.c=2,3", "--scheduler", address]
            + ["--out", str(tmp_path / "ok"), "--quiet"]
        )
        == 0
    )


def test_progress_line_counts_points() -> None:
    log = io.StringIO()
    p = StudyProgress(log, "sweep", 4, tty=False)
    p.point(1, 0, 1)
    p.point(2, 1, 2)
    lines = log.getvalue().splitlines()
    assert lines[0].startswith("sweep: 1/4 points done, 0 failed,") and "left" in lines[0]
    assert lines[1].startswith("sweep: 2/4 points done, 1 failed,")
    tty = io.StringIO()
    q = StudyProgress(tty, "sweep", 2, tty=True)
    q.point(2, 0, 2)
    q.close()
    assert tty.getvalue().startswith("\rsweep: 2/2 points done") and tty.getvalue().endswith("\n")


def wait_for(condition, what: str) -> None:
    t = time.monotonic()
    while not condition():
        assert time.monotonic() - t < PATIENCE_S, f"gave up waiting for {what}"
        time.sleep(0.1)


def csv_rows(path: Path) -> list[dict[str, str]]:
    try:
        with open(path, newline="") as fh:
            return list(csv.DictReader(fh))
    except FileNotFoundError:
        return []


@pytest.mark.parametrize(
    "sig,code,said",
    [(signal.SIGINT, 1, "(interrupted)"), (signal.SIGTERM, 143, "(terminated by SIGTERM)")],
)
def test_ctrl_c_or_sigterm_leaves_a_consistent_partial_table(
    tmp_path: Path, sig: int, code: int, said: str
) -> None:
    """Ctrl-C from a terminal, or SIGTERM to the process group as a job scheduler sends it."""
    out = tmp_path / "study"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "codesign_ocp.cli", "sweep", SHORT, "--workers", "2"]
    cmd += ["--vary", "model.options.roads.1.speed=linspace(10, 20, 12)", "--out", str(out)]
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
        # as from a terminal: Ctrl-C not ignored (a shell's background job inherits SIG_IGN)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        wait_for(lambda: len(csv_rows(out / "sweep.csv")) >= 1, "the first point")
        os.killpg(proc.pid, sig)  # as a terminal does: to the workers too
        stdout, stderr = proc.communicate(timeout=PATIENCE_S)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == code, stderr
    assert said in stdout and "nothing written" not in stderr
    assert "Traceback" not in stderr  # the workers leave Ctrl-C to the client
    rows = csv_rows(out / "sweep.csv")
    data = json.loads((out / "sweep.json").read_text())
    assert data["interrupted"] and 1 <= len(rows) == len(data["rows"]) < 12
    for r in rows:
        folder = out / r["folder"]
        assert (folder / "summary.json").is_file() and (folder / "point.json").is_file()
    done = sorted(p.name for p in (out / "points").iterdir() if (p / "point.json").is_file())
    assert done == sorted(Path(r["folder"]).name for r in rows)
    assert not [p for p in out.rglob("*") if ".tmp-" in p.name]


def test_a_killed_worker_loses_no_point(tmp_path: Path) -> None:
    """A worker killed (SIGKILL, by its pid) while it solves a point: the scheduler runs its
    points on the other worker (or the restarted one) and the sweep completes."""
    study, folder = sweep.plan(
        SHORT, ["model.options.roads.1.speed=linspace(10, 20, 6)"], out=str(tmp_path / "s")
    )
    killed: dict[str, object] = {}
    with Engine.start(workers=2) as eng:
        pids = eng.worker_pids()

        def kill_one_busy_worker() -> None:
            t = time.monotonic()
            while time.monotonic() - t < PATIENCE_S:
                busy = [w for w, keys in eng.client.processing().items() if keys]
                if busy:
                    key = next(iter(eng.client.processing()[busy[0]]))
                    killed.update(worker=busy[0], pid=pids[busy[0]], index=int(key.split("-")[-1]))
                    os.kill(pids[busy[0]], signal.SIGKILL)
                    return
                time.sleep(0.05)

        killer = threading.Thread(target=kill_one_busy_worker)
        killer.start()
        outcome = sweep.execute(study, folder, eng)
        killer.join()
    assert killed, "no worker was busy"
    rows = outcome.ordered()
    assert len(rows) == 6 and outcome.failed == 0, rows
    assert all(r["status"] == "Solve_Succeeded" for r in rows)
    # the point in flight on the killed worker was solved again by a live one
    assert rows[killed["index"]]["pid"] != killed["pid"]
    for r in rows:
        assert (tmp_path / "s" / r["folder"] / "summary.json").is_file()
