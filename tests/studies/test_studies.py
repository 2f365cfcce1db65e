"""Sweeps, multistarts and Pareto fronts on a LocalCluster of 2 workers, against closed forms."""

from __future__ import annotations

import csv
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from studies_helpers import ACTUATOR, two_wells

from codesign_ocp.errors import InputError
from codesign_ocp.studies import multistart, pareto, sweep
from codesign_ocp.studies.points import combine, parse_vary, split_top_level


def read_csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


# ---- points --------------------------------------------------------------------------------
def test_values_split_at_top_level_commas_and_ranges_expand() -> None:
    assert split_top_level("1, [0.1, 10], {a: 1, b: 2}") == ["1", "[0.1, 10]", "{a: 1, b: 2}"]
    v = parse_vary("parameters.c=linspace(1, 2, 3),5,1e-3")
    assert v.values == (1.0, 1.5, 2.0, 5, 1e-3)
    assert parse_vary("k=geomspace(1, 100, 3)").values == pytest.approx((1.0, 10.0, 100.0))
    assert parse_vary("k=[1, 2],[3, 4]").values == ([1, 2], [3, 4])


def test_grid_runs_the_last_key_fastest_and_zip_pairs() -> None:
    a, b = parse_vary("a=1,2"), parse_vary("b=x,y,z")
    grid = combine([a, b])
    assert [(p["a"][1], p["b"][1]) for p in grid][:4] == [(1, "x"), (1, "y"), (1, "z"), (2, "x")]
    assert len(grid) == 6
    z = combine([parse_vary("a=1,2"), parse_vary("b=3,4")], zipped=True)
    assert [(p["a"][1], p["b"][1]) for p in z] == [(1, 3), (2, 4)]
    with pytest.raises(InputError, match="--zip needs lists of one length"):
        combine([a, b], zipped=True)


def test_warm_chains_restart_every_chain_length() -> None:
    pts = sweep.sweep_points(["parameters.c=1,2,3,4,5"], warm=True, chain=2)
    assert [p.after for p in pts] == [None, 0, None, 2, None]
    assert all(p.after is None for p in sweep.sweep_points(["parameters.c=1,2,3"]))


# ---- sweep -----------------------------------------------------------------------------------
def run_sweep(engine, out: Path, varies: list[str], **kw):
    study, folder = sweep.plan(ACTUATOR, varies, out=str(out), **kw)
    return sweep.execute(study, folder, engine)


def test_sweep_of_a_parameter_follows_the_closed_form(engine, tmp_path: Path) -> None:
    """J*(c) = 2 sqrt(12 c), b* = (12/c)^(1/4); c is an NLP parameter, so each worker builds
    the NLP once and reuses it for its other points."""
    cs = [1.0, 2.0, 3.0, 4.0, 6.0]
    out = run_sweep(engine, tmp_path / "s", ["parameters.c=" + ",".join(map(str, cs))])
    rows = out.ordered()
    assert [r["parameters.c"] for r in rows] == cs
    for r in rows:
        c = r["parameters.c"]
        assert r["success"], r
        assert r["objective"] == pytest.approx(2 * math.sqrt(12 * c), rel=1e-4)
        assert r["design.b"] == pytest.approx((12 / c) ** 0.25, rel=1e-4)
        assert r["term.move.actuator"] == pytest.approx(r["objective"] / 2, rel=1e-3)
    workers = {r["worker"] for r in rows}
    assert sum(r["nlp_builds"] for r in rows) <= len(workers) <= 2
    assert sum(r["nlp_reused"] for r in rows) >= len(rows) - len(workers)
    table = read_csv(tmp_path / "s" / "sweep.csv")
    assert [float(t["parameters.c"]) for t in table] == cs
    assert {t["workers"] for t in table} == {"2"} and {t["scheduler"] for t in table} == {"local"}
    data = json.loads((tmp_path / "s" / "sweep.json").read_text())
    assert data["engine"]["workers"] == 2 and data["engine"]["scheduler"] == "local"
    assert (data["done"], data["solved"], data["interrupted"]) == (5, 5, False)
    s = json.loads((tmp_path / "s" / "points" / "0002" / "summary.json").read_text())
    assert s["study"]["engine"]["workers"] == 2 and s["study"]["values"] == {"parameters.c": 3.0}
    assert s["objective"] == pytest.approx(rows[2]["objective"])
    assert {p.name for p in (tmp_path / "s" / "plots").iterdir()} >= {
        "objective.png",
        "design_b.png",
    }


