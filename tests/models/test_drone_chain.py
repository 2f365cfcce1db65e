"""A chain of drones (SPEC §5): drone k + 1 tethered to drone k, whose station rides on it.

The wiring of `system.ClosedLoop` for N > 1 is checked against the parts assembled by hand,
the rest state against statics (forces on drone 1, the elastic catenary of each tether, the
spring of the station on drone 1), and a chain of three against a short flight.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from codesign_ocp.models.drone import station as st
from codesign_ocp.models.drone import tether as tt
from codesign_ocp.models.drone.controller import control_law
from codesign_ocp.models.drone.flights import THREE_CODESIGN, TWO_CODESIGN, flight
from codesign_ocp.models.drone.quadcopter import (
    rigid_body_rhs,
    rotation_matrix,
    rotor_imbalance,
    rotor_speeds,
)
from codesign_ocp.models.drone.simulation import simulate
from codesign_ocp.models.drone.station import StationDesign, StationParams
from codesign_ocp.models.drone.switching import EXACT, Switching
from codesign_ocp.models.drone.system import ClosedLoop, SystemParams
from codesign_ocp.models.drone.tether import TetherParams
from codesign_ocp.models.drone.tether_parts import LumpedTether, TetherAtRest

TP = TetherParams(ground_z=0.0)
D0 = StationDesign().vector


def params(n: int, adaptive: bool = True) -> SystemParams:
    """SPEC §5: the base 30 m above the ground, adaptive thresholds, 2 kg on-drone stations."""
    return SystemParams(tether=TP, base=(0.0, 0.0, 30.0), n_drones=n,
                        station=StationParams(adaptive_thresholds=adaptive))  # fmt: skip


def lumped(n: int, segments: int) -> ClosedLoop:
    return ClosedLoop(params(n), LumpedTether(TP, segments), EXACT)


def first_refs(fl, n: int) -> np.ndarray:
    return np.hstack([np.r_[w, 0, 0, 0] for w in fl.start()[:n]])


def hand_assembled_ode(loop: ClosedLoop, x: np.ndarray, d: np.ndarray, ref: np.ndarray):
    """ẋ of a chain of lumped tethers wired here from the parts, independently of
    `ClosedLoop.signals`: tether k from the base (k = 1) or drone k - 1 to drone k, station k
    loaded by the tension at tether k's anchor, drone k pulled by tether k and by tether
    k + 1 at the station it carries, 2 kg heavier if it carries one, tether k's node states
    relative to drone k - 1 (its acceleration subtracted)."""
    p, b, n = loop.params, loop.blocks, loop.n_drones
    segs = loop.tether.segments
    drone = [x[b[f"drone{k}"]] for k in range(1, n + 1)]
    outs, sdots = [], []
    for k in range(1, n + 1):
        s = x[b[f"station{k}"]]
        anchor = (np.array(p.base), np.zeros(3)) if k == 1 else (drone[k - 2][:3],
                                                                  drone[k - 2][3:6])  # fmt: skip
        out = tt.tether_dynamics(x[b[f"tether{k}"]], anchor[0], anchor[1], drone[k - 1][:3],
                                 drone[k - 1][3:6], s[2] + s[0], p.tether, segs, EXACT)  # fmt: skip
        outs.append(out)
        f_w = float(np.linalg.norm(np.array(ca.evalf(out.f_anchor)).ravel()))
        sdots.append(st.station_rhs(s, f_w, d[6 * (k - 1) : 6 * k], p.station).s_dot)
    xdot, acc = [], None
    for k in range(1, n + 1):
        qp = p.quad if k == n else type(p.quad)(**{**p.quad.__dict__,
                                                   "md": p.quad.md + p.station_mass})  # fmt: skip
        f_ext = outs[k - 1].f_end + (outs[k].f_anchor if k < n else 0)
        u_cmd = control_law(drone[k - 1], ref[6 * k - 6 : 6 * k - 3], ref[6 * k - 3 : 6 * k],
                            loop.gains[k - 1], qp)  # fmt: skip
        omega, u = rotor_speeds(u_cmd, qp)
        xd = rigid_body_rhs(drone[k - 1], u, rotor_imbalance(omega), f_ext, qp)
        xi_dot = outs[k - 1].xi_dot
        if k > 1:
            axis = np.r_[drone[k - 1][:2] - drone[k - 2][:2], 0.0]
            axis /= np.linalg.norm(axis)
            a = np.array(ca.evalf(acc)).ravel()
            xi_dot = xi_dot - np.tile([0.0, a @ axis, 0.0, a[2]], segs - 1)
        acc = xd[3:6]
        xdot += [xd, sdots[k - 1], xi_dot]
    return np.array(ca.evalf(ca.vertcat(*xdot))).ravel()


@pytest.mark.parametrize("n", [1, 2, 3])
def test_the_chain_is_wired_as_its_parts_say(n):
    """Away from rest (every state perturbed), ẋ of the closed loop equals the parts wired
    by hand; for n = 1 this is the single drone of SPEC §3-§4 with the same numbers."""
    loop = lumped(n, 4)
    fl = THREE_CODESIGN
    x0, _ = loop.rest_state(D0, fl.start()[:n])
    rng = np.random.default_rng(n)
    x = x0 + 0.01 * rng.standard_normal(loop.nx) * np.array(loop.state_scales)
    d = np.tile(D0, n)
    ref = first_refs(fl, n) + np.tile([1.0, -0.5, 0.3, 0.1, 0.2, -0.1], n)
    got = np.array(loop.functions["ode"](x, [], d, ref)).ravel()
    want = hand_assembled_ode(loop, x, d, ref)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
    if n == 1:
        assert loop.state_names[:3] == ["X", "Y", "Z"] and "xs_1" not in loop.state_names
    else:
        assert loop.state_names[:3] == ["X_1", "Y_1", "Z_1"]
        assert loop.index("xs_2") == loop.blocks["station2"].start


def test_two_drones_hover_at_rest_with_both_tethers_in_static_equilibrium():
    """The rest state of two drones with 51-segment tethers (SPEC §5, first waypoints):
    every node at rest, the forces on drone 1 (thrust, weight with the 2 kg station, both
    tethers) balance, each tether's end forces those of the elastic catenary between its
    ends, and the spring of each station balances the tension at its anchor."""
    loop = lumped(2, 51)
    x0, _ = loop.rest_state(D0, TWO_CODESIGN.start())
    ref = first_refs(TWO_CODESIGN, 2)
    d = np.tile(D0, 2)
    xdot = np.array(loop.functions["ode"](x0, [], d, ref)).ravel()
    assert np.abs(xdot).max() < 1e-6
    sig = loop.functions["signals"](x=x0, z=[], design=d, ref=ref)
    f_anchor, f_end = np.array(sig["f_anchor"]).ravel(), np.array(sig["f_end"]).ravel()
    # drone 1: thrust R e3 u1 + tether 1 at its end + tether 2 at its anchor = (md + m_st) g
    b = loop.blocks["drone1"]
    xd = x0[b]
    qp = loop.params.drone_quad(1)
    assert qp.md == pytest.approx(10.92 + 2.0)
    u_cmd = control_law(xd, ref[0:3], ref[3:6], loop.gains[0], qp)
    _, u = rotor_speeds(u_cmd, qp)
    thrust = np.array(ca.evalf(rotation_matrix(*xd[6:9])[:, 2] * u[0])).ravel()
    tethers = f_end[0:3] + f_anchor[3:6]
    np.testing.assert_allclose(thrust + tethers, [0.0, 0.0, qp.md * qp.g], atol=1e-6 * qp.md * qp.g)
    assert np.linalg.norm(tethers) > 20.0  # a real load: both tethers pull
    assert np.array(sig["f_drone"]).ravel()[0:3] == pytest.approx(tethers, abs=1e-9)
    # each tether against the elastic catenary between its settled ends (its free length)
    ends = [np.array(loop.params.base), x0[b][:3], x0[loop.blocks["drone2"]][:3]]
    ea, w = TP.effective_EA(51), TP.rho * TP.g
    for k in (1, 2):
        s = x0[loop.blocks[f"station{k}"]]
        dvec = ends[k] - ends[k - 1]
        span, rise = np.hypot(*dvec[:2]), dvec[2]
        cat = tt.elastic_catenary(span, rise, s[2] + s[0], w, ea)
        axis = np.r_[dvec[:2] / span, 0.0]
        fa = f_anchor[3 * k - 3 : 3 * k]
        fe = f_end[3 * k - 3 : 3 * k]
        assert [fa @ axis, fa[2]] == pytest.approx(cat.f_start, rel=0.01, abs=0.05)
        assert [fe @ axis, fe[2]] == pytest.approx(cat.f_end, rel=0.01, abs=0.05)
        # the spring carries the tension at the anchor: ks xs = |F| (zone II, at rest)
        ks = float(st.spring_stiffness(D0[0], loop.params.station))
        assert np.linalg.norm(fa) == pytest.approx(ks * s[0], rel=1e-6)
        XI, XII = st.thresholds(D0, s[2], loop.params.station)
        assert s[0] == pytest.approx(0.5 * float(XI + XII))


def test_the_station_on_drone_one_pulls_it_towards_drone_two():
    """The on-drone station's reaction on drone 1 is tether 2's pull at its anchor: along the
    first segment (from drone 1 towards drone 2), of the spring's force; drone 1 carries the
    station's weight in its thrust. Without it (a chain of one) drone 1 hovers lighter."""
    loop = ClosedLoop(params(2), TetherAtRest(TP, 51), Switching("smooth", 1e3))
    x0, z0 = loop.rest_state(D0, TWO_CODESIGN.start())
    ref = first_refs(TWO_CODESIGN, 2)
    sig = loop.functions["signals"](x=x0, z=z0, design=np.tile(D0, 2), ref=ref)
    f_drone = np.array(sig["f_drone"]).ravel()
    f_anchor, f_end = np.array(sig["f_anchor"]).ravel(), np.array(sig["f_end"]).ravel()
    reaction = f_drone[0:3] - f_end[0:3]
    assert reaction == pytest.approx(f_anchor[3:6], abs=1e-9)
    p1, p2 = x0[loop.blocks["drone1"]][:3], x0[loop.blocks["drone2"]][:3]
    towards = (p2 - p1) / np.linalg.norm(p2 - p1)
    assert reaction @ towards > 0.9 * np.linalg.norm(reaction)  # a sagging tether: < 1
    xs2 = x0[loop.index("xs_2")]
    ks = float(st.spring_stiffness(D0[0], loop.params.station))
    assert np.linalg.norm(reaction) == pytest.approx(ks * xs2, rel=1e-6)
    # and tether 2 pulls drone 2 back towards drone 1
    assert f_end[3:6] @ towards < 0
    # the single drone at drone 1's waypoint: no station on it, 2 kg lighter
    one = ClosedLoop(params(1), TetherAtRest(TP, 51), Switching("smooth", 1e3))
    assert one.params.drone_quad(1).md == pytest.approx(loop.params.drone_quad(1).md - 2.0)
    assert loop.params.drone_quad(2).md == pytest.approx(10.92)


