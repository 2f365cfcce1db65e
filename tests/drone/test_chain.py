"""Two drones and a chain of N as problems (SPEC §5): the YAML files, the co-design NLP of
any N, shared against per-station designs, the validation records per drone and station,
and bad input (fast: short flights, coarse grids and tethers)."""

from __future__ import annotations

import json
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from codesign_ocp.cli import main
from codesign_ocp.io.loader import load_problem
from codesign_ocp.models.drone.component import parse_options
from codesign_ocp.models.drone.config import DroneProblemConfig
from codesign_ocp.models.drone.flights import THREE_CODESIGN, TWO_CODESIGN, flight
from codesign_ocp.models.drone.problem import build_problem
from codesign_ocp.models.drone.shooting import ShootingObjective
from codesign_ocp.models.drone.simulation import simulate
from codesign_ocp.models.drone.station import StationDesign, StationParams
from codesign_ocp.models.drone.system import SystemParams
from codesign_ocp.models.drone.tether import TetherParams
from codesign_ocp.models.drone.validation import validation_record
from codesign_ocp.nlp import TranscribedNLP

ROOT = Path(__file__).resolve().parents[2]
TWO = ROOT / "problems" / "tethered_drone" / "two_drones.yaml"
THREE = ROOT / "problems" / "tethered_drone" / "three_drones.yaml"
ABOVE = ROOT / "problems" / "tethered_drone" / "above_ground.yaml"
COARSE = ["model.options.nlp.N=6", "model.options.nlp.segments=5"]
D0 = StationDesign().vector


def first_leg(fl, t_end: float, name: str = "leg"):
    """The flight's references up to t_end, as a flight of two waypoints per drone."""
    ends = [r.sample(np.array([t_end]))[0][0] for r in fl.references]
    return flight(name, (0.0, t_end), *[[r.waypoints[0], e] for r, e in
                                        zip(fl.references, ends)])  # fmt: skip


def chain_config(n: int, **kw) -> DroneProblemConfig:
    fl = TWO_CODESIGN if n <= 2 else THREE_CODESIGN
    p = SystemParams(tether=TetherParams(ground_z=0.0), base=(0.0, 0.0, 30.0), n_drones=n,
                     station=StationParams(adaptive_thresholds=True))  # fmt: skip
    refs = fl.references[:n]
    short = first_leg(type(fl)(fl.name, refs), 4.0, "codesign")
    kw = {"flight": short, "long_flight": None, "N": 8, "segments": 5, **kw}
    return DroneProblemConfig(params=p, **kw)


def test_the_files_load_and_their_nlps_build(capsys):
    """two_drones.yaml (the co-design) and three_drones.yaml (simulation; its NLP builds)."""
    for f, n in ((TWO, 2), (THREE, 3)):
        assert main(["check", str(f), *[a for s in COARSE for a in ("--set", s)]]) == 0
        out = capsys.readouterr().out
        # per drone: 12 drone states, xs, lt, omega, eint (the NLP's pulley has no inertia);
        # the chain at rest has no states, its unknowns (H, V0, Lg) are algebraic
        assert f"{16 * n} states, {3 * n} algebraics" in out and "6 design variables" in out
    spec = load_problem(TWO)
    _, cfg, vopts = parse_options(spec.config["model"]["options"])
    assert cfg.params.n_drones == 2 and cfg.params.base == (0.0, 0.0, 30.0)
    assert cfg.params.station.adaptive_thresholds and not cfg.per_station
    assert cfg.flight.start().tolist() == [[20, 0, 20], [-10, 5, 30]]  # SPEC §5
    assert cfg.long_flight.duration == 200.0 and vopts["segments"] == 51


def test_the_nlp_grows_linearly_in_the_number_of_drones():
    """States, unknowns, variables and constraints per drone are the same for N = 1, 2, 3."""
    sizes = []
    for n in (1, 2, 3):
        nlp = TranscribedNLP(build_problem(chain_config(n)), "radau", 3)
        sizes.append(nlp.sizes())
        assert nlp.nx == 16 * n and len(nlp.designs) == 6 and nlp.nw == 6 * n  # references
    for key in ("n_variables", "n_constraints"):
        v = [s[key] for s in sizes]
        assert v[2] - v[1] == v[1] - v[0] > 0


