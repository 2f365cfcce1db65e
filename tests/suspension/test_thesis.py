"""thesis.yaml against the thesis (SPEC §1: Tables 2.3, 2.5, 2.6): the whole comparison, about
two minutes, so it runs in the default suite."""

from __future__ import annotations

import numpy as np
import pytest
from suspension_helpers import THESIS, all_runs, mpc_costs

from codesign_ocp.io import load_config, load_problem
from codesign_ocp.report import compare
from codesign_ocp.strategies.base import CoDesignSetup
from codesign_ocp.strategies.nested_mpc import ClosedLoopMPC, forward_differences
from codesign_ocp.strategies.options import resolve
from codesign_ocp.strategies.partial import passive_stage


@pytest.fixture(scope="module")
def thesis_outcomes() -> dict[str, compare.Outcome]:
    spec = load_problem(THESIS)
    return {oc.run.label: oc for oc in compare.run_all(spec, all_runs(fast=False))}


def J(outcomes, label: str) -> float:
    oc = outcomes[label]
    assert oc.result is not None, f"{label} raised: {oc.error}"
    return oc.result.objective


def test_every_strategy_converges(thesis_outcomes):
    """The flagship comparison ends with exit 0: each strategy converged by its own criterion
    (nested_mpc: its outer search, with the closed loop keeping the constraints; iterative:
    the cost settled before its cycle limit), none stopped at an iteration cap."""
    assert set(thesis_outcomes) == {r.label for r in all_runs(fast=False)}
    for label, oc in thesis_outcomes.items():
        assert oc.result is not None, f"{label} raised: {oc.error}"
        assert oc.result.success, f"{label}: {oc.result.status}"
        assert oc.result.solution.max_violation < 1e-6, label


@pytest.mark.parametrize("strategy", ["passive", "sequential", "simultaneous"])
def test_within_half_a_percent_of_the_thesis(thesis_outcomes, strategy):
    published = compare.published(load_config(THESIS))["objective"][strategy]
    assert J(thesis_outcomes, strategy) == pytest.approx(published, rel=5e-3)


def test_orderings(thesis_outcomes):
    Jp, Js, Ji, Jsim = (
        J(thesis_outcomes, s) for s in ("passive", "sequential", "iterative", "simultaneous")
    )
    assert Jsim <= Ji <= Js <= Jp
    for label in thesis_outcomes:
        assert Jsim <= J(thesis_outcomes, label) * (1 + 1e-6), label


@pytest.mark.parametrize("nested", ["nested", "nested_qp"])
def test_nested_equals_simultaneous(thesis_outcomes, nested):
    assert J(thesis_outcomes, nested) == pytest.approx(J(thesis_outcomes, "simultaneous"), rel=5e-3)


def test_mpc_decreasing_in_its_horizon(thesis_outcomes):
    costs = [c for _, c in mpc_costs(thesis_outcomes)]
    assert len(costs) == 3
    assert all(b <= a for a, b in zip(costs, costs[1:])), costs
    assert min(costs) >= J(thesis_outcomes, "simultaneous")


def test_mpc_outer_gradient_stays_between_the_kinks():
    """nested_mpc's default forward-difference step gives the derivative of the closed-loop cost
    (H = 50 ms, at the outer start): a step ten times smaller agrees to 1e-3 of the gradient's
    norm. The cost is piecewise smooth (the windows' QPs change active sets about 1e-5 of a
    bound range apart): the former step, 1e-4, gave 11 % there, with a component of the wrong
    sign further on, and SLSQP stopped on a failed line search."""
    spec = load_problem(THESIS)
    setup = CoDesignSetup(spec.problem, spec.transcription, spec.solver_options)
    first, _ = passive_stage(setup, 0.0, None)
    loop = ClosedLoopMPC(setup, 0.05, 1000.0, "qpoases")
    bounds = [spec.problem.variables[n] for n in setup.plant]
    lo, hi = np.array([v.lb for v in bounds]), np.array([v.ub for v in bounds])
    x = np.array([first.design[n] for n in setup.plant])

    def cost(x):
        return [loop.run(dict(zip(setup.plant, map(float, x))))[1]]

    step = resolve("nested_mpc", {})["fd_step"]
    g, g_fine = (forward_differences(cost, x, lo, hi, h)[0] * (hi - lo) for h in (step, step / 10))
    assert np.abs(g - g_fine).max() < 1e-3 * np.linalg.norm(g_fine), (g, g_fine)
