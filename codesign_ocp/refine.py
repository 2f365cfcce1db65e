"""Mesh refinement: an error estimate per interval, and rounds of solves on split intervals.

The estimate of an interval is the difference between the NLP's state at its end and an
accurate integration (CVODES / IDAS, tight tolerances) of the interval from the NLP's state at
its start with the NLP's own controls (`ControlProfile`, followed exactly): the local error of
the transcription there, relative to 1 + the largest magnitude of each state (as GPOPS-II
measures it). Intervals whose estimate exceeds `tol` are split into m equal parts, m from the
scheme's order (local error ~ h^(order + 1)), 2 <= m <= `max_split`; each round is a new NLP on
the new mesh, started from the last round's solution (states, controls, algebraics and design
interpolated). It stops when every interval meets `tol`, after `max_rounds` rounds, or when a
round's solve fails (reported).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from .errors import ProblemError
from .problem import Problem
from .simulation import control_nodes, step_integrator
from .solution import Solution


def interval_errors(sol: Solution, scenario: str, rtol: float = 1e-10) -> np.ndarray:
    """Estimated relative error of each interval of a scenario (see the module docstring); inf
    where the integration of an interval fails."""
    nlp = sol.nlp
    pb = nlp.problem
    lay = sol._layout(scenario)
    sc = lay.scenario
    tr = sol.scenarios[scenario]
    profiles = list(tr.profiles.values())
    K = max([p.degree + 1 for p in profiles], default=1)
    step, _, _ = step_integrator(
        pb, sc, tr.tf, pb.rhs(), pb.residuals(), ca.SX(0, 1), K, rtol=rtol, atol=1e-3 * rtol
    )
    N, grid = lay.N, tr.t
    s = control_nodes(K)
    U = np.zeros((nlp.nu * K, N))
    for k in range(N):
        U[:, k] = (
            np.vstack([p.on_interval(k, s) for p in profiles]).ravel(order="F")
            if (profiles)
            else np.zeros(0)
        )
    d = sol.design_array()
    pm = np.concatenate([d, nlp.model_parameters(d, sol._scenario_params(scenario))])
    P = np.vstack([U, np.repeat(pm[:, None], N, axis=1), grid[None, :-1], np.diff(grid)[None, :]])
    args = {"x0": tr.X[:, :-1], "p": P}
    if nlp.nz:
        args["z0"] = tr.Z[:, nlp.interval_end_columns(lay)[:, 0]]
    try:
        xf = np.array(step.map(N)(**args)["xf"])
    except RuntimeError:  # one interval failed: find it, the others still count
        xf = np.full((nlp.nx, N), np.nan)
        for k in range(N):
            one = {key: np.asarray(v)[:, k] for key, v in args.items()}
            try:
                xf[:, k] = np.array(step(**one)["xf"]).ravel()
            except RuntimeError:
                pass
    scale = 1.0 + np.abs(tr.X).max(axis=1)
    err = (np.abs(xf - tr.X[:, 1:]) / scale[:, None]).max(axis=0)
    return np.where(np.isfinite(err), err, np.inf)


def split_mesh(
    fractions: np.ndarray, errors: np.ndarray, tol: float, order: int, max_split: int = 4
) -> np.ndarray:
    """Relative interval widths after splitting every interval whose error exceeds tol."""
    out = []
    for w, e in zip(fractions, errors):
        if e > tol:
            m = math.ceil((e / tol) ** (1.0 / (order + 1))) if math.isfinite(e) else max_split
            m = int(min(max(m, 2), max_split))
            out += [w / m] * m
        else:
            out.append(w)
    return np.array(out)


@dataclass
class RefineRound:
    """One round: the mesh it solved on, what it found and the errors on that mesh."""

    round: int
    intervals: dict[str, int]
    max_error: float
    objective: float
    status: str
    success: bool
    iterations: int
    time_build_s: float
    time_solve_s: float
    time_estimate_s: float

    def to_dict(self) -> dict:
        """Plain values for summary.json."""
        return dataclasses.asdict(self)


@dataclass
class Refinement:
    """Every round of a refinement, the final solution and its mesh."""

    solution: Solution
    rounds: list[RefineRound]
    tol: float
    converged: bool
    meshes: dict[str, np.ndarray] = field(default_factory=dict)  # final grid times

    def to_dict(self) -> dict:
        """Plain values for summary.json."""
        return {
            "tol": self.tol,
            "converged": self.converged,
            "rounds": [r.to_dict() for r in self.rounds],
            "final_intervals": self.rounds[-1].intervals if self.rounds else {},
        }


def on_mesh(problem: Problem, meshes: dict[str, np.ndarray]) -> Problem:
    """The same problem with each scenario on its mesh (relative widths)."""
    out = copy.copy(problem)
    out.scenarios = [
        dataclasses.replace(sc, N=len(meshes[sc.name]), mesh=np.asarray(meshes[sc.name]))
        for sc in problem.scenarios
    ]
    return out


def refine(
    problem: Problem,
    transcription: dict,
    solver_options: dict,
    tol: float = 1e-6,
    max_rounds: int = 5,
    max_split: int = 4,
    guess: Any = None,
    expand: bool = False,
    callback=None,
    first: Solution | None = None,
    parameters: dict | None = None,
) -> Refinement:
    """Solve `problem`, then re-solve on refined meshes until every interval's estimated
    error is at most tol (see the module docstring). `callback(round)` after each round.
    `first`: a solution already solved on the problem's own mesh (another strategy's, say),
    taken as round 0 instead of solving it again; `parameters`: the NLP parameter values of
    every round's solve (a continuation's last sharpness, say)."""
    from .nlp import TranscribedNLP
    from .solver import Solver

    if not (math.isfinite(tol) and tol > 0):
        raise ProblemError(f"refine: tol must be a positive number, got {tol}")
    if int(max_rounds) != max_rounds or max_rounds < 1:
        raise ProblemError(f"refine: max_rounds must be a positive integer, got {max_rounds}")
    if int(max_split) != max_split or max_split < 2:
        raise ProblemError(f"refine: max_split must be an integer >= 2, got {max_split}")
    meshes = {sc.name: sc.interval_fractions() for sc in problem.scenarios}
    rounds: list[RefineRound] = []
    sol, previous = None, guess
    for r in range(int(max_rounds) + 1):
        if r == 0 and first is not None:
            sol, nlp = first, first.nlp
        else:
            nlp = TranscribedNLP(on_mesh(problem, meshes), **transcription)
            solver = Solver(nlp, solver_options, expand=expand)
            sol = solver.solve(guess=previous, parameters=parameters)
        t = time.perf_counter()
        errors = {n: interval_errors(sol, n) for n in meshes}
        t_est = time.perf_counter() - t
        worst = max((float(e.max(initial=0.0)) for e in errors.values()), default=0.0)
        rounds.append(
            RefineRound(
                r,
                {n: len(m) for n, m in meshes.items()},
                worst,
                sol.objective,
                sol.status,
                sol.success,
                sol.iterations,
                sol.time_build_s,
                sol.time_solve_s,
                t_est,
            )
        )
        if callback is not None:
            callback(rounds[-1])
        if not sol.success or worst <= tol or r == max_rounds:
            break
        order = nlp.transcription.order
        meshes = {n: split_mesh(meshes[n], errors[n], tol, order, max_split) for n in meshes}
        previous = sol
    assert sol is not None
    converged = sol.success and rounds[-1].max_error <= tol
    return Refinement(sol, rounds, tol, converged, {n: tr.t for n, tr in sol.scenarios.items()})
