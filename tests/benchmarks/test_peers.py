"""The peers benchmark's own parts: the OpenMDAO IPOPT driver that runs dymos (skipped without
the `peers` extra) and the rockit/dymos rows against closed forms and the toolkit."""

import math
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))


def test_ipopt_driver_finds_the_constrained_minimum():
    """min (x - 3)^2 + (y + 1)^2 s.t. x + y = 1, 0 <= x <= 1.5: the line's nearest point to
    (3, -1) is (2.5, -1.5), outside x <= 1.5, so x = 1.5, y = -0.5, f = 2.25 + 0.25."""
    pytest.importorskip("openmdao")
    pytest.importorskip("cyipopt")
    import openmdao.api as om
    from om_ipopt import CyIpoptDriver  # also keeps OpenMDAO's files out of the tree

    p = om.Problem(reports=False)
    p.model.add_subsystem("f", om.ExecComp("f = (x - 3)**2 + (y + 1)**2"), promotes=["*"])
    p.model.add_subsystem("c", om.ExecComp("c = x + y"), promotes=["*"])
    p.model.add_design_var("x", lower=0.0, upper=1.5)
    p.model.add_design_var("y")
    p.model.add_objective("f")
    p.model.add_constraint("c", equals=1.0)
    p.driver = CyIpoptDriver()
    p.driver.opt_settings.update({"tol": 1e-10, "print_level": 0, "sb": "yes"})
    p.driver.declare_coloring(show_summary=False)
    p.setup()
    p.set_val("x", 0.5)
    p.set_val("y", 0.0)
    assert p.run_driver().success
    assert p.get_val("x")[0] == pytest.approx(1.5, abs=1e-7)
    assert p.get_val("y")[0] == pytest.approx(-0.5, abs=1e-7)
    assert p.get_val("f")[0] == pytest.approx(2.5, abs=1e-7)


def test_dymos_solves_the_toolkits_cart_pole():
    """dymos's cart-pole ODE is the toolkit's: at the same N and scheme with node controls the
    optimum agrees with the toolkit's to the discretization error of both."""
    pytest.importorskip("dymos")
    pytest.importorskip("cyipopt")
    import peers

    d = peers.dymos_run(30)
    t = peers.toolkit(30)
    assert d["status"] == t["status"] == "Solve_Succeeded"
    assert abs(d["objective"] - peers.J_STAR) < 5e-3
    assert d["objective"] == pytest.approx(t["objective"], abs=2 * max(d["error"], t["error"]))


def test_rockit_suspension_is_the_toolkits_problem():
    """The suspension co-design written in rockit (one stage, both roads) reaches the toolkit's
    optimum on the same Radau-3 transcription (a short horizon for speed)."""
    pytest.importorskip("rockit")
    import peers

    ov = ["parameters.tf=0.02"]
    mine, theirs = peers.suspension_toolkit(ov), peers.suspension_rockit(ov)
    assert mine["status"] == theirs["status"] == "Solve_Succeeded"
    assert theirs["objective"] == pytest.approx(mine["objective"], rel=1e-6)
    assert math.isfinite(mine["objective"]) and mine["objective"] > 0


def test_peers_get_the_toolkits_ipopt_options():
    """Every peer runs the IPOPT the toolkit runs: its defaults (MUMPS without its permuting
    scaling) under the benchmark's options, without the print options."""
    import peers

    from codesign_ocp.solver import DEFAULT_IPOPT

    opts = peers.ipopt_as_toolkit({"tol": 1e-6, "mu_strategy": "adaptive"})
    assert opts["mumps_permuting_scaling"] == DEFAULT_IPOPT["ipopt.mumps_permuting_scaling"]
    assert opts["tol"] == 1e-6 and opts["mu_strategy"] == "adaptive"
    assert "print_level" not in opts and "sb" not in opts
    # SPRAL's defaults only where SPRAL solves (cyipopt's IPOPT, dymos's, has no SPRAL)
    assert not any(k.startswith("spral_") for k in opts)
    spral = peers.ipopt_as_toolkit({"linear_solver": "spral", "spral_scaling": "none"})
    assert spral["spral_order"] == "metis" and spral["spral_scaling"] == "none"


def test_prediction_of_a_skipped_run_follows_the_measured_growth():
    """Memory a + b N^2 and time c N^p through the two largest measured runs: exact on data
    that follow those laws, the smaller runs and rows without a memory reading ignored."""
    import peers

    def row(N, mem, t):
        return {"N": N, "peak_rss_MiB": mem, "total_s": t}

    rows = [
        row(25, 999.0, 99.0),  # off the laws, and not among the two largest: ignored
        row(400, 200 + 1e-3 * 400**2, 2e-4 * 400**1.5),
        row(800, 200 + 1e-3 * 800**2, 2e-4 * 800**1.5),
        {"N": 5000, "total_s": 1.0},  # a toolkit row: no memory reading
    ]
    mem, t = peers.predicted(rows, 1600)
    assert mem == pytest.approx(200 + 1e-3 * 1600**2)
    assert t == pytest.approx(2e-4 * 1600**1.5)
    assert peers.predicted([rows[1]], 1600) is None