def test_rerun_skips_finished_points_and_solves_missing_ones(engine, tmp_path: Path) -> None:
    varies = ["parameters.c=1,2,3"]
    first = run_sweep(engine, tmp_path / "s", varies)
    assert (first.solved, first.skipped) == (3, 0)
    again = run_sweep(engine, tmp_path / "s", varies)
    assert (again.solved, again.skipped) == (0, 3)
    assert again.ordered() == first.ordered()
    shutil.rmtree(tmp_path / "s" / "points" / "0001")
    third = run_sweep(engine, tmp_path / "s", varies)
    assert (third.solved, third.skipped) == (1, 2)
    assert third.rows[1]["objective"] == pytest.approx(first.rows[1]["objective"], rel=1e-9)
    # another value at an index: that point is solved again, the others are kept
    fourth = run_sweep(engine, tmp_path / "s", ["parameters.c=1,2,5"])
    assert (fourth.solved, fourth.skipped) == (1, 2)


def test_a_point_that_does_not_converge_is_a_row(engine, tmp_path: Path) -> None:
    out = run_sweep(engine, tmp_path / "s", ["solver.ipopt.max_iter=2,3000"])
    rows = out.ordered()
    assert rows[0]["status"] == "Maximum_Iterations_Exceeded" and not rows[0]["success"]
    assert rows[1]["success"]
    assert out.failed == 1
    assert (tmp_path / "s" / "points" / "0000" / "summary.json").is_file()


def test_the_file_s_time_limit_bounds_each_point(engine, tmp_path: Path) -> None:
    """solver.time_limit_s holds for every point as for one solve (it was ignored: a point
    that does not converge ran to IPOPT's max_iter); the point reached is the row."""
    endless = [f"solver.ipopt.{o}" for o in ("tol=1e-30", "acceptable_tol=1e-30")]
    endless += [f"solver.ipopt.{o}" for o in ("acceptable_iter=1000000", "tiny_step_tol=0")]
    # 5 s: the set-up and a first iterate fit on a loaded machine (1 s did not, at load 5)
    endless += ["solver.ipopt.max_iter=10000000", "solver.time_limit_s=5"]
    out = run_sweep(engine, tmp_path / "s", ["parameters.c=1,3"], sets=endless)
    for r in out.ordered():
        assert r["status"] == "time limit (5 s) reached" and not r["success"]
        assert r["iterations"] > 0
    assert out.failed == 2


def test_grid_of_two_keys_and_structural_changes(engine, tmp_path: Path) -> None:
    """N changes the NLP's structure (one build per N and worker), c does not."""
    out = run_sweep(engine, tmp_path / "s", ["scenarios.0.N=20,40", "parameters.c=2,3"])
    rows = out.ordered()
    assert [(r["scenarios.0.N"], r["parameters.c"]) for r in rows] == [
        (20, 2),
        (20, 3),
        (40, 2),
        (40, 3),
    ]
    for r in rows:
        assert r["objective"] == pytest.approx(2 * math.sqrt(12 * r["parameters.c"]), rel=2e-3)
    assert sum(r["nlp_builds"] for r in rows) >= 2


def test_warm_started_chain_gives_the_cold_answers(engine, tmp_path: Path) -> None:
    cold = run_sweep(engine, tmp_path / "cold", ["parameters.c=1,2,3,4"])
    warm = run_sweep(engine, tmp_path / "warm", ["parameters.c=1,2,3,4"], warm=True, chain=2)
    assert [r["warm_start_from"] for r in warm.ordered()] == [None, 0, None, 2]
    for a, b in zip(cold.ordered(), warm.ordered()):
        assert b["objective"] == pytest.approx(a["objective"], rel=1e-7)


