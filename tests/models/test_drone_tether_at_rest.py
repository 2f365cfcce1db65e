"""The NLP's tether: the lumped chain at rest with its algebraic unknowns (H, V0, Lg), against
the elastic catenary and the lumped chain's own static equilibrium with ground contact."""

import casadi as ca
import numpy as np
import pytest

from codesign_ocp.models.drone.switching import Switching
from codesign_ocp.models.drone.tether import TetherParams, elastic_catenary, static_nodes
from codesign_ocp.models.drone.tether_parts import TetherAtRest

SMOOTH = Switching("smooth", 1000.0)


def planar_forces(q: TetherAtRest, span, rise, L, anchor_z=0.0, sw=SMOOTH):
    """(unknowns, force on the anchor, force on the drone, clearance) in the tether's plane."""
    z = q.solve(span, rise, L, anchor_z, sw)
    a = ca.DM([0.0, 0.0, anchor_z])
    out = q.evaluate(ca.SX(0, 1), ca.DM(z), a, ca.DM.zeros(3), a + ca.DM([span, 0, rise]),
                     ca.DM.zeros(3), L, sw)  # fmt: skip
    f = lambda v: np.array(ca.evalf(v)).ravel()[[0, 2]]  # noqa: E731
    return z, f(out.f_anchor), f(out.f_end), float(ca.evalf(out.clearance))


@pytest.mark.parametrize("segments", [10, 51])
@pytest.mark.parametrize(
    "span, rise, length",
    [(9.5, 19.6, 21.8), (30.0, 20.0, 36.5), (40.0, 30.0, 50.5), (20.0, -10.0, 25.0)],
)
def test_chain_at_rest_is_the_lumped_static_equilibrium_in_the_air(segments, span, rise, length):
    """No ground: the two-unknown statics against the lumped model's rootfinder on all
    2 (Ns - 1) node coordinates."""
    tp = TetherParams(ground_z=None)
    _, fa, fe = static_nodes(span, rise, length, tp, segments)
    z, fa_q, fe_q, _ = planar_forces(TetherAtRest(tp, segments), span, rise, length,
                                     sw=Switching("exact"))  # fmt: skip
    assert z.size == 2
    assert np.allclose(fa_q, fa, rtol=1e-6, atol=1e-8)
    assert np.allclose(fe_q, fe, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize("span, rise, length", [(10.0, -10.0, 14.6), (35.0, -20.0, 41.5),
                                                (25.0, -5.0, 27.0)])  # fmt: skip
def test_hanging_below_an_elevated_base_matches_the_elastic_catenary(span, rise, length):
    """SPEC §4: the base 30 m up, the drone below it; the tether hangs below the base (its
    lowest point below both ends for the slack cases) but clears the ground. The 51-segment
    chain at rest against the continuous elastic catenary: sag and end forces within 1 %."""
    tp = TetherParams()  # ground at z = 0
    w = tp.rho * tp.g
    cat = elastic_catenary(span, rise, length, w, tp.effective_EA(51))
    q = TetherAtRest(tp, 51)
    z, fa, fe, clear = planar_forces(q, span, rise, length, anchor_z=30.0)
    assert z[2] == pytest.approx(0.0, abs=1e-6)  # nothing lies on the ground
    c = q.shape_at_rest(span, rise, length, 30.0)
    sag = float(np.max(rise * c.x / span - c.y))
    assert sag == pytest.approx(cat.sag, rel=0.01)
    assert np.linalg.norm(fa - cat.f_start) <= 0.01 * np.linalg.norm(cat.f_start)
    assert np.linalg.norm(fe - cat.f_end) <= 0.01 * np.linalg.norm(cat.f_end)
    # the clearance is the lowest node's height above the ground
    assert clear == pytest.approx(30.0 + c.y[1:-1].min(), abs=0.05)


@pytest.mark.parametrize(
    "span, rise, length, anchor_z",
    [
        (30.0, 10.0, 33.0, 0.0),  # ground station: lies from the base, rises to the drone
        (35.0, 10.0, 38.0, 0.0),
        (35.0, -20.0, 60.0, 30.0),  # elevated base: hangs down, lies on the ground, rises
        (20.0, 10.0, 70.0, 30.0),  # touches down near the lowest point
    ],
)
def test_on_the_ground_matches_the_lumped_chain_with_contact(span, rise, length, anchor_z):
    """Where the free catenary would dip below the ground, the chain at rest lies on it for
    Lg (complementarity: Lg > 0 only where the lowest node is at the ground); the 51-segment
    lumped chain at rest with its ground contact agrees: end forces within 1 %."""
    tp = TetherParams()
    q = TetherAtRest(tp, 51)
    c = q.shape_at_rest(span, rise, length, anchor_z)
    xi, fa, fe = static_nodes(span, rise, length, tp, 51, anchor_z, (c.x[1:-1], c.y[1:-1]))
    z, fa_q, fe_q, clear = planar_forces(q, span, rise, length, anchor_z)
    lowest = anchor_z + c.y[1:-1].min()
    assert (z[2] > 0.5) == (lowest < 0.05)  # lying where it reaches the ground
    assert lowest == pytest.approx(anchor_z + xi[2::4].min(), abs=0.05)
    assert np.linalg.norm(fe_q - fe) <= 0.01 * np.linalg.norm(fe)
    assert abs(fa_q[0] - fa[0]) <= 0.01 * abs(fa[0])
    assert abs(fa_q[1] - fa[1]) <= 0.01 * np.linalg.norm(fa) + 0.2  # the half node at the base
    assert clear < 0.1 if z[2] > 0.5 else clear > 0.5


def test_a_tether_that_reaches_the_ground_violates_the_clearance_and_one_in_the_air_does_not():
    """SPEC §3.4 [R]: the lowest point beyond 2 m from the base at least 1 m above the ground.
    A ground-station tether rising from its anchor is lowest at 2 m out: there the clearance is
    the continuous elastic catenary's height (interpolated on 2000 material points), for a
    chain of 51 segments and one of 10 (whose nodes lie metres apart); one lying on the ground
    is at 0."""
    tp = TetherParams()
    span, rise, L = 20.0, 20.0, 28.4
    for n in (51, 10):
        q = TetherAtRest(tp, n)
        _, _, _, steep = planar_forces(q, span, rise, L)
        cat = elastic_catenary(span, rise, L, q.w, q.EA)
        x, y = cat.points(np.linspace(0.0, L, 2000))
        assert steep == pytest.approx(np.interp(tp.clearance_radius, x, y), abs=0.02)
        assert 1.0 < steep < 2.0  # below the straight line's 2 m: the tether sags
    _, _, _, lying = planar_forces(TetherAtRest(tp, 51), 30.0, 10.0, 33.0)
    assert lying < 0.1
