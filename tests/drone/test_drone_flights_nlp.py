"""Co-design over several flights (issue 10): each flight a scenario of the NLP sharing one
design, its cost the mean over its own flight, weighted; the search's objective over the same
flights; the validation records marked with their NLP scenario (fast: short legs, coarse grids).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from codesign_ocp.cli import main
from codesign_ocp.models.drone.config import DroneProblemConfig
from codesign_ocp.models.drone.flights import flight
from codesign_ocp.models.drone.problem import build_problem
from codesign_ocp.models.drone.shooting import (
    FlightsObjective,
    ShootingObjective,
    search_objective,
)
from codesign_ocp.models.drone.simulation import simulate as drone_simulate
from codesign_ocp.nlp import TranscribedNLP
from codesign_ocp.simulation import simulate

ROOT = Path(__file__).resolve().parents[2]
SHORT = ROOT / "problems" / "tethered_drone" / "ground_short.yaml"
LEG = flight("codesign", (0, 10), [(10, 0, 20), (20, 5, 30)])
# the second flight starts elsewhere: its own rest state, its own boundary constraint
LONG_LEG = flight("long", (0, 10, 20), [(12, 0, 22), (25, -5, 35), (15, 0, 25)])


def two_flights(weight_long: float = 0.5, **kw) -> DroneProblemConfig:
    return DroneProblemConfig(flight=LEG, long_flight=LONG_LEG, N=20,
                              nlp_flights={"codesign": 1.0, "long": weight_long}, **kw)  # fmt: skip


def test_each_flight_is_a_scenario_sharing_the_design_at_the_same_step():
    cfg = two_flights()
    pb = build_problem(cfg)
    assert [(s.name, s.N, s.weight) for s in pb.scenarios] == [
        ("codesign", 20, 1.0),
        ("long", 40, 0.5),  # 20 s at the co-design flight's step 0.5 s
    ]
    nlp = TranscribedNLP(pb, "radau", 3)
    one = TranscribedNLP(build_problem(DroneProblemConfig(flight=LEG, N=20)), "radau", 3)
    assert nlp.nw == one.nw == 6  # one design, not one per flight
    # the second scenario adds its grid's variables only (twice the intervals of the first)
    assert nlp.w.numel() - one.w.numel() == pytest.approx(2 * (one.w.numel() - 6), abs=50)
    rest = {nlp.constraints.name(i) for i in range(nlp.g.numel())}
    assert {n for n in rest if "rest_at_start" in n} == {
        "boundary constraint rest_at_start in scenario codesign",
        "boundary constraint rest_at_start_long in scenario long",
    }
    terms = [(c.name, c.scenarios) for c in pb.costs]
    assert ("tracking", ("codesign",)) in terms and ("tracking_long", ("long",)) in terms


def test_each_scenarios_cost_is_the_mean_over_its_own_flight():
    """The Problem simulated by the generic simulator on each scenario against the drone's
    own simulation of the NLP's closed loop over that flight from its rest state."""
    cfg = two_flights(sharpness=1000.0)
    pb = build_problem(cfg)
    d0 = cfg.initial_design_vector()
    for fl in (LEG, LONG_LEG):
        x0, z0 = cfg.nlp_loop(1000.0).rest_state(d0, fl.start())
        loop = cfg.nlp_loop(1000.0)
        start = dict(zip(loop.state_names, x0))
        sim = simulate(pb, fl.name, rtol=1e-7, atol=1e-8, parameters={"sharpness": 1000.0},
                       x0=start)  # fmt: skip
        own = drone_simulate(loop, d0, fl, fl.grid(0.1), rtol=1e-7, atol=1e-8)
        assert sim.objective == pytest.approx(own.cost, rel=1e-4)


def test_the_search_objective_sums_the_weighted_means_and_stacks_every_flights_limits():
    cfg = two_flights(weight_long=0.5)
    obj = search_objective(cfg)
    assert isinstance(obj, FlightsObjective)
    assert isinstance(search_objective(DroneProblemConfig(flight=LEG, N=20)), ShootingObjective)
    d0 = cfg.initial_design_vector()
    J, g, c, dc = obj.evaluate(d0)
    parts = [ShootingObjective(cfg, flight=fl).evaluate(d0) for fl in (LEG, LONG_LEG)]
    assert J == pytest.approx(parts[0][0] + 0.5 * parts[1][0], rel=1e-9)
    assert np.allclose(g, parts[0][1] + 0.5 * parts[1][1], rtol=1e-8)
    assert np.array_equal(c, np.concatenate([parts[0][2], parts[1][2]]))
    assert dc.shape == (c.size, 6) and c.size == parts[0][2].size + parts[1][2].size
    # a design that fails on one flight fails the search's evaluation
    bad = FlightsObjective(cfg)
    bad.parts[1] = ShootingObjective(cfg, flight=LONG_LEG, max_num_steps=5)
    assert bad(d0)[0] == bad.failure_cost and bad.failures == 1


