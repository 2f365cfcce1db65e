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
