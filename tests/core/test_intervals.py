"""Interval enclosures of SX Functions: exact on monotone pieces, conservative elsewhere, and
containing every sampled value of the suspension's derived quantities."""

import casadi as ca
import numpy as np
import pytest

from codesign_ocp.intervals import output_ranges
from codesign_ocp.models.suspension_problem import build_problem

INF = np.inf


def ranges(expr_of, lo, hi):
    x = ca.SX.sym("x", len(lo))
    f = ca.Function("f", [x], [expr_of(x)])
    return output_ranges(f, [np.array(lo, float)], [np.array(hi, float)])


@pytest.mark.parametrize(
    "expr_of, lo, hi, want",
    [
        (lambda x: 1 / x[0], [2.0], [4.0], (0.25, 0.5)),
        (lambda x: x[0] ** 2, [-1.0], [2.0], (0.0, 4.0)),
        (lambda x: x[0] ** 3, [0.5], [2.0], (0.125, 8.0)),
        (lambda x: x[0] ** -2, [2.0], [4.0], (1 / 16, 0.25)),
        (lambda x: ca.sqrt(x[0]) - x[1], [4.0, 1.0], [9.0, 2.0], (0.0, 2.0)),
        (lambda x: x[0] * x[1], [-1.0, 0.0], [2.0, 3.0], (-3.0, 6.0)),
        (lambda x: 3 * x[0] / x[1], [1.0, 1.0], [INF, 2.0], (1.5, INF)),
        (lambda x: ca.exp(-x[0]), [0.0], [INF], (0.0, 1.0)),
        (lambda x: ca.fabs(x[0]), [-3.0], [2.0], (0.0, 3.0)),
        (lambda x: x[0] ** 1.5, [1.0], [4.0], (1.0, 8.0)),
    ],
)
def test_enclosures_of_monotone_pieces_are_exact(expr_of, lo, hi, want):
    got = ranges(expr_of, lo, hi)
    assert (got[0][0], got[1][0]) == pytest.approx(want)


def test_what_it_cannot_bound_is_unbounded():
    assert ranges(lambda x: 1 / x[0], [-1.0], [1.0]) == (-INF, INF)  # division by [-1, 1]
    assert ranges(lambda x: ca.floor(x[0]), [0.0], [1.0]) == (-INF, INF)  # not implemented
    assert ranges(lambda x: 0 * x[0] + x[1], [-INF, 1.0], [INF, 2.0]) == (1.0, 2.0)
    table = ca.interpolant("table", "linear", [[0.0, 1.0, 2.0]], [0.0, 1.0, 4.0])
    assert ranges(lambda x: table(x[0]), [0.0], [2.0]) == (-INF, INF)  # a call node
    # if_else(c, a, b) = if_else_zero(c, a) + if_else_zero(!c, b): hull of a and 0 plus b's
    assert ranges(lambda x: ca.if_else(x[0] > 1, x[1], 2.0), [0.0, 1.0], [2.0, 3.0]) == (0, 5)
    # x^3 = x * x^2 in CasADi: [-1, 2] * [0, 4], wider than [-1, 8] but containing it
    assert ranges(lambda x: x[0] ** 3, [-1.0], [2.0]) == (-4.0, 8.0)


def test_enclosure_contains_the_suspension_derived_quantities():
    pb = build_problem()
    f = pb.derived_function()
    lb = np.array([v.lb for v in pb.designs])
    ub = np.array([v.ub for v in pb.designs])
    n_p = f.nnz_in(1)
    lo, hi = output_ranges(f, [lb, np.full(n_p, -INF)], [ub, np.full(n_p, INF)])
    X = lb[:, None] + (ub - lb)[:, None] * np.random.default_rng(0).random((lb.size, 5000))
    V = np.array(f.map(X.shape[1])(X, np.zeros((n_p, X.shape[1]))))
    assert np.all(lo[:, None] <= V) and np.all(V <= hi[:, None])
    # the damper limits are positive over the whole design box, and not loosely so
    names = [v.name for v in pb.of_kind("derived")]
    k = names.index("damper_pressure")
    assert 0 < lo[k] <= V[k].min() < 1.1 * lo[k]