def test_validation_records_name_the_nlp_scenario_they_are_compared_with():
    from codesign_ocp.models.drone import validation

    cfg = two_flights(weight_long=0.0)
    seen = []
    orig = validation.validate_flights
    try:  # the records' marks only: no simulation
        validation.validate_flights = lambda d, c, s=None: (
            seen.append(c) or {k: {"cost": 1.0, "result": None} for k in c.flights()}
        )
        rec = validation.validation_record(cfg, dict(zip(cfg.design_names(), cfg.design.vector)))
    finally:
        validation.validate_flights = orig
    assert rec["codesign"]["nlp_scenario"] == "codesign" and rec["long"]["nlp_scenario"] == "long"
    one = DroneProblemConfig(flight=LEG, long_flight=LONG_LEG, N=20)
    validation.validate_flights = lambda d, c, s=None: {
        k: {"cost": 1.0, "result": None} for k in c.flights()
    }
    try:
        rec = validation.validation_record(one, {})
    finally:
        validation.validate_flights = orig
    assert rec["codesign"]["nlp_scenario"] == "codesign" and "nlp_scenario" not in rec["long"]


@pytest.mark.parametrize(
    "value, key",
    [
        ("[long]", "nlp.flights: the co-design flight"),
        ("[codesign, short]", "nlp.flights.short: no such flight"),
        ("{codesign: 1, long: -1}", "nlp.flights.long: a weight >= 0"),
        ("{codesign: 1, long: yes}", "nlp.flights.long: a weight >= 0"),
        ("3", "nlp.flights: a list of flight names or a mapping"),
    ],
)
def test_bad_flights_are_exit_two_naming_the_key(value, key, capsys):
    assert main(["check", str(SHORT), "--set", f"model.options.nlp.flights={value}"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and key in err and "ground_short.yaml:" in err


def test_long_N_sets_the_long_flights_grid_and_is_checked(capsys):
    """nlp.long_N: the long flight's own grid (the NLP holds its limits on a coarser mesh)."""
    pb = build_problem(two_flights(long_N=13))
    assert [(s.name, s.N) for s in pb.scenarios] == [("codesign", 20), ("long", 13)]
    with pytest.raises(ValueError, match="long_N: a positive integer is needed, got 0"):
        two_flights(long_N=0)
    code = main(["check", str(SHORT), "--set", "model.options.nlp.flights=[codesign, long]",
                 "--set", "model.options.nlp.long_N=2.5"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "model.options.nlp.long_N" in err and "2.5" in err


def test_a_searched_design_that_does_not_fly_a_flight_is_one_clear_failure(monkeypatch):
    """The continuation's search hook: when the searched design's trajectory on a flight of
    the NLP stops (the tether unwound on the long flight, say), the NLP has no start there;
    RunFailed (one line, exit 1) names the design, the flight and why, not a traceback."""
    from codesign_ocp.errors import RunFailed
    from codesign_ocp.models.drone import shooting

    cfg = two_flights()
    found = shooting.StagedResult(
        dict(zip(cfg.design_names(), cfg.initial_design_vector())), 1.0, False,
        [{"stage": "single shooting", "status": "Positive directional derivative."}],
    )  # fmt: skip
    real = shooting.closed_loop_trajectory

    def fails_long(cfg_, d, k, flight=None):
        if flight is not None and flight.name == "long":
            raise RuntimeError("tether unwound past L_tot = 100 m at t = 17.6 s")
        return real(cfg_, d, k, flight=flight)

    monkeypatch.setattr(shooting, "closed_loop_trajectory", fails_long)
    with pytest.raises(RunFailed) as e:
        shooting.shooting_search(cfg, {}, found=found)
    msg = str(e.value)
    assert "\n" not in msg and "does not fly the long flight" in msg
    assert "tether unwound past L_tot = 100 m at t = 17.6 s" in msg and "xsmax = 0.5" in msg
