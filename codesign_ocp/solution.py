"""The result of a solve: design by name, trajectories, cost terms, status and diagnostics."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import ProblemError
from .transcription.controls import ControlProfile

if TYPE_CHECKING:
    from .nlp import ScenarioLayout, TranscribedNLP


@dataclass
class ScenarioTrajectory:
    """One scenario's solution: grid; states, algebraics and controls at the grid points;
    interior values; the algebraics at every point column (`Z` at times `t_points`); each
    control's NLP values as a `ControlProfile` (its value at any time)."""

    name: str
    t: np.ndarray
    tf: float
    states: dict[str, np.ndarray]
    #: at the grid points t: the value the NLP sees there (a held input: the value held from
    #: there on, the last one repeated at tf)
    controls: dict[str, np.ndarray]
    X: np.ndarray
    Xc: np.ndarray
    U: np.ndarray  # (nu, N + 1): the controls at the grid points
    algebraics: dict[str, np.ndarray] = field(default_factory=dict)  # at the grid points t
    Z: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    t_points: np.ndarray = field(default_factory=lambda: np.zeros(0))
    profiles: dict[str, ControlProfile] = field(default_factory=dict)

    @property
    def held(self) -> list[str]:
        """Names of the controls held constant over each interval."""
        return [n for n, p in self.profiles.items() if p.control.kind == "constant"]


