"""Closed loop drone + tether + station: layout, equilibrium, cost, simulation (SPEC §3.3-§3.4)."""

import dataclasses

import casadi as ca
import numpy as np
import pytest

from codesign_ocp.models.drone import station as st
from codesign_ocp.models.drone.reference import MinJerkReference
from codesign_ocp.models.drone.switching import Switching
from codesign_ocp.models.drone.system import (
    CODESIGN_60S,
    VALIDATION_200S,
    Scenario,
    SystemParams,
    TetheredDroneModel,
    simulate,
)

D0 = st.StationDesign()


def test_state_layout_names_every_component():
    lay = TetheredDroneModel(n_segments=7).layout
    names = lay.names
    assert len(names) == len(set(names)) == lay.size == 12 + 5 + 4 * 6
    assert names[lay.blocks["station"].start] == "station.xs"
    assert names[-1] == "tether.node6.vy"
    assert lay.index("drone.Z") == 2


@pytest.mark.parametrize("law", ["exact", "smooth"])
def test_initial_state_is_a_static_equilibrium(law):
    model = TetheredDroneModel(n_segments=15, switching=Switching(law, 1e3))
    x0 = model.initial_state(D0, np.array([10.0, 0.0, 20.0]))
    lay = model.layout
    ref = np.r_[10.0, 0.0, 20.0, 0, 0, 0]
    xdot = np.array(model.functions["ode"](x0, D0.vector, ref)).ravel()
    assert np.abs(xdot).max() < 1e-6
    assert x0[lay.index("station.xs")] == pytest.approx(0.25)  # middle of zone II
    assert np.linalg.norm(x0[0:3] - [10, 0, 20]) < 1.5  # close to the waypoint
    # free length close to the distance (slightly longer: the tether sags)
    dist = np.linalg.norm(x0[0:3])
    l_free = x0[lay.index("station.lt")] + x0[lay.index("station.xs")]
    assert dist < l_free < dist * 1.01
    # the base tension balances the spring
    ks = float(st.spring_stiffness(D0.xsmax, model.params.station))
    sig = model.functions["signals"](x=x0, design=D0.vector, ref=ref)
    assert float(sig["f_stop"]) == pytest.approx(0.0, abs=1e-9)
    assert np.linalg.norm(np.array(sig["f_base"])) == pytest.approx(ks * 0.25, rel=1e-6)


def test_cost_terms_and_constraints_at_hover():
    model = TetheredDroneModel(n_segments=5)
    x0 = model.initial_state(D0, np.array([10.0, 0.0, 20.0]))
    ref = np.r_[10.0, 0.0, 20.0, 0, 0, 0]
    sig = model.functions["signals"](x=x0, design=D0.vector, ref=ref)
    terms, f_drone = (np.array(sig[k]).ravel() for k in ("terms", "f_drone"))
    qp = model.params.quad
    assert terms[0] == pytest.approx(np.sum((x0[:3] - ref[:3]) ** 2))
    assert terms[1] == pytest.approx(np.sum(f_drone**2) / (qp.md * qp.g) ** 2)
    g = np.array(model.functions["path"](x0, D0.vector, ref)).ravel()
    assert g.size == 5 + 1 and np.all(g < 0)
    assert g[-1] == pytest.approx(0.25 - 0.5)
    cost = float(model.functions["cost"](x0, D0.vector, ref))
    assert cost == pytest.approx(terms.sum())


def test_functions_accept_symbols():
    """The ODE is a pure SX graph: it differentiates w.r.t. state and design (for the NLP)."""
    model = TetheredDroneModel(n_segments=4, switching=Switching("smooth", 100.0))
    f = model.functions["ode"]
    x, d, r = ca.SX.sym("x", model.layout.size), ca.SX.sym("d", 6), ca.SX.sym("r", 6)
    jac = ca.jacobian(f(x, d, r), ca.vertcat(x, d))
    assert jac.shape == (model.layout.size, model.layout.size + 6)


def test_short_simulation_runs_and_tracks():
    res = simulate(D0, CODESIGN_60S, n_segments=5, t_grid=np.linspace(0.0, 20.0, 81))
    m = res.metrics()
    assert np.isfinite(res.cost) and res.cost > 0
    assert res.cost == pytest.approx(sum(res.cost_terms.values()))
    assert m["mean_tracking_error"] < 3.0
    assert 10.0 < m["mean_tether_force"] < 100.0
    assert m["max_tension"] < 5000 / 2
    assert res.x.shape == (81, res.layout.size)


def test_bad_inputs_name_the_key():
    with pytest.raises(ValueError, match="n_segments"):
        TetheredDroneModel(n_segments=-3)
    with pytest.raises(ValueError, match="XI"):
        simulate(np.array([0.5, 0.1, 2.0, 10.0, 0.4, 0.35]), CODESIGN_60S, n_segments=3)
    far = Scenario("far", MinJerkReference((0.0, 10.0), ((10, 0, 20), (90, 50, 30))))
    with pytest.raises(ValueError, match=r"waypoints\[1\]"):
        simulate(D0, far, n_segments=3)
    with pytest.raises(ValueError, match="md"):
        dataclasses.replace(SystemParams().quad, md=-10.92)


def test_smooth_law_simulates_close_to_exact():
    grid = np.linspace(0.0, 20.0, 41)
    exact = simulate(D0, CODESIGN_60S, n_segments=5, t_grid=grid)
    errs = [
        abs(simulate(D0, CODESIGN_60S, 5, "smooth", grid, sharpness=s).cost - exact.cost)
        for s in (30.0, 300.0)
    ]
    assert errs[1] < errs[0] and errs[1] < 0.01 * exact.cost


def test_codesign_flight_with_51_segments():
    """SPEC §3.4: the initial design tracks within about 2 m and uses the whole stroke."""
    res = simulate(D0, CODESIGN_60S)
    m = res.metrics()
    assert m["mean_tracking_error"] < 2.5
    assert m["stroke_used"] > 0.9
    assert res.cost < 10


@pytest.mark.slow
def test_long_flight_smooth_law_close_to_exact():
    exact = simulate(D0, VALIDATION_200S, n_segments=11)
    smooth = simulate(D0, VALIDATION_200S, n_segments=11, law="smooth", sharpness=1e3)
    assert smooth.cost == pytest.approx(exact.cost, rel=0.01)


def test_flight_figures_are_written(tmp_path):
    """The five flight figures (drone vs reference, tether length, forces, winch, spring)."""
    from codesign_ocp.models.drone.figures import flight_figures

    res = simulate(D0, CODESIGN_60S, n_segments=3, t_grid=np.linspace(0.0, 4.0, 21))
    paths = flight_figures({"initial": res}, tmp_path)
    assert len(paths) == 5 and all(p.is_file() and p.stat().st_size > 0 for p in paths)
