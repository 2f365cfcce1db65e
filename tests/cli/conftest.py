"""CLI tests: the real `codesign` command on real problem files, in a fresh working directory."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(autouse=True)
def workdir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A fresh current directory: run folders (runs/<name>) are written here."""
    monkeypatch.chdir(tmp_path)
    return tmp_path