class Solution:
    """What a solve found; `to_dict()` is what result files hold."""

    def __init__(
        self,
        nlp: TranscribedNLP,
        w: np.ndarray,
        stats: dict,
        p: np.ndarray,
        lbw: np.ndarray,
        ubw: np.ndarray,
        lbg: np.ndarray,
        ubg: np.ndarray,
        lam_x: np.ndarray,
        lam_g: np.ndarray,
        time_build_s: float,
        time_solve_s: float,
        dropped_rows: np.ndarray | None = None,
        interrupted: bool = False,
    ) -> None:
        self._args = {
            "w": w,
            "stats": stats,
            "p": p,
            "lbw": lbw,
            "ubw": ubw,
            "lbg": lbg,
            "ubg": ubg,
            "lam_x": lam_x,
            "lam_g": lam_g,
            "time_build_s": time_build_s,
            "time_solve_s": time_solve_s,
            "dropped_rows": dropped_rows,
            "interrupted": interrupted,
        }
        self.nlp, self.w, self.stats, self.p = nlp, w, stats, p
        self.lbw, self.ubw, self.lbg, self.ubg = lbw, ubw, lbg, ubg
        self.lam_x, self.lam_g = lam_x, lam_g
        self.time_build_s, self.time_solve_s = time_build_s, time_solve_s
        self.dropped_rows = np.zeros(0, int) if dropped_rows is None else dropped_rows
        self.interrupted = interrupted
        self.status: str = str(stats.get("return_status", "unknown"))
        self.success: bool = bool(stats.get("success", False)) and not interrupted
        self.iterations: int = int(stats.get("iter_count", 0) or 0)
        vals = nlp.unpack(w)
        self.design: dict[str, float] = {
            v.name: float(x) for v, x in zip(nlp.designs, vals["design"])
        }
        self.scenarios: dict[str, ScenarioTrajectory] = {}
        for lay in nlp.layouts:
            v = vals["scenarios"][lay.scenario.name]
            profiles = {
                c.name: ControlProfile(v["t"], cg, v["U"][j])
                for j, (c, cg) in enumerate(zip(nlp.controls, lay.control_grids))
            }
            U = np.vstack([p(v["t"]) for p in profiles.values()]) if profiles else np.zeros((0, 0))
            Zg = v["Z"][:, lay.points.grid_cols]
            self.scenarios[lay.scenario.name] = ScenarioTrajectory(
                lay.scenario.name,
                v["t"],
                v["tf"],
                {s.name: v["X"][i] for i, s in enumerate(nlp.states)},
                {c.name: U[j] for j, c in enumerate(nlp.controls)},
                v["X"],
                v["Xc"],
                U,
                {z.name: Zg[i] for i, z in enumerate(nlp.algebraics)},
                v["Z"],
                nlp.point_times(lay, v["tf"]),
                profiles,
            )
        terms = nlp.term_function(w, p)
        terms = [terms] if not isinstance(terms, (list, tuple)) else terms
        names = [c.name for c in nlp.lagrange_terms] + [c.name for c in nlp.mayer_terms]
        self.objective_terms: dict[str, dict[str, float]] = {}
        self.objective = 0.0
        for lay, tv in zip(nlp.layouts, terms):
            tv = np.array(tv).ravel()
            sc = lay.scenario
            applies = [c.applies(sc.name) for c in nlp.lagrange_terms + nlp.mayer_terms]
            self.objective_terms[sc.name] = {
                n: float(x) for n, x, a in zip(names, tv, applies) if a
            }
            self.objective += sc.weight * float(tv.sum())
        self._g = np.array(nlp.g_function()(w, p)).ravel()

    # ---- trajectories ------------------------------------------------------------------
    def payload(self) -> dict:
        """What rebuilds this Solution on another copy of the same NLP (plain arrays and
        dicts, picklable: for a solve made in another process)."""
        return dict(self._args)

    @classmethod
    def from_payload(cls, nlp: TranscribedNLP, payload: dict) -> Solution:
        """A Solution rebuilt from `payload()` on a copy of the same NLP."""
        return cls(nlp, **payload)

    def _layout(self, scenario: str) -> ScenarioLayout:
        for lay in self.nlp.layouts:
            if lay.scenario.name == scenario:
                return lay
        raise KeyError(f"no scenario {scenario!r}")

    def interpolate(self, scenario: str, t: np.ndarray) -> np.ndarray:
        """States (nx, *t.shape) at times t, by the scheme's own polynomial inside each interval."""
        tr = self.scenarios[scenario]
        nlp = self.nlp
        t = np.asarray(t, float)
        shape = t.shape
        t = t.ravel()
        grid = tr.t
        k = np.clip(np.searchsorted(grid, t, side="right") - 1, 0, len(grid) - 2)
        out = np.zeros((nlp.nx, t.size))
        d = self.design_array()
        pvec = self.nlp.model_parameters(d, self._scenario_params(scenario))
        lay = self._layout(scenario)
        data = nlp.sample_data(lay.scenario, grid) if nlp.nw else np.zeros((0, grid.size))
        ends = nlp.interval_end_columns(lay)
        for kk in np.unique(k):
            sel = k == kk
            h = grid[kk + 1] - grid[kk]
            ends_u = [p.on_interval(kk, [0.0, 1.0]) for p in tr.profiles.values()]
            u0, u1 = np.array(ends_u).reshape(-1, 2).T
            z0, z1 = tr.Z[:, ends[kk, 0]], tr.Z[:, ends[kk, 1]]
            f0 = np.array(nlp.f(tr.X[:, kk], z0, u0, d, pvec, data[:, kk], grid[kk])).ravel()
            f1 = np.array(
                nlp.f(tr.X[:, kk + 1], z1, u1, d, pvec, data[:, kk + 1], grid[kk + 1])
            ).ravel()
            s = (t[sel] - grid[kk]) / h
            out[:, sel] = nlp.transcription.interpolate(
                s, h, tr.X[:, kk], tr.X[:, kk + 1], tr.Xc[:, :, kk], f0, f1
            )
        return out.reshape((nlp.nx, *shape))

    def _scenario_name(self, scenario: str | None) -> str:
        if scenario is None:
            if len(self.scenarios) != 1:
                raise ProblemError(
                    "this solution has scenarios " + ", ".join(self.scenarios) + ": name one"
                )
            return next(iter(self.scenarios))
        if scenario not in self.scenarios:
            raise ProblemError(f"no scenario {scenario!r} (scenarios: {', '.join(self.scenarios)})")
        return scenario

    def trajectory(self, name: str, t: np.ndarray, scenario: str | None = None) -> np.ndarray:
        """A state, algebraic or control at times t, as the NLP represents it: states by the
        scheme's polynomial in each interval, controls by their parameterization, algebraics
        linear between their points."""
        sc = self._scenario_name(scenario)
        nlp = self.nlp
        t = np.asarray(t, float)
        states = [v.name for v in nlp.states]
        if name in states:
            return self.interpolate(sc, t)[states.index(name)]
        if name in self.scenarios[sc].profiles:
            return np.asarray(self.control(sc, name, t), float)
        if name in [z.name for z in nlp.algebraics]:
            return self.algebraic(sc, name, t)
        raise ProblemError(f"{name!r} is not a state, algebraic or control of this problem")

    def to_dataframe(self, scenario: str | None = None):
        """The grid trajectories (time, states, algebraics, controls) as a pandas DataFrame,
        one scenario or all of them (with a `scenario` column). Needs pandas
        (`pip install 'codesign_ocp[dataframe]'`)."""
        try:
            import pandas as pd
        except ImportError:
            raise ProblemError(
                "to_dataframe needs pandas: pip install 'codesign_ocp[dataframe]'"
            ) from None
        names = [self._scenario_name(scenario)] if scenario is not None else list(self.scenarios)
        frames = []
        for n in names:
            tr = self.scenarios[n]
            cols = {"time": tr.t, **tr.states, **tr.algebraics, **tr.controls}
            df = pd.DataFrame(cols)
            if scenario is None and len(names) > 1:
                df.insert(0, "scenario", n)
            frames.append(df)
        return frames[0] if len(frames) == 1 else pd.concat(frames, ignore_index=True)

    def plot(self, scenario: str | None = None, path: str | Path | None = None):
        """The trajectory figure of one scenario (or a list, one per scenario), as the run
        folder's plots; with `path`, saved there as PNG (one scenario) and the path returned."""
        from .report import plots
        from .report.run_folder import solution_trajectories

        trajs = solution_trajectories(self)
        names = [self._scenario_name(scenario)] if scenario is not None else list(trajs)
        if path is not None:
            if len(names) != 1:
                raise ProblemError("plot(path=...): name the scenario to save")
            return plots.trajectories(path, names[0], trajs[names[0]])
        figs = [plots.trajectory_figure(n, trajs[n]) for n in names]
        return figs[0] if len(figs) == 1 else figs

    def control(self, scenario: str, name: str, t: np.ndarray) -> np.ndarray:
        """A control at times t, as the NLP parameterizes it (held, linear or polynomial)."""
        return self.scenarios[scenario].profiles[name](t)

    def control_profiles(self, scenario: str) -> dict[str, ControlProfile]:
        """Every control of a scenario as `simulate(controls=...)` re-simulates it exactly."""
        return dict(self.scenarios[scenario].profiles)

    def algebraic(self, scenario: str, which: int | str, t: np.ndarray) -> np.ndarray:
        """An algebraic variable at times t, linear between its point columns."""
        tr = self.scenarios[scenario]
        i = which if isinstance(which, int) else [z.name for z in self.nlp.algebraics].index(which)
        order = np.argsort(tr.t_points, kind="stable")
        return np.interp(np.asarray(t, float), tr.t_points[order], tr.Z[i, order])

    def design_array(self) -> np.ndarray:
        """Design values in declaration order."""
        return np.array([self.design[v.name] for v in self.nlp.designs], float)

    def _scenario_params(self, scenario: str) -> np.ndarray:
        i = self._layout(scenario).index
        n = self.nlp.np_
        return self.p[n * (1 + i) : n * (2 + i)]

    def parameters(self, scenario: str) -> dict[str, float]:
        """The NLP parameter values of a scenario by name."""
        return {v.name: float(x) for v, x in zip(self.nlp.params, self._scenario_params(scenario))}

    def guess_source(self) -> dict:
        """This solution as an initial guess for another NLP of the same problem (any grid)."""
        src: dict[str, Any] = {"__design__": dict(self.design)}
        for name, tr in self.scenarios.items():
            entry: dict[str, Any] = {"tf": tr.tf}
            for i, s in enumerate(self.nlp.states):
                entry[s.name] = lambda tt, i=i, name=name: self.interpolate(name, tt)[i]
            for c in self.nlp.controls:
                entry[c.name] = tr.profiles[c.name]
            for i, z in enumerate(self.nlp.algebraics):
                entry[z.name] = lambda tt, i=i, tr=tr: self.algebraic(tr.name, i, tt)
            src[name] = entry
        return src

    # ---- diagnostics -------------------------------------------------------------------
    def violations(self) -> np.ndarray:
        """Physical constraint violation of each row (0 where satisfied or dropped)."""
        g = self._g
        v = np.maximum(np.maximum(self.lbg - g, g - self.ubg), 0.0)
        v = np.where(np.isnan(v), np.inf, v)
        v[self.dropped_rows] = 0.0
        return v * self.nlp.g_scale

    def max_violation_by_group(self) -> dict[str, float]:
        """Largest physical violation per constraint block."""
        v = self.violations()
        G = self.nlp.constraints
        return {name: float(v[G.block_indices(name)].max(initial=0.0)) for name in G.block_names()}

    @property
    def max_violation(self) -> float:
        """Largest physical constraint violation."""
        v = self.violations()
        return float(v.max(initial=0.0))

    def worst_violations(self, k: int = 10, tol: float = 0.0) -> list[dict]:
        """The k largest constraint violations, each named (group, component, scenario, time)."""
        v = self.violations()
        order = np.argsort(-v)[:k]
        return [
            {
                **self.nlp.constraints.entry(int(i)),
                "index": int(i),
                "violation": float(v[i]),
                "name": self.nlp.constraints.name(int(i)),
            }
            for i in order
            if v[i] > tol
        ]

    def designs_at_bounds(self, rel_tol: float = 1e-6) -> list[dict]:
        """Design variables at a bound (within rel_tol of its range)."""
        out = []
        for k, i in enumerate(self.nlp.design_perm):
            v = self.nlp.designs[i]
            x = self.design[v.name]
            span = max(abs(v.ub - v.lb), 1.0) if math.isfinite(v.ub - v.lb) else max(abs(x), 1.0)
            lo, hi = self.lbw[k] * self.nlp.d_scale[i], self.ubw[k] * self.nlp.d_scale[i]
            if lo == hi:
                continue
            for side, b in (("lower", lo), ("upper", hi)):
                if math.isfinite(b) and abs(x - b) <= rel_tol * span:
                    out.append({"name": v.name, "group": v.group, "bound": side, "value": x})
        return out

    def to_dict(self) -> dict:
        """What result files hold (summary.json's solution part)."""
        return {
            "problem": self.nlp.problem.name,
            "status": self.status,
            "success": self.success,
            "interrupted": self.interrupted,
            "objective": self.objective,
            "objective_terms": self.objective_terms,
            "design": self.design,
            "iterations": self.iterations,
            "time_build_s": self.time_build_s,
            "time_solve_s": self.time_solve_s,
            "transcription": repr(self.nlp.transcription),
            "derivatives": self.stats.get("derivatives", "casadi"),
            "final_times": {n: tr.tf for n, tr in self.scenarios.items()},
            "max_violation": self.max_violation,
            "max_violation_by_group": self.max_violation_by_group(),
            "worst_violations": [] if self.success else self.worst_violations(10),
            "designs_at_bounds": self.designs_at_bounds(),
            "dropped_constraints": [self.nlp.constraints.name(int(i)) for i in self.dropped_rows],
        }

    def __repr__(self) -> str:
        return (
            f"Solution({self.status}, J={self.objective:.6g}, iter={self.iterations}, "
            f"design={self.design})"
        )
