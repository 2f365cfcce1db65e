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
    """step(x0, z0, u, d, p, w, t0, h) -> (x1, xc, z, residual): the interval's defects and its
    algebraic equations at the evaluation points solved together by Newton (z0: start)."""
    F, tr = nlp.interval, nlp.transcription
    nx, nc, nz = nlp.nx, tr.n_interior, nlp.nz
    taus, itaus = np.asarray(tr.data_taus), np.asarray(tr.interior_taus)
    nt = len(taus)
    v = ca.SX.sym("v", nx * (nc + 1) + nz * nt)
    args = [ca.SX.sym(F.name_in(i), F.sparsity_in(i)) for i in range(F.n_in())]
    x0, z0, u, d, p, w, t0, h = args[0], args[3], *args[4:]
    x1 = v[:nx]
    xc = ca.reshape(v[nx : nx * (nc + 1)], nx, nc)
    z = ca.reshape(v[nx * (nc + 1) :], nz, nt)
    eqs = [F(x0, x1, xc, z, u, d, p, w, t0, h)[0]]
    for j, tau in enumerate(taus):
        inner = np.nonzero(np.isclose(itaus, tau, rtol=0, atol=1e-12))[0]
        x = xc[:, int(inner[0])] if inner.size else (x0 if tau == 0.0 else x1)
        eqs.append(nlp.g_alg(x, z[:, j], u[:, j], d, p, w[:, j], t0 + tau * h))
    res = ca.vertcat(*eqs)
    given = [x0, u, d, p, w, t0, h]
    prm = ca.vertcat(*[ca.vec(a) for a in given])
    G = ca.Function("G", [v, prm], [res])
    rf = ca.rootfinder("rf", "newton", G, {"abstol": 1e-12, "max_iter": 50, "error_on_fail": False})
    vs = rf(ca.vertcat(ca.repmat(x0, nc + 1, 1), ca.vec(z0)), prm)
    ok = ca.Function("ok", [v, prm], [ca.norm_inf(res)])
    return ca.Function(
        "step",
        [x0, z0, *given[1:]],
        [
            vs[:nx],
            ca.reshape(vs[nx : nx * (nc + 1)], nx, nc),
            ca.reshape(vs[nx * (nc + 1) :], nz, nt),
            ok(vs, prm),
        ],
    )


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
    (t, v) or callable, at each control value's time (default: initial values); x0: per
    scenario the initial states (default: the scenario's `initial`, then the declared initial
    values). Algebraics are solved with the states of each step (Newton from their guesses).
    Raises SolveError naming the scenario and time where a step's Newton solve fails.
    """
    step = _step_function(nlp)
    start = nlp.problem.initial_design()
    dvec = np.array([start[v.name] for v in nlp.designs], float)
    names = [v.name for v in nlp.designs]
    for n, v in (design or {}).items():
        dvec[names.index(n)] = float(v)
    pvec = nlp.parameter_vector(dict(parameters or {}))
    taus = np.asarray(nlp.transcription.data_taus)
    nt = len(taus)
    scen = {}
    for lay in nlp.layouts:
        sc = lay.scenario
        tf = sc.tf
        grid = lay.grid(tf)
        U_values = []
        for c, cg in zip(nlp.controls, lay.control_grids):
            tb = sc.t0 + (tf - sc.t0) * cg.value_times(lay.cum)
            U_values.append(
                evaluate_source((controls or {}).get(c.name, c.init), tb, f"controls {c.name!r}")
            )
        U_eval = nlp.control_values_at(lay, U_values, [(k, t) for k in range(lay.N) for t in taus])
        xinit = np.array([sc.initial.get(v.name, v.init) for v in nlp.states], float)
        for n, v in ((x0 or {}).get(sc.name) or {}).items():
            xinit[[s.name for s in nlp.states].index(n)] = float(v)
        W = nlp.data_matrix(lay)
        params = pvec[nlp.np_ * (1 + lay.index) : nlp.np_ * (2 + lay.index)]
        ps = nlp.model_parameters(dvec, params)
        tz = nlp.point_times(lay, tf)
        Z = (
            np.vstack(
                [
                    evaluate_source(sc.guess.get(z.name, z.init), tz, f"guess {z.name!r}")
                    for z in nlp.algebraics
                ]
            )
            if nlp.nz
            else np.zeros((0, lay.points.n))
        )
        X = np.zeros((nlp.nx, lay.N + 1))
        Xc = np.zeros((nlp.nx, nlp.transcription.n_interior, lay.N))
        X[:, 0] = xinit
        h = np.diff(grid)
        for k in range(lay.N):
            cols = lay.points.eval_cols[k]
            x1, xc, z, res = step(
                X[:, k],
                Z[:, cols],
                U_eval[:, k * nt : (k + 1) * nt],
                dvec,
                ps,
                W[:, k * nt : (k + 1) * nt],
                grid[k],
                h[k],
            )
            if not float(res) <= tol:
                raise SolveError(
                    f"step-by-step guess: Newton failed at t = {grid[k]:.6g} s in "
                    f"scenario {sc.name} (residual {float(res):.3g})"
                )
            X[:, k + 1] = np.array(x1).ravel()
            Xc[:, :, k] = np.array(xc)
            Z[:, cols] = np.array(z)
        Z = nlp.consistent_algebraics(lay, X, Xc, U_values, Z, dvec, params)
        scen[sc.name] = {"tf": tf, "X": X, "Xc": Xc, "U": U_values, "Z": Z}
    return np.clip(nlp.pack(dvec, scen), nlp.lbw, nlp.ubw)
