"""An OpenMDAO driver that runs IPOPT through cyipopt, for dymos without pyOptSparse.

dymos drives IPOPT through OpenMDAO's pyOptSparseDriver, and pyOptSparse is not on PyPI (it is
built from source against an IPOPT, or taken from conda-forge). This driver gives IPOPT the same
problem that pyOptSparseDriver would: OpenMDAO's driver-scaled design variables, objective and
constraints, the total Jacobian from OpenMDAO's total-derivative colouring (its sparsity is the
Jacobian structure IPOPT sees, as pyOptSparse takes it from `coloring.get_subjac_sparsity()`;
dense without a colouring),
and no Hessian — OpenMDAO has no second derivatives, so IPOPT runs with its limited-memory
quasi-Newton Hessian, as pyOptSparse's IPOPT does for every OpenMDAO model. Linear constraints
are passed as ordinary ones (pyOptSparse passes them once as constant; their Jacobian rows are
a small part of a collocation NLP's).

Used by benchmarks/peers.py only (the `peers` extra installs cyipopt-wheels: cyipopt with its
own IPOPT 3.14 and MUMPS).
"""

from __future__ import annotations

import os
import tempfile
import time

import numpy as np

# OpenMDAO writes its reports and colouring files under `<script>_out/` in the working
# directory: keep them out of the repository
os.environ.setdefault("OPENMDAO_WORKDIR", tempfile.mkdtemp(prefix="openmdao_"))

from openmdao.core.driver import Driver  # noqa: E402

INF = 1e20  # IPOPT's "no bound"


def _bound(value, size: int, default: float) -> np.ndarray:
    if value is None:
        return np.full(size, default)
    out = np.broadcast_to(np.asarray(value, float), (size,)).copy()
    out[~np.isfinite(out)] = default
    return np.clip(out, -INF, INF)


