"""Assembly of a `Problem` into one NLP by a transcription scheme.

Per scenario, the scheme's interval Function (SX inside) is mapped over the N intervals, the path
constraints over the N + 1 grid points; nothing is built element by element. Variables are scaled
(x = scale * x_scaled) and constraints divided by their scale, so IPOPT sees O(1) quantities.

Variable layout: [design variables | per scenario: final time (if free), grid states
(nx x N+1), interior states (nx x n_interior*N), controls (one row per control, held blocks)].
Constraint layout: per scenario [defects | path | boundary], then the design constraints.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .errors import ProblemError
from .naming import IndexTable
from .problem import Problem, Scenario, Variable
from .transcription import Transcription, make_transcription


def _vals(vs: list[Variable], attr: str) -> np.ndarray:
    return np.array([getattr(v, attr) for v in vs], dtype=float)


def evaluate_source(spec, t: np.ndarray, what: str) -> np.ndarray:
    """Values of a guess or data source at times t: a constant, a table (t, v) or a callable."""
    if callable(spec):
        out = np.asarray(spec(np.asarray(t)), dtype=float)
        out = np.broadcast_to(out, np.shape(t)) if out.ndim == 0 else out
    elif isinstance(spec, (tuple, list)) and len(spec) == 2 and np.ndim(spec[0]) == 1:
        tt, vv = np.asarray(spec[0], float), np.asarray(spec[1], float)
        if tt.shape != vv.shape or tt.size < 1:
            raise ProblemError(f"{what}: table times and values differ in length")
        if np.any(np.diff(tt) <= 0):
            raise ProblemError(f"{what}: table times must increase")
        out = np.interp(t, tt, vv)
    else:
        try:
            out = np.full(np.shape(t), float(spec))
        except (TypeError, ValueError):
            raise ProblemError(
                f"{what}: expected a number, a table (t, values) or a function"
            ) from None
    if out.shape != np.shape(t):
        raise ProblemError(f"{what}: gives shape {out.shape}, expected {np.shape(t)}")
    if not np.isfinite(out).all():
        raise ProblemError(f"{what}: gives non-finite values")
    return out


@dataclass
class ScenarioLayout:
    """Where one scenario's quantities sit in the NLP vectors, and its grid."""

    scenario: Scenario
    index: int
    tf: slice | None  # free final time variable
    X: slice
    Xc: slice
    U: list[slice]
    n_blocks: list[int]
    defects: slice
    path: slice
    boundary: slice
    path_names: list[str]
    boundary_names: list[str]
    fractions: np.ndarray  # interval widths / (tf - t0)
    cum: np.ndarray  # grid points as fractions of the horizon, N + 1

    @property
    def N(self) -> int:
        return self.scenario.N

    def grid(self, tf: float) -> np.ndarray:
        s = self.scenario
        return s.t0 + (tf - s.t0) * self.cum


