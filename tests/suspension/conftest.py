"""Shared fixture of the suspension tests: one run of every strategy on short.yaml."""

from __future__ import annotations

import pytest
from suspension_helpers import SHORT, all_runs

from codesign_ocp.io import load_problem
from codesign_ocp.report import compare


@pytest.fixture(scope="session")
def short_outcomes() -> dict[str, compare.Outcome]:
    """Every strategy on short.yaml, once for the whole session, by run label."""
    spec = load_problem(SHORT)
    return {oc.run.label: oc for oc in compare.run_all(spec, all_runs())}