class CyIpoptDriver(Driver):
    """IPOPT (cyipopt) on an OpenMDAO problem: sparse total Jacobian, quasi-Newton Hessian.
    `opt_settings`: IPOPT options by name. After `run`: `ipopt_info` (cyipopt's info dict),
    `iterations`, `time_coloring_s` (the total colouring, part of the set-up)."""

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.supports["optimization"] = True
        self.supports["inequality_constraints"] = True
        self.supports["equality_constraints"] = True
        self.supports["two_sided_constraints"] = True
        self.supports["linear_constraints"] = True
        self.supports["simultaneous_derivatives"] = True
        self.supports["total_jac_sparsity"] = True
        self.supports["multiple_objectives"] = False
        self.supports["integer_design_vars"] = False
        self.supports["distributed_design_vars"] = False
        self.supports._read_only = True
        self.opt_settings: dict = {}
        self.ipopt_info: dict = {}
        self.iterations = 0
        self.time_coloring_s = 0.0
        self._total_jac_format = "array"

    def _get_name(self) -> str:
        return "CyIpopt"

    def _evaluate(self, x: np.ndarray) -> None:
        """Run the model at the driver-scaled point x unless it is the last one run."""
        if self._x_last is not None and np.array_equal(x, self._x_last):
            return
        self._vectors["design_var"].set_data(x, driver_scaling=True)
        self._set_design_vars(driver_scaling=True)
        model = self._problem().model
        with model._relevance.nonlinear_active("iter"):
            self._run_solve_nonlinear()
        self.iter_count += 1
        self._x_last = x.copy()
        self._jac_last = None

    def _values(self) -> tuple[float, np.ndarray]:
        obj = float(next(iter(self.get_objective_values().values())).ravel()[0])
        cons = self.get_constraint_values()
        g = np.concatenate([np.asarray(cons[n], float).ravel() for n in self._con_names])
        return obj, g if self._con_names else np.zeros(0)

    def _jacobian(self, x: np.ndarray) -> np.ndarray:
        self._evaluate(x)
        if self._jac_last is None:
            self._jac_last = self._compute_totals(
                of=self._of, wrt=self._dv_names, return_format="array"
            )
        return self._jac_last

    def run(self) -> bool:
        """Optimize; returns True on failure (OpenMDAO's convention)."""
        import cyipopt

        self.result.reset()
        prob = self._problem()
        model = prob.model
        self.iter_count = 0
        self._x_last, self._jac_last = None, None
        self._check_for_missing_objective()
        with model._relevance.nonlinear_active("iter"):
            self._run_solve_nonlinear()
        t = time.perf_counter()
        prob.get_total_coloring(self._coloring_info, run_model=False)
        self.time_coloring_s = time.perf_counter() - t
        # None where colouring was not asked for or gains too little (a small or dense
        # problem): then the Jacobian is passed dense
        coloring = self._coloring_info.coloring

        self._dv_names = list(self._designvars)
        self._con_names = list(self._cons)
        obj_name = next(iter(self._objs))
        self._of = [obj_name, *self._con_names]
        x0 = np.concatenate(
            [np.asarray(v, float).ravel() for v in self.get_design_var_values().values()]
        )
        dvb = self._autoscaler.get_bounds_scaling("design_var")
        sizes = [self._designvars[n]["size"] for n in self._dv_names]
        lb = np.concatenate([_bound(dvb[n].lower, s, -INF) for n, s in zip(self._dv_names, sizes)])
        ub = np.concatenate([_bound(dvb[n].upper, s, INF) for n, s in zip(self._dv_names, sizes)])
        cb = self._autoscaler.get_bounds_scaling("constraint")
        cl, cu, con_sizes = [], [], []
        for n in self._con_names:
            meta = self._cons[n]
            size = meta["indices"].indexed_src_size if meta["indices"] is not None else meta["size"]
            con_sizes.append(size)
            if cb[n].equals is not None:
                eq = _bound(cb[n].equals, size, 0.0)
                cl.append(eq)
                cu.append(eq)
            else:
                cl.append(_bound(cb[n].lower, size, -INF))
                cu.append(_bound(cb[n].upper, size, INF))
        cl = np.concatenate(cl) if cl else np.zeros(0)
        cu = np.concatenate(cu) if cu else np.zeros(0)

        # the constraints' Jacobian structure from the colouring (rows of the totals: the
        # objective first, then the constraints in order)
        sparsity = coloring.get_subjac_sparsity() if coloring is not None else None
        rows, cols = [], []
        r0 = 0
        for n, m in zip(self._con_names, con_sizes):
            c0 = 0
            for d, s in zip(self._dv_names, sizes):
                if sparsity is not None:
                    rr, cc, _ = sparsity[n][d]
                else:
                    rr, cc = (a.ravel() for a in np.indices((m, s)))
                rows.append(np.asarray(rr) + r0)
                cols.append(np.asarray(cc) + c0)
                c0 += s
            r0 += m
        jr = np.concatenate(rows).astype(int) if rows else np.zeros(0, int)
        jc = np.concatenate(cols).astype(int) if cols else np.zeros(0, int)
        driver = self

        class _NLP:
            def objective(self, x):
                driver._evaluate(x)
                return driver._values()[0]

            def gradient(self, x):
                return np.array(driver._jacobian(x)[0, :])

            def constraints(self, x):
                driver._evaluate(x)
                return driver._values()[1]

            def jacobianstructure(self):
                return jr, jc

            def jacobian(self, x):
                return driver._jacobian(x)[1:, :][jr, jc]

            def intermediate(self, alg_mod, iter_count, *args):
                driver.iterations = int(iter_count)
                return True

        nlp = cyipopt.Problem(n=x0.size, m=cl.size, problem_obj=_NLP(), lb=lb, ub=ub, cl=cl, cu=cu)
        nlp.add_option("hessian_approximation", "limited-memory")
        for k, v in self.opt_settings.items():
            nlp.add_option(k, v)
        x, info = nlp.solve(x0)
        self._evaluate(np.asarray(x, float))
        self.ipopt_info = info
        self.fail = info["status"] not in (0, 1)  # Solve_Succeeded, Solved_To_Acceptable_Level
        self.result.success = not self.fail
        return self.fail
