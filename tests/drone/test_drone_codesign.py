"""Drone co-design runs: the shooting gradient (fast); the short co-design, the sequential
design and the long validation flight (slow, `pytest -m slow`)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from codesign_ocp import compiled
from codesign_ocp.cli import main
from codesign_ocp.models.drone.flights import GROUND_LONG, flight
from codesign_ocp.models.drone.problem import DroneProblemConfig
from codesign_ocp.models.drone.shooting import (
    ShootingObjective,
    sequential_design,
    single_shooting,
)
from codesign_ocp.models.drone.simulation import simulate

ROOT = Path(__file__).resolve().parents[2]
SHORT = ROOT / "problems" / "tethered_drone" / "ground_short.yaml"
LEG = flight("leg", (0, 20), [(10, 0, 20), (25, 10, 35)])


def test_shooting_gradient_matches_finite_differences():
    obj = ShootingObjective(DroneProblemConfig(flight=LEG, N=50))
    d0 = DroneProblemConfig().design.vector
    J0, g = obj(d0)
    scale = np.abs(g).max()
    for i, h in ((0, 1e-4), (3, 1e-2), (5, 1e-4)):
        e = np.zeros(6)
        e[i] = h
        fd = (obj(d0 + e)[0] - obj(d0 - e)[0]) / (2 * h)
        assert abs(g[i] - fd) < 1e-2 * scale  # CVODES rtol 1e-6 limits the differences


def test_shooting_constraint_gradient_matches_finite_differences():
    obj = ShootingObjective(
        DroneProblemConfig(flight=LEG, N=50),
        sample_dt=2.0,
        rtol=1e-10,
        atol=1e-10,
        max_num_steps=200000,
    )
    d0 = DroneProblemConfig().design.vector
    _, _, c, dc = obj.evaluate(d0)
    # 10 samples of the margins of: 2 tensions, xs <= xsmax, xs >= 0, lt <= L_tot, clearance
    assert c.shape == (60,)
    m = c.reshape(10, 6)
    assert np.all(m[:, :5] > 0)  # the initial design keeps these limits on the first leg
    h = 1e-3
    e = np.zeros(6)
    e[3] = h  # KPROP: the reel speed, hence lt and xs
    fd = (obj.evaluate(d0 + e)[2] - obj.evaluate(d0 - e)[2]) / (2 * h)
    assert np.abs(fd).max() > 1e-2
    assert np.allclose(dc[:, 3], fd, atol=1e-3 * np.abs(fd).max())


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc")
def test_the_compiled_search_objective_agrees_with_the_virtual_machine(monkeypatch):
    """The search's simulations compiled by gcc (the default where a compiler works) give the
    virtual machine's cost, margins and gradients; compiled once per process."""
    monkeypatch.setenv(compiled.ENV, "1")
    cfg = DroneProblemConfig(flight=LEG, N=50, search_segments=3)  # 3: less code to compile
    fast, slow = ShootingObjective(cfg), ShootingObjective(cfg, jit=False)
    assert fast.simulator == "compiled" and slow.simulator.startswith("virtual machine")
    d = DroneProblemConfig().design.vector * np.array([1.2, 0.9, 1.1, 1.3, 1.0, 1.0])
    for a, b in zip(fast.evaluate(d), slow.evaluate(d)):
        assert np.allclose(a, b, rtol=1e-10, atol=1e-12)
    same = ShootingObjective(cfg).fun.find_function("shoot")
    assert hash(same) == hash(fast.fun.find_function("shoot"))  # not compiled again


def test_shooting_marks_a_failed_simulation(capsys):
    """A failed simulation is counted with one line saying why, and prints nothing (CasADi
    printed ~10 lines of SUNDIALS' warning and the call's inputs for each)."""
    obj = ShootingObjective(DroneProblemConfig(flight=LEG, N=50), max_num_steps=5)
    J, g = obj(DroneProblemConfig().design.vector)
    assert J == obj.failure_cost and not g.any() and obj.failures == 1
    assert capsys.readouterr().err == ""
    (why,) = obj.failure_messages
    assert why.startswith("IDA_TOO_MUCH_WORK") or why.startswith("CV_TOO_MUCH_WORK"), why


