"""IPOPT through CasADi's `nlpsol`: options passthrough, fixed designs, warm start, timing."""

from __future__ import annotations

import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager, nullcontext
from typing import Any

import casadi as ca
import numpy as np

from . import setup_cache
from .derivatives import BlockDerivatives, Unsupported
from .errors import CodesignError, ProblemError
from .nlp import TranscribedNLP
from .setup_cache import options_key, structure_key
from .solution import Solution
from .stopping import INTERRUPTED, STOP, time_limit


class SolveInterrupted(CodesignError):
    """A solve stopped early (Ctrl-C, a time limit): `solution` holds the point IPOPT had
    reached, marked interrupted; `reason` says why ("interrupted", "time limit (60 s) reached")."""

    def __init__(self, solution: Solution, reason: str = INTERRUPTED) -> None:
        self.solution, self.reason = solution, reason
        super().__init__(f"the solve stopped: {reason}")


@contextmanager
def _sigint_requests_stop() -> Iterator[None]:
    """During a solve, Ctrl-C only records a stop request: IPOPT's iteration callback then
    stops it at the next iteration. (An exception raised inside CasADi's printing or callbacks
    can be lost, and IPOPT would iterate on.) Left alone off the main thread and where SIGINT
    is ignored (a worker or child process whose parent handles it)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGINT)
    if previous is signal.SIG_IGN:
        yield
        return

    def handler(signum, frame):
        STOP.request(INTERRUPTED)

    signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


class _Watch(ca.Callback):
    """IPOPT's iteration callback: stops the solve when `STOP` asks (returning 1 makes IPOPT
    return User_Requested_Stop with its current point), hands each iterate to `STOP.sink`, and
    calls the user's own `iteration_callback` if the options gave one."""

    def __init__(self, nlp: TranscribedNLP, user: ca.Function | None = None) -> None:
        ca.Callback.__init__(self)
        self.nlp, self.user = nlp, user
        self.nx, self.ng, self.n_p = nlp.w.numel(), nlp.g.numel(), nlp.P.numel()
        self.p: np.ndarray | None = None
        self.iteration = -1
        self.stopped: str | None = None
        self.construct("codesign_watch", {})

    def start(self, p: np.ndarray) -> None:
        self.p, self.iteration, self.stopped = p, -1, None

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "ret"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        n = ca.nlpsol_out(i)
        sizes = {"f": 1, "x": self.nx, "lam_x": self.nx, "g": self.ng, "lam_g": self.ng}
        sizes["lam_p"] = self.n_p
        return ca.Sparsity.dense(sizes[n]) if n in sizes else ca.Sparsity(0, 0)

    def eval(self, arg: list) -> list:
        self.iteration += 1
        if STOP.sink is not None:
            STOP.sink(self.nlp, np.array(arg[0]).ravel(), self.p, self.iteration, float(arg[1]))
        ret = 0
        if self.user is not None:  # its inputs as it declared them (lam_p may be left out)
            u = self.user
            ret = int(u.call([a if u.numel_in(i) else ca.DM() for i, a in enumerate(arg)])[0])
        reason = STOP.check()
        if reason is not None:
            self.stopped, ret = reason, 1
        return [ret]


#: IPOPT options of a warm-started solve (the point and multipliers of a previous one); a
#: problem file's `solver.warm_start` replaces any of them
WARM_START = {
    "warm_start_init_point": "yes",
    "warm_start_bound_push": 1e-9,
    "warm_start_mult_bound_push": 1e-9,
    "mu_init": 1e-6,
}