def test_one_drone_in_the_two_drone_file_is_the_above_ground_problem():
    """N = 1 is the single drone: two_drones.yaml with one drone and the §4 flights poses the
    NLP of above_ground.yaml (same names, sizes and rest state)."""
    above = load_problem(ABOVE, [*COARSE, "model.options.nlp.flights=[codesign]"])
    fl = above.config["model"]["options"]["flights"]
    sets = [*COARSE, "model.options.configuration.drones=1", "model.options.nlp.flights=[codesign]",
            f"model.options.flights.codesign={json.dumps(fl['codesign'])}",
            f"model.options.flights.long={json.dumps(fl['long'])}",
            "model.options.initial_design="  # the files start from different designs
            f"{json.dumps(above.config['model']['options']['initial_design'])}"]  # fmt: skip
    one = load_problem(TWO, sets)
    a, b = (TranscribedNLP(s.problem, **s.transcription) for s in (above, one))
    assert a.sizes() == b.sizes()
    assert [v.name for v in a.states] == [v.name for v in b.states]
    assert "X" in [v.name for v in b.states]
    ia, ib = (np.array([v.init for v in n.states], float) for n in (a, b))
    np.testing.assert_allclose(ib, ia, rtol=1e-12, atol=1e-12)
    # and the validation model flies the same numbers (first 3 s, 4-segment tether)
    runs = []
    for spec in (above, one):
        _, cfg, _ = parse_options(spec.config["model"]["options"])
        runs.append(simulate(cfg.validation_loop(4), cfg.design.vector, first_leg(cfg.flight, 3.0)))
    assert runs[0].loop.state_names == runs[1].loop.state_names
    np.testing.assert_allclose(runs[1].x, runs[0].x, rtol=1e-10, atol=1e-10)
    assert runs[1].cost == pytest.approx(runs[0].cost, rel=1e-10) and runs[0].cost > 0


def test_per_station_designs_name_each_station_and_agree_with_the_shared_design():
    """Per-station designs: 12 design variables xsmax_1 ... XII_2 with their threshold
    constraints per station. At two equal designs the shooting cost is the shared design's,
    and the shared gradient is the sum of the two stations' (the chain rule)."""
    shared, per = chain_config(2), chain_config(2, per_station=True)
    nlp = TranscribedNLP(build_problem(per), "radau", 3)
    names = [v.name for v in nlp.designs]
    assert names == [f"{d}_{k}" for k in (1, 2) for d in ("xsmax", "r", "KINT", "KPROP", "XI",
                                                          "XII")]  # fmt: skip
    rows = {nlp.constraints.name(i).split(" at ")[0] for i in range(nlp.g.numel())}
    assert {"XI_below_XII_1", "XI_below_XII_2"} <= {r.split(" ")[-1] for r in rows} | rows
    d = np.array([0.4, 0.12, 3.0, 8.0, 0.1, 0.3])
    Js, gs, _, _ = ShootingObjective(shared).evaluate(d)
    Jp, gp, _, _ = ShootingObjective(per).evaluate(np.tile(d, 2))
    assert Jp == pytest.approx(Js, rel=1e-9)
    np.testing.assert_allclose(gp[:6] + gp[6:], gs, rtol=1e-6, atol=1e-9 * np.abs(gs).max())
    # the stations matter differently: the gradients of station 1 and 2 are not the same
    assert np.abs(gp[:6] - gp[6:]).max() > 1e-3 * np.abs(gs).max()


def test_the_search_starts_each_rest_state_from_the_trial_design():
    """The search's rest-state Newton starts from the trial design's own rest state. Halfway
    from the initial design (drone 1 resting at its tilt limit 11.5 m off its reference) to a
    searched one, Newton from the initial design's rest state diverges (the simulation fails)
    though the design has a rest state; from its own it converges and the simulation runs."""
    cfg = chain_config(2)
    obj = ShootingObjective(cfg)
    d = 0.5 * (D0 + np.array([0.907, 0.0749, 5.03, 0.004, 0.0181, 0.327]))
    try:  # the initial design's rest state as the start: NaN, or the integrator gives up
        J_old = float(obj.fun(d, obj.u0)[0])
    except RuntimeError:
        J_old = np.nan
    assert not np.isfinite(J_old)
    J, g, c, _ = obj.evaluate(d)
    assert obj.failures == 0 and np.isfinite(J) and J < obj.failure_cost
    assert np.all(np.isfinite(g)) and np.abs(g).max() > 0 and np.all(np.isfinite(c))


