"""The drone's simulations integrate with BDF orders up to 2 (`simulation.MAX_ORDER`): the
validation model's lightly damped tether modes make orders 3 to 5 unstable, so CVODES held
its steps short whatever the tolerance. Order 2 at the validation's tolerance agrees with
order 5 at a tolerance 100 times tighter, in far fewer steps."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from codesign_ocp.io.loader import load_problem
from codesign_ocp.models.drone.component import parse_options
from codesign_ocp.models.drone.flights import flight
from codesign_ocp.models.drone.shooting import design_vector
from codesign_ocp.models.drone.simulation import MAX_ORDER, TOLERANCE, simulate

GROUND = Path(__file__).resolve().parents[2] / "problems" / "tethered_drone" / "ground.yaml"


@pytest.fixture(scope="module")
def runs():
    _, cfg, _ = parse_options(load_problem(GROUND).config["model"]["options"])
    loop = cfg.validation_loop(None)
    d = design_vector(dict(zip(cfg.design_names(), cfg.initial_design_vector())),
                      cfg.design_names())  # fmt: skip
    leg = flight("short", (0, 8), [(10, 0, 20), (20, 5, 30)])
    return {
        "default": simulate(loop, d, leg),
        "order 5": simulate(loop, d, leg, max_order=5),
        "before": simulate(loop, d, leg, rtol=1e-6, atol=1e-6, max_order=5),  # the old default
        "reference": simulate(loop, d, leg, rtol=TOLERANCE / 100, atol=TOLERANCE / 100,
                              max_order=5),  # fmt: skip
    }


def test_order_2_is_the_default_and_agrees_with_a_tight_order_5(runs):
    assert MAX_ORDER == 2
    ref, got = runs["reference"], runs["default"]
    assert ref.completed and got.completed
    assert got.cost == pytest.approx(ref.cost, rel=1e-6)
    # the largest tension is a fast transient, which order 2 damps a little (6e-5 here; 3e-6
    # over ground.yaml's flights at its co-designed station): still closer than the old
    # default's, order 5 at 1e-6 (2.3e-4 here)
    for name, rel in (("max_tension", 1e-4), ("max_tracking_error", 1e-6), ("xs_max", 1e-6)):
        assert got.metrics()[name] == pytest.approx(ref.metrics()[name], rel=rel), name
    for what in (lambda r: r.cost, lambda r: r.metrics()["max_tension"]):
        assert abs(what(got) - what(ref)) < abs(what(runs["before"]) - what(ref))
    scale = 1 + np.abs(ref.x).max(axis=0)
    assert np.median(np.abs(got.x - ref.x).max(axis=0) / scale) < 1e-4


def test_order_5_is_held_to_short_steps(runs):
    assert runs["default"].steps > 0
    assert runs["order 5"].steps > 3 * runs["default"].steps