DEFAULT_IPOPT = {
    # MUMPS's default permuting scaling (MC64 matching, computed once at the analysis of the
    # first KKT matrix) degenerates on collocation KKT matrices with zero Hessian blocks: its
    # spread grows geometrically along the chain of intervals (smallest scaled pivot 7.7e-30
    # at N = 100, 2.2e-162 at N = 300 on linear tangent steering, Radau-3), and the
    # factorization delays 109 387 pivots of a 9 898 x 9 898 matrix, reallocating memory
    # without end. Without it MUMPS scales rows and columns iteratively (its automatic choice):
    # 2 091 delayed pivots, 11 iterations, 0.9 s; the same iterations on the other benchmarks.
    "ipopt.mumps_permuting_scaling": 0,
    "ipopt.tol": 1e-8,
    "ipopt.max_iter": 3000,
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    # CasADi's nlp_grad (the Lagrangian's gradient in x and p, for lam_p and a recomputed
    # lam_x after the solve) is an SX graph of its own when expanded: without it short.yaml's
    # nlpsol set-up took 0.07 s instead of 0.18 s, thesis.yaml's build and set-up 1.46 s
    # instead of 2.07 s. Nothing here reads lam_p (NaN without it); lam_x is IPOPT's own bound
    # multipliers, as with CasADi's defaults
    "no_nlp_grad": True,
    "calc_lam_p": False,
}
#: nlpsol options that need nlp_grad: given true, it is built (no_nlp_grad dropped)
NEED_NLP_GRAD = ("calc_lam_p", "calc_lam_x", "calc_f", "calc_g")


#: defaults of one linear solver, given only where it solves (an IPOPT built without SPRAL, as
#: cyipopt's, does not know its options)
LINEAR_SOLVER_DEFAULTS = {
    # SPRAL's defaults (ordering and scaling from a matching of the values) redo the analysis
    # at every factorization: on ground.yaml's NLP (23 725 variables, 9 iterations) 5.4 s of
    # symbolic and 7.8 s of numeric factorization in IPOPT's 15.3 s. A METIS ordering (of the
    # pattern: analysed once) without scaling: 6.1 s in all, the same iterations
    # (benchmarks/drone.py). The value-based scalings stall far from a solution: ground.yaml's
    # NLP from the file's own guess took over 15 min for its second iteration with the auction
    # scaling and over 4 min for three with matching; unscaled, three took 3.3 s (MUMPS 2.6 s)
    # and later iterations about 0.7 s each. From the design search's start, the co-design
    # takes the same 45 iterations and time either way (56 s)
    "spral": {"ipopt.spral_order": "metis", "ipopt.spral_scaling": "none"},
}


#: the toolkit's own solver options (not nlpsol's): how the NLP's derivatives are formed
#: (`Solver`), dropped where an nlpsol is built without them
OWN_OPTIONS = ("derivatives",)
DERIVATIVES = ("auto", "casadi", "blocks", "compiled")


#: nlpsol's own options (CasADi's, not IPOPT's), taken without the 'ipopt.' prefix
CASADI_OPTIONS = frozenset(
    {
        "expand",
        "print_time",
        "iteration_callback",
        "record_time",
        "error_on_fail",
        "iteration_callback_step",
        "bound_consistency",
        "no_nlp_grad",
        *NEED_NLP_GRAD,
        "verbose",
    }
)


def _prefixed(options: Mapping[str, Any] | None) -> dict:
    """Option names as nlpsol takes them: bare IPOPT names get the 'ipopt.' prefix."""
    out = {}
    for k, v in (options or {}).items():
        if k in OWN_OPTIONS:
            continue
        if k in CASADI_OPTIONS:  # CasADi's switches are booleans (a file's true is IPOPT's yes)
            out[k] = {"yes": True, "no": False}.get(v, v) if isinstance(v, str) else v
        else:
            out[k if k.startswith("ipopt.") else f"ipopt.{k}"] = v
    return out


def ipopt_options(options: Mapping[str, Any] | None) -> dict:
    """The nlpsol options a Solver runs with: `options` over the defaults, those of the
    linear solver in use included."""
    given = _prefixed(options)
    chosen = given.get("ipopt.linear_solver", "mumps")
    out = {**DEFAULT_IPOPT, **LINEAR_SOLVER_DEFAULTS.get(chosen, {}), **given}
    if any(out.get(k) for k in NEED_NLP_GRAD) and "no_nlp_grad" not in given:
        out["no_nlp_grad"] = False
    return out