class TranscribedNLP:
    """One NLP for all scenarios of a problem: symbolic parts, bounds, guess, names, scaling."""

    def __init__(
        self,
        problem: Problem,
        scheme: str | Transcription = "radau",
        degree: int = 3,
        path_at_interior: bool = False,
    ) -> None:
        t_start = time.perf_counter()
        problem.validate()
        self.problem = problem
        self.transcription = make_transcription(scheme, degree)
        self.path_at_interior = path_at_interior
        pb = problem
        self.states, self.controls = pb.states, pb.controls
        self.designs, self.params, self.data_inputs = pb.designs, pb.parameters, pb.data_inputs
        self.nx, self.nu, self.nd = len(self.states), len(self.controls), len(self.designs)
        self.np_, self.nw = len(self.params), len(self.data_inputs)
        self.x_scale = _vals(self.states, "scale")
        self.u_scale = _vals(self.controls, "scale")
        self.d_scale = _vals(self.designs, "scale")
        self._build_functions()
        self._assemble()
        self.time_build_s = time.perf_counter() - t_start

    # ---- symbolic model Functions -------------------------------------------------------
    def _build_functions(self) -> None:
        pb = self.problem
        x, u, d = pb.syms("state"), pb.syms("control"), pb.syms("design")
        p, w, t = pb.parameter_syms(), pb.syms("data"), pb.t
        self.derived = pb.derived_function()
        args, names = [x, u, d, p, w, t], ["x", "u", "d", "p", "w", "t"]
        self.f = ca.Function("f", args, [pb.rhs()], names, ["xdot"])
        self.lagrange_terms = [c for c in pb.costs if c.kind == "lagrange"]
        self.mayer_terms = [c for c in pb.costs if c.kind == "mayer"]
        L = (
            ca.vertcat(*[c.expr for c in self.lagrange_terms])
            if self.lagrange_terms
            else ca.SX(0, 1)
        )
        self.L = ca.Function("L", args, [L], names, ["integrand"])
        self.interval = self.transcription.interval_function(self.f, self.L)
        x0, xf = pb.boundary_syms()
        self._end_args = [x0, xf, d, p, pb.final_time]
        self._model_args = args

    def _applies(self, item, scenario: Scenario) -> bool:
        return item.scenarios is None or scenario.name in item.scenarios

    # ---- assembly -----------------------------------------------------------------------
    def _assemble(self) -> None:
        pb, tr = self.problem, self.transcription
        nx, nc = self.nx, tr.n_interior
        V, G = IndexTable(), IndexTable()
        w_parts, lbw, ubw, g_parts, lbg, ubg = [], [], [], [], [], []
        gsc: list[np.ndarray] = []  # the scale of each constraint row

        # design variables, group by group (a block name per group)
        D = ca.MX.sym("design", self.nd)
        self.design_slices: dict[str, np.ndarray] = {}
        order = []
        for grp in pb.design_groups:
            idx = [i for i, v in enumerate(self.designs) if v.group == grp]
            order += idx
            sl = V.add(f"design.{grp}", [self.designs[i].name for i in idx], None, np.nan, len(idx))
            self.design_slices[grp] = np.arange(sl.start, sl.stop)
        # reorder so that the design vector in the NLP follows the groups
        perm = np.array(order, dtype=int)
        Dvar = ca.MX.sym("design_by_group", self.nd)
        inv = np.argsort(perm)
        D = Dvar[inv.tolist()] if self.nd else ca.MX(0, 1)
        self.design_perm = perm  # NLP position k holds design variable perm[k]
        w_parts.append(Dvar)
        lbw.append(_vals(self.designs, "lb")[perm] / self.d_scale[perm])
        ubw.append(_vals(self.designs, "ub")[perm] / self.d_scale[perm])
        Dphys = D * ca.DM(self.d_scale) if self.nd else D

        # NLP parameters: fixed parameters (defaults, then one block per scenario), then each
        # scenario's data samples, so that neither needs a rebuild to change
        S = len(pb.scenarios)
        data_times = [self._data_times(sc) for sc in pb.scenarios]
        sizes = [self.np_ * (1 + S)] + [self.nw * t.size for t in data_times]
        offsets = np.concatenate([[0], np.cumsum(sizes)])
        P = ca.MX.sym("p", int(offsets[-1]))
        self.P = P
        self.layouts: list[ScenarioLayout] = []
        objective = 0
        term_values = []

        for si, sc in enumerate(pb.scenarios):
            N = sc.N
            Ps = P[self.np_ * (1 + si) : self.np_ * (2 + si)]
            Ps = ca.vertcat(Ps, self.derived(Dphys, Ps))  # derived quantities: once, not per node
            n_dt = data_times[si].size
            data_sl = slice(int(offsets[1 + si]), int(offsets[2 + si]))
            W_all = ca.reshape(P[data_sl], self.nw, n_dt) if self.nw else ca.MX(0, n_dt)
            n_int = len(tr.data_taus) * N
            frac = sc.interval_fractions()
            cum = np.concatenate([[0.0], np.cumsum(frac)])
            cum[-1] = 1.0
            # final time
            tf_sl = None
            if sc.free_tf:
                tf_scale = max(abs(sc.tf), 1e-9)
                Tv = ca.MX.sym(f"tf_{sc.name}")
                tf_sl = V.add("final_time", "tf", sc.name, np.nan, 1)
                w_parts.append(Tv)
                lbw.append([sc.tf_bounds[0] / tf_scale])
                ubw.append([sc.tf_bounds[1] / tf_scale])
                T = Tv * tf_scale
            else:
                T = ca.MX(sc.tf)
            t_guess = sc.t0 + (sc.tf - sc.t0) * cum
            # grid and interior states
            Xs = ca.MX.sym(f"X_{sc.name}", nx, N + 1)
            x_sl = V.add(
                "states",
                np.tile([v.name for v in self.states], N + 1),
                sc.name,
                np.repeat(t_guess, nx),
            )
            w_parts.append(ca.vec(Xs))
            lo, hi = self._state_bounds(sc)
            lb_x, ub_x = np.tile(lo, (N + 1, 1)).T, np.tile(hi, (N + 1, 1)).T
            for key, col in (("initial", 0), ("final", N)):
                for n, v in getattr(sc, key).items():
                    i = [s.name for s in self.states].index(n)
                    lb_x[i, col] = ub_x[i, col] = float(v)
            lbw.append((lb_x / self.x_scale[:, None]).ravel(order="F"))
            ubw.append((ub_x / self.x_scale[:, None]).ravel(order="F"))
            Xcs = ca.MX.sym(f"Xc_{sc.name}", nx, nc * N)
            t_int = (
                sc.t0
                + (sc.tf - sc.t0) * (cum[:-1, None] + frac[:, None] * tr.interior_taus[None, :])
            ).ravel()
            xc_sl = V.add(
                "interior",
                np.tile([v.name for v in self.states], nc * N),
                sc.name,
                np.repeat(t_int, nx),
            )
            w_parts.append(ca.vec(Xcs))
            lbw.append(np.tile(lo / self.x_scale, nc * N))
            ubw.append(np.tile(hi / self.x_scale, nc * N))
            # controls, each with its own hold
            u_rows, u_sls, n_blocks = [], [], []
            for cv in self.controls:
                nb = math.ceil(N / cv.hold)
                Uj = ca.MX.sym(f"U_{cv.name}_{sc.name}", 1, nb)
                sl = V.add("controls", cv.name, sc.name, t_guess[np.arange(nb) * cv.hold], nb)
                u_sls.append(sl)
                n_blocks.append(nb)
                w_parts.append(ca.vec(Uj))
                clo, chi = sc.bounds.get(cv.name, (cv.lb, cv.ub))
                lbw.append(np.full(nb, clo / cv.scale))
                ubw.append(np.full(nb, chi / cv.scale))
                u_rows.append(Uj[:, (np.arange(N) // cv.hold).tolist()] * cv.scale)
            U = ca.vertcat(*u_rows) if u_rows else ca.MX(0, N)

            # defects and quadrature, mapped over the intervals
            Wd = W_all[:, :n_int]
            Xp = Xs * ca.repmat(ca.DM(self.x_scale), 1, N + 1)
            Xcp = Xcs * ca.repmat(ca.DM(self.x_scale), 1, nc * N) if nc else ca.MX(nx, 0)
            t0row = sc.t0 + (T - sc.t0) * ca.DM(cum[:-1]).T
            hrow = (T - sc.t0) * ca.DM(frac).T
            Fm = self.interval.map(N)
            defect, quad = Fm(Xp[:, :N], Xp[:, 1:], Xcp, U, Dphys, Ps, Wd, t0row, hrow)
            dscale = np.tile(self.x_scale, nc + 1)
            defect = defect / ca.repmat(ca.DM(dscale), 1, N)
            d_sl = G.add(
                "defects",
                np.tile([v.name for v in self.states], (nc + 1) * N),
                sc.name,
                np.repeat(
                    t_guess[:-1, None] + np.diff(t_guess)[:, None] * tr.defect_taus[None, :],
                    nx,
                    axis=1,
                ).ravel(),
            )
            g_parts.append(ca.vec(defect))
            gsc.append(np.tile(dscale, N))
            lbg.append(np.zeros(defect.numel()))
            ubg.append(np.zeros(defect.numel()))

            # path constraints at the grid points (and interior points if asked)
            path = [c for c in pb.constraints if c.kind == "path" and self._applies(c, sc)]
            pnames = [c.name for c in path]
            p_start = len(G)
            if path:
                self._add_path(
                    W_all[:, n_int:],
                    sc,
                    path,
                    G,
                    g_parts,
                    lbg,
                    ubg,
                    gsc,
                    Xp,
                    Xcp,
                    U,
                    Dphys,
                    Ps,
                    T,
                    cum,
                    frac,
                    t_guess,
                )
            p_sl = slice(p_start, len(G))

            # boundary constraints and Mayer terms
            x0, xf = Xp[:, 0], Xp[:, N]
            bnd = [c for c in pb.constraints if c.kind == "boundary" and self._applies(c, sc)]
            b_start = len(G)
            if bnd:
                e = ca.vertcat(*[c.expr for c in bnd])
                sc_b = np.concatenate([c.scale for c in bnd])
                fb = ca.Function("boundary", self._end_args, [e])
                g_parts.append(fb(x0, xf, Dphys, Ps, T) / ca.DM(sc_b))
                gsc.append(sc_b)
                lbg.append(np.concatenate([c.lb for c in bnd]) / sc_b)
                ubg.append(np.concatenate([c.ub for c in bnd]) / sc_b)
                G.add(
                    "boundary",
                    np.concatenate([[c.name] * c.size for c in bnd]),
                    sc.name,
                    np.nan,
                    int(sc_b.size),
                )
            b_sl = slice(b_start, len(G))

            # cost terms of this scenario (term weight applied, scenario weight not)
            terms = []
            qsum = ca.sum2(quad) if self.lagrange_terms else ca.MX(0, 1)
            for k, c in enumerate(self.lagrange_terms):
                terms.append(c.weight * qsum[k] if self._applies(c, sc) else ca.MX(0))
            for c in self.mayer_terms:
                fm = ca.Function("mayer", self._end_args, [c.expr])
                terms.append(
                    c.weight * fm(x0, xf, Dphys, Ps, T) if self._applies(c, sc) else ca.MX(0)
                )
            tv = ca.vertcat(*terms)
            term_values.append(tv)
            objective = objective + sc.weight * ca.sum1(tv)

            self.layouts.append(
                ScenarioLayout(
                    sc,
                    si,
                    tf_sl,
                    x_sl,
                    xc_sl,
                    u_sls,
                    n_blocks,
                    d_sl,
                    p_sl,
                    b_sl,
                    pnames,
                    [c.name for c in bnd],
                    frac,
                    cum,
                )
            )

        # design constraints, once
        dcon = [c for c in pb.constraints if c.kind == "design"]
        self.design_constraint_slice = slice(len(G), len(G))
        if dcon:
            e = ca.vertcat(*[c.expr for c in dcon])
            sc_d = np.concatenate([c.scale for c in dcon])
            fd = ca.Function("design_constraints", [pb.syms("design"), pb.parameter_syms()], [e])
            P0 = P[: self.np_]
            g_parts.append(fd(Dphys, ca.vertcat(P0, self.derived(Dphys, P0))) / ca.DM(sc_d))
            gsc.append(sc_d)
            lbg.append(np.concatenate([c.lb for c in dcon]) / sc_d)
            ubg.append(np.concatenate([c.ub for c in dcon]) / sc_d)
            self.design_constraint_slice = G.add(
                "design_constraints",
                np.concatenate([[c.name] * c.size for c in dcon]),
                None,
                np.nan,
                int(sc_d.size),
            )
        self.design_constraints = dcon

        self.w = ca.vertcat(*w_parts)
        self.g = ca.vertcat(*g_parts) if g_parts else ca.MX(0, 1)
        self.f_obj = objective
        self.lbw, self.ubw = np.concatenate(lbw), np.concatenate(ubw)
        self.lbg = np.concatenate(lbg) if lbg else np.zeros(0)
        self.ubg = np.concatenate(ubg) if ubg else np.zeros(0)
        self.g_scale = np.concatenate(gsc) if gsc else np.zeros(0)
        self.variables, self.constraints = V, G
        self.term_function = ca.Function("terms", [self.w, P], term_values)
        self.w_scale = self._variable_scales()

    def _state_bounds(self, sc: Scenario) -> tuple[np.ndarray, np.ndarray]:
        lo = np.array([sc.bounds.get(v.name, (v.lb, v.ub))[0] for v in self.states], float)
        hi = np.array([sc.bounds.get(v.name, (v.lb, v.ub))[1] for v in self.states], float)
        return lo, hi

    def _data_times(self, sc: Scenario) -> np.ndarray:
        """Where a scenario's data are sampled: the scheme's evaluation points of every interval,
        then the grid points (path constraints), then the interior points if constrained there."""
        tr = self.transcription
        frac = sc.interval_fractions()
        cum = np.concatenate([[0.0], np.cumsum(frac)])
        cum[-1] = 1.0
        grid = sc.t0 + (sc.tf - sc.t0) * cum
        h = np.diff(grid)
        parts = [(grid[:-1, None] + h[:, None] * np.asarray(tr.data_taus)[None, :]).ravel(), grid]
        if self.path_at_interior and tr.n_interior:
            parts.append((grid[:-1, None] + h[:, None] * tr.interior_taus[None, :]).ravel())
        return np.concatenate(parts)

    def data_matrix(self, lay: ScenarioLayout, sources: dict | None = None) -> np.ndarray:
        """Data samples of a scenario (nw, n): the first len(data_taus) * N columns are the
        interval evaluation points, interval by interval. `sources` overrides `scenario.data`."""
        src = dict(lay.scenario.data)
        src.update(sources or {})
        t = self._data_times(lay.scenario)
        return (
            np.vstack(
                [
                    evaluate_source(
                        src[v.name], t, f"scenario {lay.scenario.name!r} data {v.name!r}"
                    )
                    for v in self.data_inputs
                ]
            )
            if self.nw
            else np.zeros((0, t.size))
        )

    def sample_data(self, sc: Scenario, t: np.ndarray) -> np.ndarray:
        """Data inputs of a scenario at times t: (nw, len(t))."""
        return (
            np.vstack(
                [
                    evaluate_source(sc.data[v.name], t, f"scenario {sc.name!r} data {v.name!r}")
                    for v in self.data_inputs
                ]
            )
            if self.nw
            else np.zeros((0, len(t)))
        )

    def _add_path(
        self, W_path, sc, path, G, g_parts, lbg, ubg, gsc, Xp, Xcp, U, Dphys, Ps, T, cum, frac, grid
    ) -> None:
        tr, N = self.transcription, sc.N
        args = self._model_args
        e = ca.vertcat(*[c.expr for c in path])
        scale = np.concatenate([c.scale for c in path])
        fp = ca.Function("path", args, [e / ca.DM(scale)])
        comp = np.concatenate([[c.name] * c.size for c in path])
        npth = int(scale.size)
        lo = np.concatenate([c.lb for c in path]) / scale
        hi = np.concatenate([c.ub for c in path]) / scale
        node_u = U[:, np.minimum(np.arange(N + 1), N - 1).tolist()]
        t_nodes = sc.t0 + (T - sc.t0) * ca.DM(cum).T
        val = fp.map(N + 1)(Xp, node_u, Dphys, Ps, W_path[:, : N + 1], t_nodes)
        g_parts.append(ca.vec(val))
        G.add("path", np.tile(comp, N + 1), sc.name, np.repeat(grid, npth))
        gsc.append(np.tile(scale, N + 1))
        lbg.append(np.tile(lo, N + 1))
        ubg.append(np.tile(hi, N + 1))
        nc = tr.n_interior
        if self.path_at_interior and nc:
            t_rel = (cum[:-1, None] + frac[:, None] * tr.interior_taus[None, :]).ravel()
            t_int = sc.t0 + (sc.tf - sc.t0) * t_rel
            uc = U[:, np.repeat(np.arange(N), nc).tolist()]
            tint = sc.t0 + (T - sc.t0) * ca.DM(t_rel).T
            val = fp.map(N * nc)(Xcp, uc, Dphys, Ps, W_path[:, N + 1 :], tint)
            g_parts.append(ca.vec(val))
            G.add("path", np.tile(comp, N * nc), sc.name, np.repeat(t_int, npth))
            gsc.append(np.tile(scale, N * nc))
            lbg.append(np.tile(lo, N * nc))
            ubg.append(np.tile(hi, N * nc))

    def _variable_scales(self) -> np.ndarray:
        s = np.ones(self.w.numel())
        s[: self.nd] = self.d_scale[self.design_perm]
        for lay in self.layouts:
            if lay.tf is not None:
                s[lay.tf] = max(abs(lay.scenario.tf), 1e-9)
            s[lay.X] = np.tile(self.x_scale, lay.N + 1)
            s[lay.Xc] = np.tile(self.x_scale, (lay.Xc.stop - lay.Xc.start) // max(self.nx, 1))
            for j, sl in enumerate(lay.U):
                s[sl] = self.controls[j].scale
        return s

    # ---- numeric helpers -------------------------------------------------------------
    def parameter_vector(
        self, overrides: dict[str, float] | None = None, data: dict[str, dict] | None = None
    ) -> np.ndarray:
        """NLP parameter values: defaults, then scenario overrides, then `overrides` (all
        scenarios); then the data samples, from `data` (scenario -> {name: source}) where given."""
        base = {v.name: v.init for v in self.params}
        base.update(overrides or {})
        blocks = [np.array([base[v.name] for v in self.params], float)]
        for sc in self.problem.scenarios:
            vals = dict(base)
            vals.update({k: v for k, v in sc.parameters.items() if k not in (overrides or {})})
            blocks.append(np.array([vals[v.name] for v in self.params], float))
        if not hasattr(self, "_default_data"):
            self._default_data = [self.data_matrix(lay).ravel(order="F") for lay in self.layouts]
        for lay, default in zip(self.layouts, self._default_data):
            given = (data or {}).get(lay.scenario.name)
            blocks.append(self.data_matrix(lay, given).ravel(order="F") if given else default)
        return np.concatenate(blocks) if blocks else np.zeros(0)

    def model_parameters(self, design: np.ndarray, params: np.ndarray) -> np.ndarray:
        """The `p` argument of the model Functions: parameters, then derived quantities."""
        return np.concatenate([params, np.array(self.derived(design, params)).ravel()])

    def control_indices(self) -> np.ndarray:
        """Indices of every control-input variable in the NLP vector."""
        idx = [np.arange(sl.start, sl.stop) for lay in self.layouts for sl in lay.U]
        return np.concatenate(idx) if idx else np.zeros(0, int)

    def design_index(self, name: str) -> int:
        """Index of a design variable in the NLP vector."""
        names = [v.name for v in self.designs]
        if name not in names:
            raise ProblemError(f"unknown design variable {name!r}")
        return int(np.nonzero(self.design_perm == names.index(name))[0][0])

    def design_vector(self, w: np.ndarray) -> np.ndarray:
        """Physical design values in declaration order from a scaled NLP vector."""
        d = np.zeros(self.nd)
        d[self.design_perm] = np.asarray(w)[: self.nd] * self.d_scale[self.design_perm]
        return d

    def unpack(self, w: np.ndarray) -> dict:
        """Physical values by scenario from a scaled NLP vector."""
        w = np.asarray(w, float).ravel() * self.w_scale
        out = {"design": self.design_vector(w / self.w_scale), "scenarios": {}}
        nc = self.transcription.n_interior
        for lay in self.layouts:
            tf = float(w[lay.tf][0]) if lay.tf is not None else lay.scenario.tf
            X = w[lay.X].reshape((self.nx, lay.N + 1), order="F")
            Xc = w[lay.Xc].reshape((self.nx, nc, lay.N), order="F")
            U = [w[sl] for sl in lay.U]
            out["scenarios"][lay.scenario.name] = {
                "tf": tf,
                "X": X,
                "Xc": Xc,
                "U": U,
                "t": lay.grid(tf),
            }
        return out

    def control_on_intervals(self, lay: ScenarioLayout, U_blocks: list[np.ndarray]) -> np.ndarray:
        """Controls per interval (nu, N) from the held blocks."""
        if not self.nu:
            return np.zeros((0, lay.N))
        return np.vstack(
            [U_blocks[j][np.arange(lay.N) // c.hold] for j, c in enumerate(self.controls)]
        )

    def pack(self, design: np.ndarray, scenarios: dict[str, dict]) -> np.ndarray:
        """Scaled NLP vector from physical values (the inverse of `unpack`)."""
        w = np.zeros(self.w.numel())
        w[: self.nd] = np.asarray(design, float)[self.design_perm]
        for lay in self.layouts:
            v = scenarios[lay.scenario.name]
            if lay.tf is not None:
                w[lay.tf] = v["tf"]
            w[lay.X] = np.asarray(v["X"]).ravel(order="F")
            w[lay.Xc] = np.asarray(v["Xc"]).ravel(order="F")
            for sl, u in zip(lay.U, v["U"]):
                w[sl] = u
        return w / self.w_scale

    def interior_times(self, lay: ScenarioLayout, tf: float) -> np.ndarray:
        """Times of the interior state columns (n_interior, N)."""
        grid = lay.grid(tf)
        return (
            grid[:-1][None, :] + np.diff(grid)[None, :] * self.transcription.interior_taus[:, None]
        )

    # ---- the initial guess -----------------------------------------------------------
    def initial_guess(self, source=None) -> np.ndarray:
        """Scaled initial point from the problem's guesses, or from `source`.

        `source` may be a mapping scenario name -> {variable name: constant, table or callable of
        time} (missing entries fall back to the problem's guesses), or an object with a
        `guess_source()` method giving that mapping (a Solution or a Simulation).
        """
        if source is not None and hasattr(source, "guess_source"):
            source = source.guess_source()
        source = source or {}
        design = np.array([v.init for v in self.designs], float)
        extra_design = source.get("__design__", {}) if isinstance(source, dict) else {}
        for i, v in enumerate(self.designs):
            if v.name in extra_design:
                design[i] = float(extra_design[v.name])
        scen = {}
        for lay in self.layouts:
            sc = lay.scenario
            given = dict(sc.guess)
            given.update(source.get(sc.name, {}))
            tf = float(given.get("tf", sc.tf)) if sc.free_tf else sc.tf
            grid, tint = lay.grid(tf), self.interior_times(lay, tf)
            X = np.zeros((self.nx, lay.N + 1))
            Xc = np.zeros((self.nx, self.transcription.n_interior, lay.N))
            for i, v in enumerate(self.states):
                spec = given.get(v.name)
                if spec is None:
                    spec = self._default_state_guess(sc, v, grid)
                what = f"scenario {sc.name!r} guess {v.name!r}"
                X[i] = evaluate_source(spec, grid, what)
                Xc[i] = evaluate_source(spec, tint, what) if tint.size else Xc[i]
            U = []
            for j, c in enumerate(self.controls):
                spec = given.get(c.name, c.init)
                tb = grid[np.arange(lay.n_blocks[j]) * c.hold]
                U.append(evaluate_source(spec, tb, f"scenario {sc.name!r} guess {c.name!r}"))
            scen[sc.name] = {"tf": tf, "X": X, "Xc": Xc, "U": U}
        w0 = self.pack(design, scen)
        return np.clip(w0, self.lbw, self.ubw)

    @staticmethod
    def _default_state_guess(sc: Scenario, v: Variable, grid: np.ndarray):
        a, b = sc.initial.get(v.name), sc.final.get(v.name)
        if a is not None and b is not None:
            return (np.array([grid[0], grid[-1]]), np.array([a, b], float))
        if a is not None:
            return a
        if b is not None:
            return b
        return v.init

    def g_function(self) -> ca.Function:
        """Function(w, p) -> scaled constraint values (built on first use)."""
        if not hasattr(self, "_g_fn"):
            self._g_fn = ca.Function("g", [self.w, self.P], [self.g])
        return self._g_fn

    # ---- sizes -------------------------------------------------------------------------
    def nlp_dict(self) -> dict:
        return {"x": self.w, "f": self.f_obj, "g": self.g, "p": self.P}

    def sizes(self) -> dict:
        return {"n_variables": int(self.w.numel()), "n_constraints": int(self.g.numel())}
