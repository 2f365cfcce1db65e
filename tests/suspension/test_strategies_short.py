"""Every registered strategy on short.yaml, and the orderings that co-design theory predicts."""

from __future__ import annotations

import pytest
from suspension_helpers import HORIZONS, mpc_costs

from codesign_ocp.report import compare
from codesign_ocp.strategies import COMPARED, STRATEGIES

REL = 1e-6  # round-off allowance of an ordering


def J(outcomes: dict[str, compare.Outcome], label: str) -> float:
    oc = outcomes[label]
    assert oc.result is not None, f"{label} raised: {oc.error}"
    return oc.result.objective


def test_every_registered_strategy_runs_and_succeeds(short_outcomes):
    """Every strategy converges, but nested_mpc here stops at its outer iteration cap (one
    iteration, FAST_OPTIONS), and says so: reaching the cap is not success."""
    assert {oc.run.strategy for oc in short_outcomes.values()} == set(COMPARED)
    assert set(STRATEGIES) - set(COMPARED) == {"continuation"}
    for label, oc in short_outcomes.items():
        assert oc.result is not None, f"{label} raised: {oc.error}"
        assert oc.result.solution.max_violation < 1e-6, label
        if oc.run.strategy == "nested_mpc":
            assert not oc.result.success, label
            assert oc.result.status == "outer: Iteration limit reached (1 iterations)", label
        else:
            assert oc.result.success, f"{label}: {oc.result.status}"


def test_partial_strategies_improve_on_each_other(short_outcomes):
    """J_simultaneous ≤ J_iterative ≤ J_sequential ≤ J_passive, each strictly on this problem."""
    Jp, Js, Ji, Jsim = (
        J(short_outcomes, s) for s in ("passive", "sequential", "iterative", "simultaneous")
    )
    assert Jsim <= Ji * (1 + REL) and Ji < Js < Jp


def test_sequential_keeps_the_passive_plant(short_outcomes):
    p = short_outcomes["passive"].result.design
    s = short_outcomes["sequential"].result.design
    assert s == pytest.approx(p, rel=1e-9)


@pytest.mark.parametrize("nested", ["nested", "nested_qp"])
def test_nested_reaches_the_simultaneous_optimum(short_outcomes, nested):
    """An exactly solved nested problem has the simultaneous optimum (SPEC §1)."""
    Jn, Jsim = J(short_outcomes, nested), J(short_outcomes, "simultaneous")
    assert Jsim <= Jn * (1 + REL)
    assert Jn == pytest.approx(Jsim, rel=5e-3)


def test_simultaneous_is_best(short_outcomes):
    Jsim = J(short_outcomes, "simultaneous")
    for label in short_outcomes:
        assert Jsim <= J(short_outcomes, label) * (1 + REL), label


def test_mpc_improves_with_its_horizon(short_outcomes):
    """J_MPC falls as the horizon grows and stays above the whole-run optimum (here after one
    outer iteration from the passive plant, see suspension_helpers.FAST_OPTIONS)."""
    hs, costs = zip(*mpc_costs(short_outcomes))
    assert hs == HORIZONS
    assert all(b <= a * (1 + REL) for a, b in zip(costs, costs[1:])), costs
    assert min(costs) >= J(short_outcomes, "simultaneous") * (1 - REL)


def test_compare_orderings_agree(short_outcomes):
    """compare.orderings reports every check above as holding."""
    problem = next(iter(short_outcomes.values())).result.solution.nlp.problem
    pub = {"source": "", "objective": {}, "design": {}, "derived": {}}
    entries = [compare.entry(oc, problem, pub) for oc in short_outcomes.values()]
    checks = compare.orderings(entries)
    assert checks and all(c["holds"] for c in checks), [c for c in checks if not c["holds"]]


def test_compare_shares_one_setup_and_one_passive_solve(short_outcomes):
    """Inside `compare` the passive solve is done once; later strategies reuse it, and a strategy
    run on its own (fresh NLP, fresh IPOPT) gives the same cost as in the shared run."""
    from suspension_helpers import SHORT

    from codesign_ocp.io import load_problem
    from codesign_ocp.strategies import run_strategy

    first = short_outcomes["passive"].result.stages[0]
    assert not first.get("reused")
    seq = short_outcomes["sequential"].result.stages[0]
    assert seq["reused"] and seq["time_solve_s"] == 0.0
    assert seq["objective"] == first["objective"]
    spec = load_problem(SHORT)
    alone = run_strategy("sequential", spec.problem, spec.transcription, spec.solver_options)
    assert not alone.stages[0].get("reused")
    assert alone.objective == pytest.approx(J(short_outcomes, "sequential"), rel=1e-7)


def test_compare_in_worker_processes_gives_the_same_results(short_outcomes):
    """`--jobs 2`: strategies run in forked workers; the Solutions rebuilt in this process from
    what the workers send back are those of the serial run."""
    from suspension_helpers import SHORT

    from codesign_ocp.io import load_problem

    spec = load_problem(SHORT)
    runs = [compare.Run(s) for s in ("passive", "sequential", "simultaneous")]
    seen = []
    par = compare.run_all(spec, runs, jobs=2, on_done=lambda oc: seen.append(oc.run.label))
    assert [oc.run.label for oc in par] == [r.label for r in runs]  # in run order
    assert sorted(seen) == sorted(r.label for r in runs)
    for oc in par:
        ref = short_outcomes[oc.run.label].result
        assert oc.result is not None and oc.result.success, oc.error
        assert oc.result.objective == pytest.approx(ref.objective, rel=1e-9)
        assert oc.result.design == pytest.approx(ref.design, rel=1e-7)
        assert oc.result.solution.max_violation < 1e-6
        assert [s["stage"] for s in oc.result.stages] == [s["stage"] for s in ref.stages]
