"""The simultaneous optimum re-simulated with cvodes (the road through its spline).

On short.yaml (200 Hz) the trapezoidal cost is about 3 % below the accurate one: the rule is
second order and the rough road varies within a 5 ms interval. The difference is the
discretization's, so it falls by about four when the rate doubles (measured: 3.3 % at 200 Hz,
2.0 % at 250 Hz, 0.5 % at 500 Hz); at the thesis's 1000 Hz it is below 1 %.
"""

from __future__ import annotations

from suspension_helpers import SHORT, THESIS

from codesign_ocp.io import load_problem
from codesign_ocp.report.compare import resimulate
from codesign_ocp.strategies import run_strategy


def simultaneous_error(path, overrides=()) -> float:
    spec = load_problem(path, list(overrides))
    r = run_strategy("simultaneous", spec.problem, spec.transcription, spec.solver_options)
    assert r.success
    return resimulate(spec.problem, r.solution)["relative_difference"]


def test_short_grid_agrees_to_its_discretization_error():
    e200 = simultaneous_error(SHORT)
    e400 = simultaneous_error(SHORT, ["parameters.rate_hz=400", "parameters.hold=4"])
    assert 0 < e200 < 0.05
    assert 0 < e400 < e200 / 3  # second order: a quarter, give or take


def test_thesis_grid_agrees_within_one_percent():
    assert abs(simultaneous_error(THESIS)) < 0.01
