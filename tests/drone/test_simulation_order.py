"""The drone's simulations integrate with BDF orders up to 2 (`simulation.MAX_ORDER`): the
validation model's lightly damped tether modes make orders 3 to 5 unstable, so CVODES held
its steps short whatever the tolerance. Order 2 agrees with order 5 at a tolerance 1000 times
tighter about as well as order 5 at the same tolerance does, in far fewer steps."""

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
    tight = TOLERANCE / 1000
    return {
        "default": simulate(loop, d, leg),
        "order 5": simulate(loop, d, leg, max_order=5),
        "reference": simulate(loop, d, leg, rtol=tight, atol=tight, max_order=5),
    }


def test_order_2_agrees_with_a_tight_order_5_as_order_5_does(runs):
    assert MAX_ORDER == 2
    ref, got, five = runs["reference"], runs["default"], runs["order 5"]
    assert ref.completed and got.completed and five.completed
    assert got.cost == pytest.approx(ref.cost, rel=1e-6)
    for name, rel in (("max_tension", 1e-4), ("max_tracking_error", 1e-6), ("xs_max", 1e-6)):
        assert got.metrics()[name] == pytest.approx(ref.metrics()[name], rel=rel), name
    # the cost about as close as order 5's (3.9e-6 against 3.1e-6 here); the largest tension,
    # a fast transient, closer (3.4e-3 against 3.5e-2 N)
    assert abs(got.cost - ref.cost) < 2 * abs(five.cost - ref.cost)
    tension = [r.metrics()["max_tension"] for r in (got, five, ref)]
    assert abs(tension[0] - tension[2]) < abs(tension[1] - tension[2])
    scale = 1 + np.abs(ref.x).max(axis=0)
    assert np.median(np.abs(got.x - ref.x).max(axis=0) / scale) < 1e-3


def test_order_5_is_held_to_short_steps(runs):
    assert runs["default"].steps > 0
    assert runs["order 5"].steps > 5 * runs["default"].steps
