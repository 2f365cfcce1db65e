"""Initial guesses made by solving the transcription's own equations interval by interval.

A trajectory simulated by an accurate integrator is not a solution of the collocation equations
of a coarse grid (for stiff models it can be far from it); stepping the scheme itself with a
Newton solve per interval gives a point that satisfies every defect, so IPOPT starts feasible.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np

from .errors import SolveError
from .nlp import TranscribedNLP, evaluate_source


def _step_function(nlp: TranscribedNLP) -> ca.Function:
    """step(x0, u, d, p, w, t0, h) -> (x1, xc): the interval's defects solved by Newton."""
    F = nlp.interval
    nx, nc = nlp.nx, nlp.transcription.n_interior
    z = ca.SX.sym("z", nx * (nc + 1))
    args = [ca.SX.sym(F.name_in(i), F.sparsity_in(i)) for i in range(F.n_in())]
    x0, rest = args[0], args[3:]
    x1, xc = z[:nx], ca.reshape(z[nx:], nx, nc)
    defect = F(x0, x1, xc, *rest)[0]
    prm = ca.vertcat(x0, *[ca.vec(a) for a in rest])
    G = ca.Function("G", [z, prm], [defect])
    rf = ca.rootfinder("rf", "newton", G, {"abstol": 1e-12, "max_iter": 50, "error_on_fail": False})
    zs = rf(ca.repmat(x0, nc + 1, 1), prm)
    ok = ca.Function("ok", [z, prm], [ca.norm_inf(defect)])
    return ca.Function("step", [x0, *rest], [zs[:nx], ca.reshape(zs[nx:], nx, nc), ok(zs, prm)])


def scheme_guess(
    nlp: TranscribedNLP,
    design: Mapping[str, float] | None = None,
    controls: Mapping[str, Any] | None = None,
    x0: Mapping[str, Mapping[str, float]] | None = None,
    parameters: Mapping[str, float] | None = None,
    tol: float = 1e-6,
) -> np.ndarray:
    """A scaled NLP start vector whose states satisfy the scheme's equations step by step.

    design: values by name (default: initial values); controls: per control a constant, table
    (t, v) or callable, held on each interval (default: initial values); x0: per scenario the
    initial states (default: the scenario's `initial`, then the declared initial values).
    Raises SolveError naming the scenario and time where a step's Newton solve fails.
    """
    step = _step_function(nlp)
    start = nlp.problem.initial_design()
    dvec = np.array([start[v.name] for v in nlp.designs], float)
    names = [v.name for v in nlp.designs]
    for n, v in (design or {}).items():
        dvec[names.index(n)] = float(v)
    pvec = nlp.parameter_vector(dict(parameters or {}))
    scen = {}
    for lay in nlp.layouts:
        sc = lay.scenario
        tf = sc.tf
        grid = lay.grid(tf)
        U_blocks = []
        for j, c in enumerate(nlp.controls):
            tb = grid[np.arange(lay.n_blocks[j]) * c.hold]
            U_blocks.append(
                evaluate_source((controls or {}).get(c.name, c.init), tb, f"controls {c.name!r}")
            )
        U = nlp.control_on_intervals(lay, U_blocks)
        xinit = np.array([sc.initial.get(v.name, v.init) for v in nlp.states], float)
        for n, v in ((x0 or {}).get(sc.name) or {}).items():
            xinit[[s.name for s in nlp.states].index(n)] = float(v)
        W = nlp.data_matrix(lay)
        nt = len(nlp.transcription.data_taus)
        ps = nlp.model_parameters(dvec, pvec[nlp.np_ * (1 + lay.index) : nlp.np_ * (2 + lay.index)])
        X = np.zeros((nlp.nx, lay.N + 1))
        Xc = np.zeros((nlp.nx, nlp.transcription.n_interior, lay.N))
        X[:, 0] = xinit
        h = np.diff(grid)
        for k in range(lay.N):
            x1, xc, res = step(
                X[:, k], U[:, k], dvec, ps, W[:, k * nt : (k + 1) * nt], grid[k], h[k]
            )
            if not float(res) <= tol:
                raise SolveError(
                    f"step-by-step guess: Newton failed at t = {grid[k]:.6g} s in "
                    f"scenario {sc.name} (residual {float(res):.3g})"
                )
            X[:, k + 1] = np.array(x1).ravel()
            Xc[:, :, k] = np.array(xc)
        scen[sc.name] = {"tf": tf, "X": X, "Xc": Xc, "U": U_blocks}
    return np.clip(nlp.pack(dvec, scen), nlp.lbw, nlp.ubw)