def test_sequential_and_codesign_by_shooting_on_the_first_leg():
    cfg = DroneProblemConfig(flight=LEG, N=50, sharpness=1000.0, stops=True)
    j0 = ShootingObjective(cfg)(cfg.design.vector)[0]
    seq = sequential_design(cfg)
    co = single_shooting(cfg)
    assert co.success and seq.stages[1]["success"]
    # with the initial gains no plant keeps the tether 1 m off the ground near the base on this
    # leg (0.6 m short at the plant phase's end): that phase says so instead of succeeding
    assert not seq.stages[0]["success"] and not seq.success
    # (it trades cost for clearance: above j0); the gains then move, and the co-design is at
    # least as good as the sequential design, both better than the initial design
    assert seq.design["KINT"] != cfg.design.KINT
    assert co.objective <= seq.objective + 1e-6 < j0


def test_a_stop_request_ends_the_search_with_the_best_design_evaluated():
    """Ctrl-C or a time limit during the design search (minutes of simulations, no IPOPT
    iteration to stop at): it ends before the next simulation, with the best design so far."""
    from codesign_ocp.stopping import STOP, time_limit

    cfg = DroneProblemConfig(flight=LEG, N=50)
    obj = ShootingObjective(cfg)
    evaluate = obj.evaluate

    def stop_after_three(d):
        out = evaluate(d)
        if obj.evaluations == 3:
            STOP.request("time limit (60 s) reached")
        return out

    obj.evaluate = stop_after_three
    with time_limit(None):
        res = single_shooting(cfg, objective=obj)
    assert obj.evaluations == 3 and not res.success
    assert res.stages[0]["status"].startswith("time limit (60 s) reached (stopped")
    within = [J for _, J, ok in obj.history if ok]  # within the limits, if any
    best = min(within or [J for _, J, _ in obj.history])
    assert res.objective == best and res.stages[0]["objective"] == best


@pytest.mark.slow
def test_short_codesign_converges_and_validates(tmp_path):
    """What ground_short.yaml (the 20 s leg alone, a test of minutes) promises: its co-design
    reaches Solve_Succeeded, the validation model (51 dynamic segments, exact law) flies it
    within 5 % of the NLP's cost, holds every limit of the leg but the ground clearance, and
    keeps the tether off the ground.

    The ground clearance (1 m) is not promised on this leg, measured (docs/results/
    tethered_drone.md, "ground_short.yaml's ground clearance"): the leg's optimum (KINT at 0,
    KPROP at 50, a proportional-only winch) keeps the NLP's chain at rest exactly at limit +
    clearance_margin (1.5 m) over the leg's last seconds, where the validation model's dynamic
    tether swings at 1-1.5 Hz and its lowest point dips to 0.93 m (0.69 m between the 0.1 s
    outputs); the chain at rest cannot show these waves. A larger margin does not help: 1.0 m
    validated at 0.88 m (J +29 %), and at 1.5 m the search finds no feasible design. ground.yaml's
    60 s co-design (KINT 50) holds the clearance on both flights (the test below)."""
    out = tmp_path / "run"
    code = main(["solve", str(SHORT), "--strategy", "continuation", "--out", str(out), "--quiet"])
    assert code == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "Solve_Succeeded"
    v = s["validation"]["codesign"]
    assert v["segments"] == 51 and v["law"] == "exact" and v["completed"]
    assert abs(v["relative_difference"]) < 0.05
    held = {name: lim["ok"] for name, lim in v["limits"].items() if name != "ground_clearance"}
    assert held and all(held.values()), v["limits"]
    assert v["limits"]["ground_clearance"]["min"] > 0.0  # the tether never lies on the ground