def _name_bad_option(options: Mapping[str, Any]) -> None:
    """After nlpsol refused the options: find the one at fault on a one-variable NLP and raise
    ProblemError naming it (key path as in problem files: solver.ipopt.NAME)."""
    x = ca.SX.sym("x")
    quiet = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"}
    for key, value in options.items():
        if key == "iteration_callback":
            continue
        try:
            ca.nlpsol("probe", "ipopt", {"x": x, "f": x**2}, {**quiet, key: value})
        except RuntimeError as e:
            text = str(e).strip().splitlines()[-1]
            msg = str(e)
            reason = (
                "no such IPOPT option"
                if "No such IPOPT option" in msg
                else "wrong type of value"
                if "type mismatch" in msg
                else "not a valid value"
                if "Invalid options" in msg
                else "expected true or false"
                if "cast to OT_BOOL" in msg
                else text
            )
            # a file gives CasADi's options beside IPOPT's, under solver.ipopt (but expand)
            name = key[6:] if key.startswith("ipopt.") else key
            where = "solver.expand" if key == "expand" else f"solver.ipopt.{name}"
            raise ProblemError(f"{where}: {reason} ({value!r})") from None


#: the linear solvers IPOPT knows by name; which of them this build has is probed
LINEAR_SOLVERS = ("mumps", "spral", "ma27", "ma57", "ma77", "ma86", "ma97", "pardiso", "pardisomkl")
_AVAILABLE: dict[str, bool] = {}


def _probe_linear_solver(name: str) -> None:
    """Exit 0 if a tiny NLP solves with the linear solver `name` (run in a forked process)."""
    x = ca.SX.sym("x")
    quiet = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"}
    try:
        probe = ca.nlpsol(
            "probe", "ipopt", {"x": x, "f": (x - 1) ** 2}, {**quiet, "ipopt.linear_solver": name}
        )
        probe(x0=0)
        ok = probe.stats()["return_status"] != "Invalid_Option"
    except RuntimeError:
        ok = False
    os._exit(0 if ok else 1)


def linear_solver_available(name: str) -> bool:
    """Whether this IPOPT build has the linear solver `name`: a tiny NLP solved with it, in a
    forked process (a missing solver makes IPOPT return Invalid_Option only at solve time,
    and loading some missing HSL solvers crashes the process: ma97 here)."""
    if name not in _AVAILABLE:
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()  # (not multiprocessing: this also works in a daemonic worker)
        if pid == 0:
            try:
                null = os.open(os.devnull, os.O_WRONLY)  # IPOPT's messages about the option
                os.dup2(null, 1)
                _probe_linear_solver(str(name))
            finally:
                os._exit(1)
        _, status = os.waitpid(pid, 0)
        _AVAILABLE[name] = os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0
    return _AVAILABLE[name]


def check_linear_solver(options: Mapping[str, Any] | None) -> None:
    """ProblemError naming `solver.ipopt.linear_solver` and the solvers this build has, if the
    options ask for one it lacks."""
    opts = _prefixed(options)
    name = opts.get("ipopt.linear_solver")
    if name is None or linear_solver_available(str(name)):
        return
    have = ", ".join(n for n in LINEAR_SOLVERS if linear_solver_available(n))
    raise ProblemError(
        f"solver.ipopt.linear_solver: {str(name)!r} is not in this IPOPT build (available: {have})"
    )


def _nonzeros(fn: ca.Function) -> tuple[int, int] | None:
    """(Jacobian, Hessian) nonzeros of an IPOPT nlpsol's own derivative functions (its Hessian
    is one triangle, as IPOPT counts it); None without them (a quasi-Newton Hessian)."""
    try:
        jac, hess = fn.get_function("nlp_jac_g"), fn.get_function("nlp_hess_l")
        return int(jac.sparsity_out(1).nnz()), int(hess.sparsity_out(0).nnz())
    except RuntimeError:
        return None


