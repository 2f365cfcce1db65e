"""Measured convergence order of each scheme in the objective on a smooth problem."""

import numpy as np
import pytest
from scipy.integrate import quad

from codesign_ocp import examples
from codesign_ocp.nlp import TranscribedNLP
from codesign_ocp.solver import Solver

T = 10.0
EXACT = quad(lambda t: np.exp(2 * np.sin(t)), 0, T, epsabs=1e-13, epsrel=1e-13, limit=400)[0]

CASES = [
    ("trapezoidal", 0, 2, (20, 40, 80)),
    ("hermite_simpson", 0, 4, (20, 40, 80)),
    ("radau", 1, 1, (160, 320, 640)),
    ("radau", 2, 3, (20, 40, 80)),
    ("radau", 3, 5, (20, 40, 80)),
    ("legendre", 1, 2, (20, 40, 80)),
    ("legendre", 2, 4, (20, 40, 80)),
    ("legendre", 3, 6, (20, 40, 80)),
]


@pytest.mark.parametrize("scheme,degree,order,grids", CASES)
def test_objective_order(scheme, degree, order, grids):
    errors = []
    for n in grids:
        nlp = TranscribedNLP(examples.smooth_quadrature(N=n, T=T), scheme, degree or 3)
        assert nlp.transcription.order == order
        sol = Solver(nlp).solve()
        assert sol.success
        errors.append(abs(sol.objective - EXACT))
    measured = np.log2(errors[-2] / errors[-1])
    assert measured == pytest.approx(order, abs=0.5), errors
