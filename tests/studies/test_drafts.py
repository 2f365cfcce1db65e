"""Point drafts: named by their worker's pid; a dead worker's drafts are removed by the next."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from codesign_ocp.studies import worker


def test_drafts_of_dead_workers_are_removed_and_live_ones_kept(tmp_path: Path) -> None:
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)  # fmt: skip
    gone = tmp_path / f"{worker.DRAFT}{int(dead.stdout)}-abc"
    mine = tmp_path / f"{worker.draft_prefix()}xyz"
    legacy = tmp_path / f"{worker.DRAFT}q1w2e3"  # no pid in its name: not ours to judge
    other = tmp_path / "unrelated-123-x"
    for d in (gone, mine, legacy, other):
        (d / "sub").mkdir(parents=True)
        (d / "sub" / "summary.json").write_text("{}")
    assert worker.remove_dead_drafts(tmp_path) == 1
    assert not gone.exists()
    assert mine.exists() and legacy.exists() and other.exists()
    assert worker.draft_prefix() == f"{worker.DRAFT}{os.getpid()}-"


def _malloc_trim() -> str | None:
    return os.environ.get("MALLOC_TRIM_THRESHOLD_")


def test_workers_keep_glibc_s_own_malloc_trim_threshold(engine) -> None:
    """Dask's default MALLOC_TRIM_THRESHOLD_=65536 made IPOPT's solves 24 % slower; the
    embedded cluster's workers start without it, with one BLAS/OpenMP thread."""
    from codesign_ocp.studies.engine import worker_environ

    assert "MALLOC_TRIM_THRESHOLD_" not in worker_environ()
    assert worker_environ().get("OMP_NUM_THREADS") in (1, "1")
    assert set(engine.client.run(_malloc_trim).values()) == {None}