class Solver:
    """Solves a `TranscribedNLP` with IPOPT; the nlpsol object is built once per option set.

    expand=False (default) keeps the NLP an MX graph of mapped SX Functions: set-up is fast and
    does not grow with an expanded graph; expand=True makes it one SX graph, slower to set up
    and faster to evaluate. benchmarks/transcription.py has both.
    The option ``derivatives`` chooses how the constraint Jacobian and the Lagrangian Hessian
    are formed: ``casadi`` (CasADi's AD of the graph, expanded or not), ``blocks`` (each
    mapped Function differentiated once in SX, `derivatives.BlockDerivatives`; with expand
    the assembled derivatives are expanded in turn), ``compiled`` (the same, its block
    Functions compiled by gcc and kept in `compiled.cache_directory`) or ``auto`` (the
    default: ``blocks`` where the NLP has their structure, else ``casadi``).
    """

    def __init__(
        self, nlp: TranscribedNLP, options: Mapping[str, Any] | None = None, expand: bool = False
    ) -> None:
        self.nlp = nlp
        options = dict(options or {})
        check_linear_solver(options)
        warm = options.pop("warm_start", None) or {}
        self.derivatives = str(options.pop("derivatives", "auto"))
        if self.derivatives not in DERIVATIVES:
            raise ProblemError(
                f"solver.derivatives: one of {', '.join(DERIVATIVES)} is needed, "
                f"got {self.derivatives!r}"
            )
        #: how the NLP's derivatives ran: "casadi", "blocks (virtual machine)", "compiled", ...
        self.derivatives_how = "casadi"
        self._derivative_extra: dict | None = None  # nlpsol's jac_g, hess_lag: formed once
        self.warm_options = _prefixed({**WARM_START, **dict(warm)})
        self.options = ipopt_options(options)
        self.options.setdefault("expand", expand)
        self._solvers: dict[bool, ca.Function] = {}
        self._jac_sp: ca.Sparsity | None = None
        self.time_setup_s = 0.0
        #: whether the IPOPT set-up came from a `setup_cache` (built for an NLP of this structure)
        self.reused_setup = False
        self._user_callback = self.options.pop("iteration_callback", None)
        self._watches: dict[bool, _Watch] = {}
        #: the iteration callback of the last nlpsol used (see `function`)
        self.watch: _Watch | None = None

    def function(self, warm: bool = False) -> ca.Function:
        """The nlpsol object (a second one, with IPOPT's warm-start options, for warm starts);
        IPOPT's iteration callback is the solver's `_Watch`."""
        if warm not in self._solvers:
            opts = dict(self.options)
            if warm:
                opts.update(self.warm_options)

            def build() -> tuple[ca.Function, _Watch, str]:
                # the nlpsol keeps a reference to its callback only on the C++ side: the
                # pair is built and cached together, so the callback lives as long as it
                watch = _Watch(self.nlp, self._user_callback)
                extra = self._derivative_options(opts)
                try:
                    fn = ca.nlpsol(
                        "codesign",
                        "ipopt",
                        self.nlp.nlp_dict(),
                        {**opts, **extra, "iteration_callback": watch},
                    )
                except RuntimeError:
                    _name_bad_option(opts)
                    raise
                return fn, watch, self.derivatives_how

            t = time.perf_counter()
            (fn, watch, self.derivatives_how), self.reused_setup = self._cached(
                ("nlpsol", options_key(opts), self.derivatives), build
            )
            watch.nlp, watch.user = self.nlp, self._user_callback
            self.nlp.ipopt_nonzeros = self.nlp.ipopt_nonzeros or _nonzeros(fn)
            self._solvers[warm], self._watches[warm] = fn, watch
            self.time_setup_s += time.perf_counter() - t
        self.watch = self._watches[warm]
        return self._solvers[warm]

    def _derivative_options(self, opts: Mapping[str, Any]) -> dict:
        """nlpsol's jac_g and hess_lag of the chosen `derivatives` (none: CasADi's own), formed
        once for the cold and the warm-started nlpsol alike."""
        if self.derivatives == "casadi":
            return {}
        if self._derivative_extra is not None:
            return self._derivative_extra
        nlp = self.nlp
        try:
            bd = BlockDerivatives(
                nlp.w, nlp.P, nlp.f_obj, nlp.g, nlp.sites, compile=self.derivatives == "compiled"
            )
            extra = bd.options()
        except Unsupported as e:
            if self.derivatives == "auto":  # CasADi's own, and why
                self.derivatives_how = f"casadi (auto: {e})"
                self._derivative_extra = {}
                return {}
            raise ProblemError(
                f"solver.derivatives: {self.derivatives}: {e} (auto or casadi forms CasADi's "
                "own derivatives)"
            ) from None
        self.derivatives_how = f"blocks ({bd.how})"
        if opts.get("expand") and self.derivatives != "compiled":
            # expand: the derivatives too are one SX graph each (a compiled block stays a call)
            extra = {k: f.expand() for k, f in extra.items()}
            self.derivatives_how = f"blocks ({bd.how}, expanded)"
        self._derivative_extra = extra
        return extra

    def _cached(self, what: tuple, build: Callable[[], Any]) -> tuple[Any, bool]:
        """`build()`, or inside `setup_cache.reusing` the entry of an NLP of this structure."""
        cache = setup_cache.active()
        if cache is None:
            return build(), False
        return cache.get_or_build((structure_key(self.nlp), *what), build)

    def jacobian_sparsity(self) -> ca.Sparsity:
        """Sparsity of the constraint Jacobian (computed once)."""
        if self._jac_sp is None:

            def build() -> ca.Sparsity:
                gf = ca.Function("g", [self.nlp.w, self.nlp.P], [self.nlp.g])
                return gf.sparsity_jac(0, 0)

            self._jac_sp, _ = self._cached(("jacobian_sparsity",), build)
        return self._jac_sp

    def solve(
        self,
        guess: Any = None,
        fixed: Mapping[str, float] | None = None,
        parameters: Mapping[str, float] | None = None,
        design_bounds: Mapping[str, tuple[float, float]] | None = None,
        warm_start: Solution | None = None,
        fix_controls: float | Solution | None = None,
    ) -> Solution:
        """Solve once.

        guess: None, a Solution/Simulation (interpolated), a mapping for `initial_guess`, or a
        scaled NLP vector. fixed: design values held constant (their group is then not searched);
        constraint rows that no longer depend on any free variable are dropped, so a constraint
        active at the fixed value cannot make the rest infeasible by round-off.
        warm_start: a previous Solution of this NLP: its point and multipliers seed IPOPT.
        fix_controls: hold every control input at a constant, or at a Solution's values.
        """
        nlp = self.nlp
        lbw, ubw = nlp.lbw.copy(), nlp.ubw.copy()
        names = [v.name for v in nlp.designs]
        pos = {names[i]: k for k, i in enumerate(nlp.design_perm)}
        for n, (lo, hi) in (design_bounds or {}).items():
            if n not in pos:
                raise ProblemError(f"design_bounds: unknown design variable {n!r}")
            s = nlp.d_scale[names.index(n)]
            lbw[pos[n]], ubw[pos[n]] = lo / s, hi / s
        for n, v in (fixed or {}).items():
            if n not in pos:
                raise ProblemError(f"fixed: unknown design variable {n!r}")
            s = nlp.d_scale[names.index(n)]
            lbw[pos[n]] = ubw[pos[n]] = float(v) / s
        if fix_controls is not None:
            idx = nlp.control_indices()
            if isinstance(fix_controls, Solution):
                vals = fix_controls.w[idx]
            else:
                vals = float(fix_controls) / nlp.w_scale[idx]
                if np.any(vals < lbw[idx]) or np.any(vals > ubw[idx]):
                    raise ProblemError(f"fix_controls: {fix_controls} is outside an input's bounds")
            lbw[idx] = ubw[idx] = vals
        lbg, ubg = nlp.lbg.copy(), nlp.ubg.copy()
        any_fixed = fixed or fix_controls is not None
        dropped = self._constant_rows(lbw, ubw) if any_fixed else np.zeros(0, int)
        lbg[dropped], ubg[dropped] = -np.inf, np.inf

        if warm_start is not None:
            w0 = warm_start.w
        elif isinstance(guess, np.ndarray) and guess.ndim == 1:
            w0 = guess
        else:
            w0 = nlp.initial_guess(guess)
        w0 = np.clip(w0, lbw, ubw)
        pvec = nlp.parameter_vector(dict(parameters or {}))
        args = {"x0": w0, "lbx": lbw, "ubx": ubw, "lbg": lbg, "ubg": ubg, "p": pvec}
        if warm_start is not None:
            args["lam_x0"], args["lam_g0"] = warm_start.lam_x, warm_start.lam_g
        solver = self.function(warm=warm_start is not None)
        self.watch.start(pvec)
        t = time.perf_counter()
        # a solve outside any strategy run owns the stop request: Ctrl-C ends it alone
        lone = time_limit(None) if STOP.depth == 0 else nullcontext()
        with lone, _sigint_requests_stop():
            res = solver(**args)
        t_solve = time.perf_counter() - t
        stats = dict(solver.stats())
        stats["derivatives"] = self.derivatives_how
        # a solve that converged keeps its result, whatever came after its last iteration
        stopped = None if stats.get("success") else self.watch.stopped
        if stopped is not None:
            stats["return_status"], stats["success"] = stopped, False
        sol = Solution(
            nlp,
            np.array(res["x"]).ravel(),
            stats,
            pvec,
            lbw,
            ubw,
            lbg,
            ubg,
            lam_x=np.array(res["lam_x"]).ravel(),
            lam_g=np.array(res["lam_g"]).ravel(),
            time_build_s=nlp.time_build_s + self.time_setup_s,
            time_solve_s=t_solve,
            dropped_rows=dropped,
            interrupted=stopped is not None,
        )
        if stopped is not None:
            raise SolveInterrupted(sol, stopped)
        return sol

    def nlp_function(self, w: np.ndarray, p: np.ndarray) -> float:
        """The NLP objective at a scaled point w."""
        if not hasattr(self, "_f_fn"):
            self._f_fn = ca.Function("objective", [self.nlp.w, self.nlp.P], [self.nlp.f_obj])
        return float(self._f_fn(w, p))

    def evaluate(self, w: np.ndarray, parameters: Mapping[str, float] | None = None) -> Solution:
        """A Solution at a given scaled point, without optimizing (a closed-loop run, say)."""
        nlp = self.nlp
        pvec = nlp.parameter_vector(dict(parameters or {}))
        stats = {"return_status": "Evaluated", "success": True, "iter_count": 0}
        return Solution(
            nlp,
            np.asarray(w, float),
            stats,
            pvec,
            nlp.lbw,
            nlp.ubw,
            nlp.lbg,
            nlp.ubg,
            lam_x=np.zeros(w.size),
            lam_g=np.zeros(nlp.g.numel()),
            time_build_s=nlp.time_build_s,
            time_solve_s=0.0,
        )

    def _constant_rows(self, lbw: np.ndarray, ubw: np.ndarray) -> np.ndarray:
        """Constraint rows whose every variable is fixed (lbw == ubw)."""
        sp = self.jacobian_sparsity()
        free = lbw < ubw
        row, col = sp.get_triplet()
        row, col = np.asarray(row, int), np.asarray(col, int)
        has_free = np.zeros(sp.size1(), bool)
        np.logical_or.at(has_free, row[free[col]], True)
        return np.nonzero(~has_free)[0]


def continuation(
    solver: Solver,
    parameter: str,
    values: list[float],
    guess: Any = None,
    callback: Callable[[float, Solution], None] | None = None,
    **kw: Any,
) -> list[Solution]:
    """Solve a sequence with one parameter stepped through `values`, each warm-started.

    Typical use: a smoothing sharpness raised step by step until the law is nearly exact.
    Stops at the first failed step (its solution is the last in the list).
    """
    if parameter not in {v.name for v in solver.nlp.params}:
        raise ProblemError(f"continuation: {parameter!r} is not a declared parameter")
    sols: list[Solution] = []
    params = dict(kw.pop("parameters", {}) or {})
    for v in values:
        if not math.isfinite(v):
            raise ProblemError(f"continuation: value {v} of {parameter!r} is not finite")
        params[parameter] = v
        prev = sols[-1] if sols else None
        sol = solver.solve(
            guess=guess if prev is None else None, warm_start=prev, parameters=params, **kw
        )
        sols.append(sol)
        if callback:
            callback(v, sol)
        if not sol.success:
            break
    return sols