def test_tether_two_feels_drone_one_accelerate():
    """At rest every node's inertial acceleration is zero; let drone 1 accelerate (tilted
    away from its rest attitude): relative to drone 1, the nodes of tether 2 accelerate by
    minus drone 1's acceleration in the tether's plane, and those of tether 1 (anchored on
    the base) not at all."""
    loop = lumped(2, 6)
    x0, _ = loop.rest_state(D0, TWO_CODESIGN.start())
    x = x0.copy()
    x[loop.index("theta_1")] += 0.1
    x[loop.index("phi_1")] -= 0.05
    ref = first_refs(TWO_CODESIGN, 2)
    xdot = np.array(loop.functions["ode"](x, [], np.tile(D0, 2), ref)).ravel()
    a1 = xdot[loop.index("vX_1") : loop.index("vX_1") + 3]
    assert np.linalg.norm(a1) > 0.5
    p1, p2 = x[loop.blocks["drone1"]][:3], x[loop.blocks["drone2"]][:3]
    axis = np.r_[(p2 - p1)[:2], 0.0] / np.linalg.norm((p2 - p1)[:2])
    t2 = xdot[loop.blocks["tether2"]].reshape(-1, 4)
    np.testing.assert_allclose(t2[:, 1], -(a1 @ axis), atol=1e-6)
    np.testing.assert_allclose(t2[:, 3], -a1[2], atol=1e-6)
    assert np.abs(xdot[loop.blocks["tether1"]]).max() < 1e-6