def test_the_unwound_margin_keeps_tether_on_every_drum_in_the_nlp_only():
    """nlp.unwound_margin: the NLP's (and its search's) limit lt <= L_tot - margin on every
    station; the validation model keeps the drum's own limit lt <= L_tot."""
    cfg = chain_config(2, unwound_margin=3.0)
    plain = chain_config(2)

    def unwound_margins(loop):
        x = np.zeros(loop.nx)
        for k in (1, 2):
            x[loop.index("lt" + loop.suffix(k))] = 98.0  # 2 m left on the drum
        sig = loop.signals(x, np.zeros(loop.nz), np.tile(D0, 2), np.zeros(12))
        lim = [m for m in loop.path_limits(x, sig, np.tile(D0, 2)) if m.name == "tether_unwound"]
        return np.array(ca.evalf(lim[0].ub - lim[0].expr)).ravel()  # >= 0 where it holds

    np.testing.assert_allclose(unwound_margins(plain.nlp_loop(1000.0)), [2.0, 2.0])
    np.testing.assert_allclose(unwound_margins(cfg.nlp_loop(1000.0)), [-1.0, -1.0])
    np.testing.assert_allclose(unwound_margins(cfg.search_loop(1000.0)), [-1.0, -1.0])
    np.testing.assert_allclose(unwound_margins(cfg.validation_loop(4)), [2.0, 2.0])


def test_validation_records_key_metrics_by_drone_and_station():
    """summary.json's `validation` of two drones: by flight, `within_limits`, the metrics of
    drone / station k ending in _k, the designs of both stations."""
    cfg = chain_config(2, validation_segments=4)
    cfg.long_flight = first_leg(TWO_CODESIGN, 6.0, "long")
    rec = validation_record(cfg, dict(zip(cfg.design_names(), D0)))
    assert list(rec) == ["codesign", "long"]
    for v in rec.values():
        assert v["completed"] and isinstance(v["within_limits"], bool) and v["segments"] == 4
        for k in (1, 2):
            for key in ("mean_tracking_error", "max_tracking_error", "max_tension", "lt_max",
                        "xs_max", "stroke_used", "time_zone_III"):  # fmt: skip
                assert np.isfinite(v["metrics"][f"{key}_{k}"])
        assert v["station_designs"]["xsmax_2"] == v["design"]["xsmax"] == 0.5
        json.dumps(v)


def test_simulate_flies_the_two_drones(tmp_path, capsys):
    """`codesign simulate two_drones.yaml --design RUN_DIR --flight codesign`: the run's design
    over the co-design flight (here its first 5 s, 4-segment tethers), the records per drone
    and station, and the chain figures (the GIF is drawn for the long flight only)."""
    run = tmp_path / "run"
    run.mkdir()
    d = dict(xsmax=0.5, r=0.1, KINT=2.0, KPROP=10.0, XI=0.15, XII=0.35)
    (run / "summary.json").write_text(json.dumps({"design": d}))
    short = {
        "times": [0, 5],
        "drones": [
            {"waypoints": [[20, 0, 20], [22, 2, 23]]},
            {"waypoints": [[-10, 5, 30], [-12, 7, 33]]},
        ],
    }
    out = tmp_path / "sim"
    code = main(["simulate", str(TWO), "--design", str(run), "--flight", "codesign", "--out",
                 str(out), "--set", "model.options.validation.segments=4", "--set",
                 f"model.options.flights.codesign={json.dumps(short)}"])  # fmt: skip
    assert code == 0
    rec = json.loads((out / "summary.json").read_text())["validation"]["codesign"]
    assert rec["completed"] and isinstance(rec["within_limits"], bool)
    for k in (1, 2):
        assert (
            rec["metrics"][f"mean_tracking_error_{k}"] < rec["metrics"][f"max_tracking_error_{k}"]
        )
        assert rec["station_designs"][f"KINT_{k}"] == 2.0
    figs = {p.name for p in (out / "figures").iterdir()}
    chain = {f"codesign_chain_{n}.png" for n in ("positions", "tether_lengths", "springs",
                                                  "tensions", "3d")}  # fmt: skip
    assert chain <= figs and not any(f.endswith(".gif") for f in figs)
    capsys.readouterr()


