"""CLI tests run in a temporary working directory with the stand-in problem loader."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import cli_standin
import pytest
import yaml


@pytest.fixture(autouse=True)
def workdir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A fresh current directory; `codesign_ocp.io.loader` is the stand-in."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setitem(sys.modules, "codesign_ocp.io.loader", cli_standin)
    return tmp_path


@pytest.fixture
def problem_file(workdir: Path) -> Callable[..., Path]:
    """Write a stand-in problem file: problem_file("actuator_sizing", N=10, ...)."""

    def make(example: str = "actuator_sizing", name: str | None = None, **keys) -> Path:
        data = {"example": example, "N": 10, "description": f"stand-in {example}", **keys}
        if name:
            data["name"] = name
        path = workdir / f"{name or example}.yaml"
        path.write_text(yaml.safe_dump(data))
        return path

    return make


def temp_leftovers(root: Path) -> list[Path]:
    """Files or folders left by atomic writes (their temporary names hold '.tmp-')."""
    return [p for p in root.rglob("*") if ".tmp-" in p.name]
