"""Drone co-design Problem, YAML component and CLI input checks (fast)."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from codesign_ocp.cli import main
from codesign_ocp.models.drone.config import DroneProblemConfig, rest_state
from codesign_ocp.models.drone.problem import build_problem
from codesign_ocp.nlp import TranscribedNLP
from codesign_ocp.simulation import simulate

ROOT = Path(__file__).resolve().parents[2]
GROUND = ROOT / "problems" / "tethered_drone" / "ground.yaml"
SHORT = ROOT / "problems" / "tethered_drone" / "ground_short.yaml"


def test_rest_state_is_an_equilibrium_in_the_middle_of_zone_two():
    cfg = DroneProblemConfig()
    x0, z0 = rest_state(cfg, cfg.design.vector, cfg.sharpness)
    assert x0[12] == pytest.approx(0.25)  # (XI + XII) / 2
    pb = build_problem(cfg)
    args = [pb.syms("state"), pb.syms("algebraic"), pb.syms("design"), pb.parameter_syms(),
            pb.syms("data")]  # fmt: skip
    f = ca.Function("f", args, [pb.rhs(), pb.syms("algebraic")])
    assert [v.name for v in pb.algebraics] == ["H", "V0", "Lg"]
    xdot, _ = f(x0, z0, cfg.design.vector, [cfg.sharpness], [10, 0, 20, 0, 0, 0])
    assert np.abs(np.array(xdot)).max() < 1e-6
    res = ca.Function("g", args, [pb.residuals()])
    assert np.abs(np.array(res(x0, z0, cfg.design.vector, [cfg.sharpness],
                                [10, 0, 20, 0, 0, 0]))).max() < 1e-9  # fmt: skip


def test_nlp_model_cost_matches_the_dynamic_model():
    """Initial design, 60 s: the NLP's model (the 51-segment chain at rest, smoothed law)
    against the validation model (the 51-segment dynamic chain, exact law), each simulated by
    CVODES: the quasi-static tether and the smoothing change the cost by less than 0.5 %."""
    from codesign_ocp.models.drone.validation import validate

    cfg = DroneProblemConfig(stops=True)  # the validation model has its stops too
    pb = build_problem(cfg)
    sim = simulate(pb, "codesign", rtol=1e-7, atol=1e-8, parameters={"sharpness": 1000.0})
    dynamic = validate(cfg.design.vector, cfg)
    assert dynamic["completed"]
    assert sim.objective == pytest.approx(dynamic["cost"], rel=5e-3)


def test_nlp_sizes_and_names():
    pb = build_problem(DroneProblemConfig(N=20))
    nlp = TranscribedNLP(pb, "radau", 3)
    assert [v.name for v in nlp.designs] == ["xsmax", "r", "KINT", "KPROP", "XI", "XII"]
    assert {v.group for v in nlp.designs} == {"plant", "control"}
    # 12 drone states, 4 station states (the NLP's pulley has no inertia), 3 tether unknowns
    assert nlp.nx == 16 and nlp.nw == 6 and [p.name for p in nlp.params] == ["sharpness"]
    assert [v.name for v in nlp.problem.algebraics] == ["H", "V0", "Lg"]
    names = {nlp.constraints.name(i).split(" at ")[0] for i in range(nlp.g.numel())}
    assert "defect of state omega" in names


def test_yaml_files_load(capsys):
    assert main(["check", str(GROUND)]) == 0
    assert main(["check", str(SHORT)]) == 0
    # both flights, on a coarse grid (the shipped N = 300 + 400 takes a minute to build)
    above = ["check", str(GROUND.parent / "above_ground.yaml"), "--set", "model.options.nlp.N=30",
             "--set", "model.options.nlp.long_N=100"]  # fmt: skip
    assert main(above) == 0
    out = capsys.readouterr().out
    assert "16 states, 3 algebraics" in out


@pytest.mark.parametrize(
    "override, key",
    [
        ("model.options.flights.codesign.waypoints=[[10,0,20],[90,80,40]]", "waypoints[1]"),
        (
            "model.options.flights.long.waypoints=[[10,0,20],[30,15,45],[40,-10,55],"
            "[20,5,30],[35,0,50],[150,0,20]]",
            "waypoints[5]",
        ),
        ("model.options.initial_design.XI=0.4", "initial_design.XI"),
        ("model.options.initial_design.XII=0.6", "initial_design.XII"),
        ("model.options.quad.md=-1.0", "quad.md"),
        ("model.options.station.m0=-5.0", "station.m0"),
        ("model.options.tether.rho=-0.03", "tether.rho"),
        ("model.options.nlp.segments=1", "nlp.segments"),
        ("model.options.nlp.segments=-3", "nlp.segments"),
        ("model.options.validation.segments=0", "validation.segments"),
        ("model.options.nlp.tether=springy", "nlp.tether"),
        ("model.options.tether.ground_stiffness=-1.0", "tether.ground_stiffness"),
        ("model.options.tether.ground_damping=-1.0", "tether.ground_damping"),
        ("model.options.tether.ground_z=5.0", "configuration.base"),
        ("model.options.configuration.base=[0,0,-3]", "configuration.base"),
        ("model.options.flights.codesign.waypoints=[[10,0,20],[25,10,-2]]", "waypoints[1]"),
        ("model.options.station.adaptive_thresholds=fixed", "station.adaptive_thresholds"),
        ("model.options.station.adaptive_thresholds=1", "station.adaptive_thresholds"),
        ("model.options.bogus=1", "model.options.bogus"),
        ("model.options.nlp.search_rtol=0", "nlp.search_rtol"),
        ("model.options.nlp.search_rtol=true", "nlp.search_rtol"),
        ("model.options.nlp.search_jit=yes please", "nlp.search_jit"),
    ],
)
def test_bad_input_is_exit_code_two_naming_the_key(override, key, capsys):
    assert main(["check", str(SHORT), "--set", override]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert key in err
    assert "ground_short.yaml:" in err


def test_an_initial_design_without_a_rest_state_is_exit_2_naming_the_key(capsys):
    """Fixed thresholds at the adaptive co-design's tiny XI: the spring cannot hold the
    hanging tether at rest; one line naming model.options.initial_design, not a traceback."""
    above = GROUND.parent / "above_ground.yaml"
    code = main(["check", str(above), "--set", "model.options.station.adaptive_thresholds=false",
                 "--set", "model.options.initial_design={xsmax: 0.999, r: 0.0303, KINT: 0.663, "
                 "KPROP: 10.14, XI: 0.02, XII: 0.154}"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "model.options.initial_design: the spring cannot balance" in err