@pytest.mark.slow
def test_sixty_second_codesign_converges_and_holds_both_flights(tmp_path):
    """Issues 5 and 10: `codesign solve ground.yaml` (the 60 s flight, the 51-segment chain at
    rest in the NLP) reaches Solve_Succeeded; the design re-simulated with 51 dynamic segments
    and the exact law is within 5 % of the NLP's cost, better than the initial design, and
    within every limit (ground clearance included) on the co-design and the 200 s flight."""
    from codesign_ocp.io.loader import load_problem
    from codesign_ocp.models.drone.component import parse_options
    from codesign_ocp.models.drone.validation import validate

    ground = ROOT / "problems" / "tethered_drone" / "ground.yaml"
    spec = load_problem(ground)
    _, cfg, _ = parse_options(spec.config["model"]["options"])
    assert cfg.tether_model == "quasi_static" and cfg.segments >= 10 and cfg.N == 300
    out = tmp_path / "run"
    assert main(["solve", str(ground), "--out", str(out), "--quiet"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "Solve_Succeeded"
    v = s["validation"]["codesign"]
    assert v["segments"] == 51 and v["law"] == "exact"
    assert abs(v["relative_difference"]) < 0.05
    assert v["cost"] < 0.8 * validate(cfg.design.vector, cfg)["cost"]
    assert v["within_limits"] and s["validation"]["long"]["within_limits"]


@pytest.mark.slow
def test_validation_flight_completes():
    cfg = DroneProblemConfig()
    res = simulate(cfg.validation_loop(51), cfg.design.vector, GROUND_LONG)
    assert np.isfinite(res.cost)


@pytest.mark.slow
def test_sixty_second_fixed_design_nlp_converges_with_spral():
    """The 60 s NLP (N = 300) at the initial design, from the CVODES start: MUMPS called its
    KKT matrix singular at iteration 0 (Restoration_Failed); ground.yaml's SPRAL solves it.
    Without the clearance limit: the initial design's tether lies on the ground."""
    from codesign_ocp.io.loader import load_problem
    from codesign_ocp.simulation import simulate
    from codesign_ocp.strategies.base import CoDesignSetup
    from codesign_ocp.strategies.continuation import collocation_simulation_guess

    spec = load_problem(
        ROOT / "problems" / "tethered_drone" / "ground.yaml",
        ["model.options.tether.clearance_radius=1000"],
    )
    assert spec.solver_options["linear_solver"] == "spral"
    setup = CoDesignSetup(spec.problem, spec.transcription, spec.solver_options)
    k = {"sharpness": 1000.0}
    w0 = collocation_simulation_guess(setup, k)
    fixed = {v.name: v.init for v in setup.nlp.designs}
    sol = setup.solver.solve(guess=w0, fixed=fixed, parameters=k)
    assert sol.status == "Solve_Succeeded"
    assert sol.iterations <= 15
    sim = simulate(spec.problem, spec.problem.scenarios[0], parameters=k, rtol=1e-8, atol=1e-9)
    assert sol.objective == pytest.approx(sim.objective, rel=5e-3)


@pytest.mark.slow
def test_above_ground_search_over_both_flights_holds_both():
    """Issue 10: above_ground.yaml's design searched over the co-design flight alone
    (``nlp.flights: [codesign]``) runs the tether onto the ground on the 200 s flight;
    searched over both flights as scenarios sharing the design (the shipped ``nlp.flights:
    [codesign, long]``), it holds every limit on both, re-simulated with 51 dynamic segments
    and the exact law, and beats the initial design on the co-design flight."""
    from codesign_ocp.io.loader import load_problem
    from codesign_ocp.models.drone.component import parse_options
    from codesign_ocp.models.drone.validation import validate, validate_flights

    above = ROOT / "problems" / "tethered_drone" / "above_ground.yaml"
    configs = []
    for sets in (["model.options.nlp.flights=[codesign]"], []):
        _, cfg, _ = parse_options(load_problem(above, sets).config["model"]["options"])
        configs.append(cfg)
    one, both = (validate_flights(single_shooting(c).design, c) for c in configs)
    assert one["codesign"]["within_limits"] and not one["long"]["within_limits"]
    assert not one["long"]["limits"]["ground_clearance"]["ok"]
    assert both["codesign"]["within_limits"], both["codesign"]["limits"]
    assert both["long"]["within_limits"], both["long"]["limits"]
    initial = validate(configs[1].design.vector, configs[1])
    assert both["codesign"]["cost"] < initial["cost"]


@pytest.mark.slow
def test_above_ground_codesign_converges_and_holds_both_flights(tmp_path):
    """Issue 10: `codesign solve above_ground.yaml` as shipped (both flights as scenarios
    sharing the design, MUMPS) reaches Solve_Succeeded; its design re-simulated with 51
    dynamic segments and the exact law is within every limit (ground clearance included) on
    the 60 s and the 200 s flight, each within 5 % of its NLP scenario's cost, and better
    than the initial design on both."""
    from codesign_ocp.io.loader import load_problem
    from codesign_ocp.models.drone.component import parse_options
    from codesign_ocp.models.drone.validation import validate_flights

    above = ROOT / "problems" / "tethered_drone" / "above_ground.yaml"
    spec = load_problem(above)
    _, cfg, _ = parse_options(spec.config["model"]["options"])
    assert [f.name for f, _, _ in cfg.nlp_flight_grid()] == ["codesign", "long"]
    out = tmp_path / "run"
    assert main(["solve", str(above), "--out", str(out), "--quiet"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "Solve_Succeeded"
    initial = validate_flights(cfg.design.vector, cfg)
    for name in ("codesign", "long"):
        v = s["validation"][name]
        assert v["segments"] == 51 and v["law"] == "exact"
        assert v["within_limits"], (name, v["limits"])
        assert abs(v["relative_difference"]) < 0.05
        assert v["cost"] < initial[name]["cost"]