# ---- multistart ------------------------------------------------------------------------------
def test_multistart_finds_both_wells_and_says_the_file_start_is_not_the_best(
    engine, tmp_path: Path
) -> None:
    path = two_wells(tmp_path)
    study, folder = multistart.plan(path, 8, seed=1, out=str(tmp_path / "m"))
    out = multistart.execute(study, folder, engine)
    assert len(out.rows) == 9 and out.failed == 0
    starts = [r["start.a"] for r in out.ordered()]
    assert starts[0] == 0.5 and all(-2 <= a <= 2 for a in starts)
    roots = np.roots([4, 0, -4, 0.2]).real
    wells = sorted(roots[np.abs(roots) > 0.5])  # the two minima (the third root is the maximum)
    data = json.loads((tmp_path / "m" / "multistart.json").read_text())
    optima = data["optima"]
    assert len(optima) == 2
    assert [o["design"]["a"] for o in optima] == pytest.approx(wells, abs=1e-5)
    assert optima[0]["objective"] == pytest.approx((wells[0] ** 2 - 1) ** 2 + 0.2 * wells[0])
    assert sum(o["count"] for o in optima) == 9
    assert data["file_start_optimum"] == 2  # from a = 0.5 the solve ends in the worse well
    lines = multistart.describe_optima(tmp_path / "m")
    assert "2 distinct local optima" in lines[0]


def test_starts_satisfy_the_design_constraints_and_can_be_given_as_keys(
    engine, tmp_path: Path
) -> None:
    """With a design constraint a >= 0.3 every sampled start satisfies it; starts given as
    `--set design.a.init=...` (a model's own initial-design option works the same way) reach
    the right-hand well, as starts set after loading do."""
    path = two_wells(tmp_path)
    sets = ["constraints.design=[{name: right, expr: a, lb: 0.3}]"]
    study, folder = multistart.plan(
        path, 5, seed=2, sets=sets, out=str(tmp_path / "m"), start_key="design.{name}.init"
    )
    assert all(p.values["start.a"] >= 0.3 for p in study.points[1:])
    assert study.points[1].overrides[-1].startswith("design.a.init=")
    assert study.points[1].start is None
    out = multistart.execute(study, folder, engine)
    assert out.failed == 0
    optima = json.loads((tmp_path / "m" / "multistart.json").read_text())["optima"]
    assert len(optima) == 1 and optima[0]["count"] == 6
    assert optima[0]["design"]["a"] == pytest.approx(0.97, abs=0.01)


def test_multistart_needs_finite_design_bounds(tmp_path: Path) -> None:
    path = two_wells(tmp_path)
    with pytest.raises(InputError, match="no finite bounds"):
        multistart.plan(path, 4, sets=["design.a.lb=null"])


# ---- pareto --------------------------------------------------------------------------------
def test_pareto_front_of_energy_against_actuator_is_the_hyperbola(engine, tmp_path: Path) -> None:
    """energy = 12/b^2 and actuator = 3 b^2: the front is energy * actuator = 36 for
    b in [0.1, 10] (ends at the bounds)."""
    study, folder = pareto.plan(ACTUATOR, "energy,actuator", 7, out=str(tmp_path / "p"))
    out = pareto.execute(study, folder, engine)
    rows = out.ordered()
    assert len(rows) == 8 and out.failed == 0  # 7 of the front and the file's own weighting
    data = json.loads((tmp_path / "p" / "pareto.json").read_text())
    front = data["front"]
    assert len(front) == 7 and data["method"] == "epsilon" and data["convex"]
    own = data["file_point"]  # energy + actuator: J* = 12 at A = B = 6, on the front
    assert own["A"] == pytest.approx(6.0, rel=1e-3) and own["B"] == pytest.approx(6.0, rel=1e-3)
    assert own["dominated_by"] == []
    for f in front:
        assert f["A"] * f["B"] == pytest.approx(36.0, rel=2e-3)
    a = [f["A"] for f in front]
    b = [f["B"] for f in front]
    assert a == sorted(a) and b == sorted(b, reverse=True)
    assert front[0]["B"] == pytest.approx(300.0, rel=1e-4)  # b at its upper bound 10
    assert front[-1]["B"] == pytest.approx(0.03, rel=1e-4)  # b at its lower bound 0.1
    inner = [r for r in rows if 1 < r["index"] < 7]
    for r in inner:  # epsilon rows: the cap holds (to IPOPT's complementarity tolerance)
        assert r["front.B"] <= r["front.eps"] * (1 + 1e-4)
    assert all(r["warm_start_from"] is not None for r in inner)
    assert (tmp_path / "p" / "plots" / "front.png").is_file()