def test_three_drones_fly_a_short_flight():
    """N = 3 (drone 3 tethered to drone 2): the first 10 s of the reconstructed three-drone
    flight with 5-segment tethers and the exact law run to the end within the limits, every
    drone following its reference, every station in use."""
    fl = flight("first_leg", (0.0, 10.0),
                *[[r.waypoints[0], r.sample(np.array([10.0]))[0][0]]
                  for r in THREE_CODESIGN.references])  # fmt: skip
    res = simulate(lumped(3, 5), D0, fl, t_grid=np.linspace(0.0, 10.0, 51))
    assert res.completed and res.within_limits()
    m = res.metrics()
    assert set(res.limits()) == {"tension", "spring_stroke", "spring_stroke_min",
                                 "tether_unwound", "ground_clearance"}  # fmt: skip
    for k in (1, 2, 3):
        assert m[f"max_tracking_error_{k}"] < 25.0
        assert m[f"lt_max_{k}"] > m[f"lt_min_{k}"]  # every winch reels
        assert 0 < m[f"max_tension_{k}"] < 2500.0
    # drone 2, pulled both ways, follows better than drone 1, pulled one way by both tethers
    assert m["mean_tracking_error_2"] < m["mean_tracking_error_1"]
    assert res.f_drone.shape == (51, 9) and res.signals["f_anchor"].shape == (51, 9)
    assert res.cost == pytest.approx(sum(res.cost_terms.values()))