def test_the_chain_animation_is_a_gif_of_the_flight(tmp_path):
    """The long flight's GIF: one frame per chosen instant, drawn from the simulation."""
    from PIL import Image

    from codesign_ocp.models.drone.chain_figures import chain_animation

    cfg = chain_config(2, validation_segments=4)
    res = simulate(cfg.validation_loop(), np.tile(D0, 2), cfg.flight)
    path = chain_animation(res, tmp_path / "chain.gif", frames=4)
    with Image.open(path) as im:
        assert im.format == "GIF" and im.n_frames == 4


@pytest.mark.parametrize(
    "override, key",
    [
        ("model.options.configuration.drones=0", "configuration.drones"),
        ("model.options.configuration.drones=-2", "configuration.drones"),
        ("model.options.configuration.drones=1.5", "configuration.drones"),
        ("model.options.configuration.drones=3", "flights.codesign.drones"),
        ("model.options.configuration.station_mass=-1", "configuration.station_mass"),
        # drone 2's reference out of reach of its tether (100 m) from drone 1's
        ("model.options.flights.codesign.drones.1.waypoints="
         "[[-10,5,30],[-20,20,50],[-90,10,70],[-15,25,45]]",
         "flights.codesign.drones[1].waypoints[2]"),
        ("model.options.flights.long.drones.1.waypoints=[[-10,5,30],[-25,25,60],[-30,10,80],"
         "[-15,20,40],[-20,30,70],[-80,5,30]]", "flights.long.drones[1].waypoints[5]"),
        # drones flying horizons of different lengths
        ("model.options.flights.codesign.drones.1.times=[0,20,40,50]",
         "flights.codesign.drones[1].times"),
        ("model.options.flights.long.drones.0.times=[0,40,80,120,160,190]",
         "flights.long.drones[1].times"),
        ("model.options.flights.codesign.drones.1.waypoints=[[-10,5,30],[-20,20,50]]",
         "flights.codesign.drones[1].waypoints"),
        ("model.options.flights.codesign.drones.0.waypoints=[[20,0,20],[30,10,40],"
         "[40,-5,50],[25,5,-1]]", "flights.codesign.drones[0].waypoints[3]"),
        ("model.options.nlp.per_station=1", "nlp.per_station"),
        ("model.options.nlp.unwound_margin=-1", "nlp.unwound_margin"),
        ("model.options.nlp.unwound_margin=100", "nlp.unwound_margin"),
    ],
)  # fmt: skip
def test_bad_chain_input_is_exit_two_naming_the_key(override, key, capsys):
    assert main(["check", str(TWO), "--set", override]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "two_drones.yaml" in err
    assert key in err


@pytest.mark.slow
def test_two_drone_codesign_converges_and_validates_on_both_flights(tmp_path):
    """Issue 11: `codesign solve two_drones.yaml` (over both flights: the design search from
    the single drone's two-flight design, then the NLP from its trajectory) reaches
    Solve_Succeeded; the design re-simulated with 51 dynamic segments per tether and the exact
    law is within limits and within 5 % of the NLP's cost on the co-design flight, better
    there than its start (8.11, off limits: clearance 0.50 m) and far better than SPEC's
    initial design (292.5: drone 1 dragged 15 m off its reference). The NLP's optimum lays
    tether 1 on the ground at t = 127 s of the long flight (docs/results/two_drones.md): the
    reported design is the NLP's near the searched design (`validated_choice`), within limits
    on both flights, and summary.json says so."""
    from codesign_ocp.models.drone.validation import validate

    out = tmp_path / "run"
    assert main(["solve", str(TWO), "--out", str(out), "--quiet"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "Solve_Succeeded"
    v = s["validation"]["codesign"]
    assert v["segments"] == 51 and v["law"] == "exact" and v["within_limits"]
    assert abs(v["relative_difference"]) < 0.05
    _, cfg, _ = parse_options(load_problem(TWO).config["model"]["options"])
    fl = cfg.flights()["codesign"]
    assert v["cost"] < validate(cfg.initial_design_vector(), cfg, fl)["cost"]
    assert v["cost"] < 0.05 * validate(D0, cfg, fl)["cost"]
    long = s["validation"]["long"]
    assert long["completed"] and long["within_limits"]
    assert abs(long["relative_difference"]) < 0.05
    if "nlp_optimum" in s:  # the NLP's own optimum, kept beside the reported design
        opt = s["nlp_optimum"]
        assert opt["broken_limits"] and s["design_source"].startswith("the NLP with the design")
        assert not all(opt["validation"][f]["within_limits"] for f in ("codesign", "long"))