def test_pareto_weighted_sums_on_a_convex_front(engine, tmp_path: Path) -> None:
    study, folder = pareto.plan(
        ACTUATOR, "energy,actuator", 5, method="weighted", out=str(tmp_path / "p")
    )
    out = pareto.execute(study, folder, engine)
    assert out.failed == 0
    front = json.loads((tmp_path / "p" / "pareto.json").read_text())["front"]
    for f in front:
        assert f["A"] * f["B"] == pytest.approx(36.0, rel=2e-3)


def test_pareto_terms_must_exist(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="neither a scenario"):
        pareto.plan(ACTUATOR, "energy,comfort", 5)
    with pytest.raises(InputError, match="two different terms"):
        pareto.plan(ACTUATOR, "energy", 5)


def test_lower_hull_flags_a_point_above_it() -> None:
    assert pareto.lower_hull([(0, 1), (0.5, 0.5), (1, 0)]) == [True, True, True]
    assert pareto.lower_hull([(0, 1), (0.5, 0.6), (1, 0)]) == [True, False, True]
    assert pareto.lower_hull([(0, 1), (0.5, 0.2), (1, 0)]) == [True, True, True]


def test_the_in_process_baseline_gives_the_engine_s_answers(engine, tmp_path: Path) -> None:
    """benchmarks/studies.py compares the engine with the same points in one process: the
    same solves, so the same numbers."""
    from codesign_ocp.studies.engine import InProcessEngine

    varies = ["parameters.c=1,2,3"]
    dask = run_sweep(engine, tmp_path / "d", varies)
    local = run_sweep(InProcessEngine(), tmp_path / "l", varies)
    assert [r["objective"] for r in local.ordered()] == pytest.approx(
        [r["objective"] for r in dask.ordered()], rel=1e-12
    )
    assert {r["worker"] for r in local.ordered()} == {"local"}
    assert json.loads((tmp_path / "l" / "sweep.json").read_text())["engine"]["workers"] == 0


def test_a_validation_record_becomes_columns() -> None:
    from codesign_ocp.studies.worker import _scalars

    rec = {"codesign": {"objective": 2.5, "ok": True, "name": "x", "t": [1, 2]}}
    assert _scalars("validation", rec) == {
        "validation.codesign.objective": 2.5,
        "validation.codesign.ok": True,
    }


def _imported(name: str) -> bool:
    import sys

    return name in sys.modules


def _setting(key: str):
    import dask

    return dask.config.get(key)


def test_workers_import_the_study_s_model_as_they_start(tmp_path: Path) -> None:
    """The study's model component is imported by each worker as it starts (its first point
    would pay it: 50 ms for the suspension), the others not (0.8 s for all of them); an
    unknown name is left to the point that needs it. The embedded cluster's workers run with
    its quieter diagnostics."""
    from codesign_ocp.studies.engine import LOCAL_CONFIG, Engine

    study, _ = sweep.plan(
        str(Path(__file__).parents[2] / "problems/suspension/short.yaml"),
        ["parameters.u_max=1500"],
        out=str(tmp_path / "s"),
    )
    assert study.model == "suspension"
    with Engine.start(workers=1, models=[study.model, "no_such_model"]) as eng:
        got = eng.client.run(_imported, "codesign_ocp.models.suspension_problem")
        assert list(got.values()) == [True]
        got = eng.client.run(_imported, "codesign_ocp.models.tethered_drone")
        assert list(got.values()) == [False]
        for key, value in LOCAL_CONFIG.items():
            assert list(eng.client.run(_setting, key).values()) == [value], key