def test_a_chain_needs_at_least_one_drone():
    with pytest.raises(ValueError, match="n_drones"):
        SystemParams(n_drones=0)
    with pytest.raises(ValueError, match="n_drones"):
        SystemParams(n_drones=1.5)


def test_an_empty_drum_stops_a_simulation_and_a_start_may_pass_it_by_a_little(monkeypatch):
    """A tether unwound past L_tot ends a simulation (the validation's fault); the NLP's start
    from a searched design may pass it by START_UNWOUND_TOLERANCE (the search samples its
    limit on the NLP's grid: the per-station design of two_drones.yaml passed it by 8 mm
    between samples and failed its start)."""
    from pathlib import Path
    from types import SimpleNamespace

    from codesign_ocp.io.loader import load_problem
    from codesign_ocp.models.drone import shooting, simulation

    loop = SimpleNamespace(n_drones=2, params=SimpleNamespace(station=SimpleNamespace(L_tot=100.0)))
    x = np.array([50.0, 100.008])
    assert simulation._fault(loop, x, [0, 1], 79.24) == (
        "tether 2 unwound past L_tot = 100 m at t = 79.24 s"
    )
    assert simulation._fault(loop, x, [0, 1], 79.24, tolerance=1.0) == ""
    seen = {}

    def fake(loop, d, fl, grid, **kw):
        seen.update(kw)
        return SimpleNamespace(completed=True, t=grid, x=np.zeros((grid.size, 1)),
                               z=np.zeros((grid.size, 0)))  # fmt: skip

    monkeypatch.setattr(shooting, "simulate", fake)
    two = Path(__file__).resolve().parents[2] / "problems" / "tethered_drone" / "two_drones.yaml"
    cfg = load_problem(two).problem.drone_config
    shooting.closed_loop_trajectory(cfg, cfg.initial_design_vector(), 1000.0)
    assert seen["unwound_tolerance"] == pytest.approx(shooting.START_UNWOUND_TOLERANCE * 100.0)
