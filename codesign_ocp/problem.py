"""The co-design problem: what is optimized, declared symbolically, whatever the transcription.

A `Problem` holds states, algebraic variables (index-1 DAE: each has one residual equation,
solvable for it), control inputs, design variables (in named groups such as plant and
control, shared by every scenario), fixed parameters, time-series data inputs, dynamics, path,
boundary and design constraints, and named Lagrange and Mayer cost terms. A `Scenario` is one case
(horizon, grid, data, weight) of the same problem.
"""

from __future__ import annotations

import difflib
import keyword
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Protocol

import casadi as ca
import numpy as np

from .errors import ProblemError

INF = math.inf
#: the default lower bound of a free final time: t0 + MIN_HORIZON * (tf guess - t0)
MIN_HORIZON = 1e-6

#: which kinds of declared names each per-scenario mapping may hold
SCENARIO_KEY_KINDS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("data", ("data",)),
    ("parameters", ("parameter",)),
    ("initial", ("state", "algebraic")),
    ("final", ("state", "algebraic")),
    ("bounds", ("state", "algebraic", "control")),
    ("guess", ("state", "algebraic", "control", "design")),
)


def _finite_or_inf(name: str, what: str, value: float) -> float:
    v = float(value)
    if math.isnan(v):
        raise ProblemError(f"{name}: {what} is NaN")
    return v


def _check_bounds(name: str, lb: float, ub: float) -> tuple[float, float]:
    lb = _finite_or_inf(name, "lower bound", lb)
    ub = _finite_or_inf(name, "upper bound", ub)
    if lb > ub:
        raise ProblemError(f"{name}: lower bound {lb:g} is above upper bound {ub:g}")
    return lb, ub


def default_scale(lb: float, ub: float, init: float) -> float:
    """A magnitude for a variable: its bound range if finite, else the size of its guess, else 1."""
    if math.isfinite(lb) and math.isfinite(ub) and ub > lb:
        return ub - lb
    mags = [abs(v) for v in (lb, ub, init) if math.isfinite(v) and v != 0.0]
    return max(mags) if mags else 1.0


@dataclass
class Variable:
    """One scalar symbol of the problem with its bounds, guess and scale."""

    name: str
    kind: str  # state | algebraic | control | design | parameter | data | derived
    sym: ca.SX
    lb: float = -INF
    ub: float = INF
    init: float = 0.0
    scale: float = 1.0
    group: str = ""
    hold: int = 1
    unit: str = ""
    #: controls: constant | linear | node, None for the scheme's default (transcription.controls)
    parameterization: str | None = None
    #: controls: bound r on |du/dt| (None: no rate bound)
    rate: float | None = None


@dataclass
class CostTerm:
    name: str
    kind: str  # lagrange | mayer
    expr: ca.SX
    weight: float
    scenarios: tuple[str, ...] | None

    def applies(self, scenario: str) -> bool:
        """Whether the term holds in the scenario named (None: in every scenario)."""
        return self.scenarios is None or scenario in self.scenarios


@dataclass
class Constraint:
    name: str
    kind: str  # path | boundary | design
    expr: ca.SX
    lb: np.ndarray
    ub: np.ndarray
    scale: np.ndarray
    scenarios: tuple[str, ...] | None

    @property
    def size(self) -> int:
        """Number of rows."""
        return int(self.expr.numel())

    applies = CostTerm.applies


DataSource = Callable[[np.ndarray], np.ndarray] | tuple[Sequence[float], Sequence[float]] | float


class DesignSearch(Protocol):
    """A model's own cheap search of the design (a single shooting on a reduced model, say).

    Called with the NLP parameter values; returns {"design": {name: value}} and optionally
    "x0" ({state: value}, the start of a simulation at that design), "guess" ({scenario:
    {variable: (t, values)}}, its trajectory) and "stage" (its record: stage, status, success,
    objective, iterations)."""

    def __call__(self, parameters: dict[str, float]) -> dict: ...


class Validation(Protocol):
    """A model's own check of a design (a re-simulation with a finer model, say): returns a
    record, e.g. {"cost": float, ...}, stored beside the result."""

    def __call__(self, design: dict[str, float]) -> dict: ...


class ModelSimulation(Protocol):
    """A model's own simulation of a design (None: the initial design) on a named case (None:
    its default cases), drawing its figures into `folder`; returns {"records": {case: record},
    "trajectories": ..., "design": ...}, each record with `completed` and `message`."""

    def __call__(self, design: dict[str, float] | None, case: str | None, folder: Path) -> dict: ...


@dataclass
class Extensions:
    """The extension points a model component may fill on its Problem (each optional; a
    problem without them is solved the same way, without that step).

    design_search: used by the continuation strategy with `design_search: hook`, which then
    starts from the design found instead of the initial design; validation: run by the
    continuation strategy on its final design (`validate: true`), stored as `validation` in
    the result; simulation: run by `codesign simulate` instead of the generic simulation of
    every scenario (the model's own cases, e.g. its finer validation model on a named flight)."""

    design_search: DesignSearch | None = None
    validation: Validation | None = None
    simulation: ModelSimulation | None = None


@dataclass
class Scenario:
    """One case of the problem: horizon, grid, data, weight and per-case overrides.

    `tf` is the final time, or the initial guess of it when `free_tf` is set; a free final time
    stays within `tf_bounds`, whose lower bound must lie after `t0` (default: (t0 + 1e-6 (tf -
    t0), inf): the horizon cannot shrink to nothing or turn negative). `mesh` gives the
    relative widths of the N intervals (normalized internally); uniform when omitted. `data` maps
    each declared data input to a callable of time, a table (t, values) or a constant.
    `initial` / `final` fix states at the ends; `guess` gives initial values by name (scalar, table
    (t, values) or callable of time).
    """

    name: str
    tf: float
    N: int
    weight: float = 1.0
    free_tf: bool = False
    tf_bounds: tuple[float, float] | None = None
    t0: float = 0.0
    mesh: np.ndarray | None = None
    data: dict[str, DataSource] = field(default_factory=dict)
    parameters: dict[str, float] = field(default_factory=dict)
    initial: dict[str, float] = field(default_factory=dict)
    final: dict[str, float] = field(default_factory=dict)
    bounds: dict[str, tuple[float, float]] = field(default_factory=dict)
    guess: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.tf_bounds is None:
            self.tf_bounds = (self.t0 + MIN_HORIZON * abs(self.tf - self.t0), INF)

    def interval_fractions(self) -> np.ndarray:
        """Relative interval widths, summing to one."""
        if self.mesh is None:
            return np.full(self.N, 1.0 / self.N)
        m = np.asarray(self.mesh, dtype=float)
        return m / m.sum()


class Problem:
    """A co-design optimal-control problem declared with CasADi SX symbols.

    Declare symbols with `state`, `algebraic`, `control`, `design`, `parameter`, `data`; the
    returned SX symbols are used in expressions given to `set_dynamics`, `set_algebraic`,
    `path_constraint`, `lagrange`, ... `initial(x)`, `final(x)` (states and algebraics) and
    `final_time` give symbols for boundary and Mayer terms.
    """

    def __init__(self, name: str = "problem") -> None:
        self.name = name
        self.t = ca.SX.sym("t")
        self.final_time = ca.SX.sym("tf")
        self.variables: dict[str, Variable] = {}
        self._rhs: dict[str, ca.SX] = {}
        self._residuals: dict[str, ca.SX] = {}
        self._residual_scales: dict[str, float] = {}
        self._derived: dict[str, ca.SX] = {}
        self._x0: dict[str, ca.SX] = {}
        self._xf: dict[str, ca.SX] = {}
        self.costs: list[CostTerm] = []
        self.constraints: list[Constraint] = []
        self.scenarios: list[Scenario] = []
        self.design_groups: list[str] = []
        self.extensions = Extensions()

    # ---- extension points of a model component ------------------------------------------
    def extend(self, **points: Callable) -> None:
        """Fill extension points (see `Extensions`): `problem.extend(validation=fn)`."""
        known = [f.name for f in fields(Extensions)]
        for name, fn in points.items():
            if name not in known:
                close = difflib.get_close_matches(name, known, n=1, cutoff=0.6)
                hint = f"; did you mean {close[0]!r}?" if close else f" (known: {', '.join(known)})"
                raise ProblemError(f"problem {self.name!r}: no extension point {name!r}{hint}")
            if fn is not None and not callable(fn):
                raise ProblemError(f"problem {self.name!r}: extension {name!r} is not callable")
            setattr(self.extensions, name, fn)

    # ---- declarations -------------------------------------------------------------------
    def _declare(self, kind: str, name: str, **kw: Any) -> ca.SX:
        if not isinstance(name, str) or not name.isidentifier() or keyword.iskeyword(name):
            raise ProblemError(f"{kind} name {name!r} is not an identifier (or is a keyword)")
        if name in self.variables or name in ("t", "tf"):
            raise ProblemError(f"{kind} {name!r}: the name is already declared")
        lb, ub = _check_bounds(f"{kind} {name!r}", kw.pop("lb", -INF), kw.pop("ub", INF))
        init = float(kw.pop("init", 0.0) if kw.get("init") is not None else 0.0)
        kw.pop("init", None)
        if not math.isfinite(init):
            raise ProblemError(f"{kind} {name!r}: initial value {init} is not finite")
        scale = kw.pop("scale", None)
        scale = default_scale(lb, ub, init) if scale is None else float(scale)
        if not (math.isfinite(scale) and scale > 0):
            raise ProblemError(f"{kind} {name!r}: scale must be a positive finite number")
        sym = ca.SX.sym(name)
        self.variables[name] = Variable(name, kind, sym, lb=lb, ub=ub, init=init, scale=scale, **kw)
        return sym

    def state(
        self,
        name: str,
        lb: float = -INF,
        ub: float = INF,
        init: float | None = None,
        scale: float | None = None,
        unit: str = "",
    ) -> ca.SX:
        """A continuous state; its derivative is given with `set_dynamics`."""
        return self._declare("state", name, lb=lb, ub=ub, init=init, scale=scale, unit=unit)

    def algebraic(
        self,
        name: str,
        lb: float = -INF,
        ub: float = INF,
        init: float | None = None,
        scale: float | None = None,
        unit: str = "",
    ) -> ca.SX:
        """An algebraic variable z of an index-1 DAE: its value at every time solves the
        residual equation given with `set_algebraic` (0 = g(x, z, u, design, p, data, t), with
        dg/dz invertible). Usable wherever states are (dynamics, path, Lagrange terms,
        `initial(z)` / `final(z)` in boundary and Mayer terms)."""
        return self._declare("algebraic", name, lb=lb, ub=ub, init=init, scale=scale, unit=unit)

    def control(
        self,
        name: str,
        lb: float = -INF,
        ub: float = INF,
        init: float | None = None,
        scale: float | None = None,
        hold: int | None = None,
        unit: str = "",
        parameterization: str | None = None,
        rate: float | None = None,
    ) -> ca.SX:
        """A control input. `parameterization`: ``constant`` (piecewise constant), ``linear``
        (continuous, linear in each interval) or ``node`` (values at the scheme's collocation
        nodes); None: the scheme's default (node; linear for trapezoidal). `hold`: held over
        `hold` grid intervals, which implies constant. `rate`: |du/dt| <= rate (linear, node).
        """
        from .transcription.controls import KINDS

        what = f"control {name!r}"
        if parameterization is not None and parameterization not in KINDS:
            raise ProblemError(
                f"{what}: parameterization {parameterization!r} is not one of {', '.join(KINDS)}"
            )
        if hold is not None:
            if isinstance(hold, bool) or int(hold) != hold or hold < 1:
                raise ProblemError(f"{what}: hold must be a positive integer, got {hold}")
            if parameterization not in (None, "constant"):
                raise ProblemError(
                    f"{what}: hold holds the input constant; it cannot be {parameterization}"
                )
            parameterization = "constant"
        if rate is not None:
            r = float(rate)
            if not (math.isfinite(r) and r > 0):
                raise ProblemError(f"{what}: rate bound must be a positive number, got {rate}")
            if parameterization == "constant":
                raise ProblemError(
                    f"{what}: a piecewise-constant input has no rate; use linear or node"
                )
            rate = r
        return self._declare(
            "control",
            name,
            lb=lb,
            ub=ub,
            init=init,
            scale=scale,
            hold=int(hold or 1),
            unit=unit,
            parameterization=parameterization,
            rate=rate,
        )

    def design(
        self,
        name: str,
        group: str = "plant",
        lb: float = -INF,
        ub: float = INF,
        init: float | None = None,
        scale: float | None = None,
        unit: str = "",
    ) -> ca.SX:
        """A static design variable shared by all scenarios, in a named group (plant, control)."""
        if not isinstance(group, str) or not group.isidentifier():
            raise ProblemError(f"design {name!r}: group {group!r} is not an identifier")
        lb, ub = _check_bounds(f"design {name!r}", lb, ub)
        if init is None:
            finite = [v for v in (lb, ub) if math.isfinite(v)]
            init = sum(finite) / len(finite) if len(finite) == 2 else (finite[0] if finite else 0)
        if not lb <= init <= ub:
            raise ProblemError(
                f"design {name!r}: initial value {init:g} is outside [{lb:g}, {ub:g}]"
            )
        if group not in self.design_groups:
            self.design_groups.append(group)
        return self._declare(
            "design", name, lb=lb, ub=ub, init=init, scale=scale, group=group, unit=unit
        )

    def parameter(self, name: str, value: float, unit: str = "") -> ca.SX:
        """A fixed parameter (an NLP parameter: changing it needs no rebuild)."""
        return self._declare("parameter", name, init=value, unit=unit)

    def derived(self, name: str, expr: Any, unit: str = "") -> ca.SX:
        """A quantity computed from design variables and parameters only (a spring rate from the
        wire and coil sizes, say). It is evaluated once per NLP, not at every grid point."""
        e = self._scalar_expr(f"derived {name!r}", expr)
        sym = self._declare("derived", name, unit=unit)
        self._derived[name] = e
        return sym

    def data(self, name: str, unit: str = "") -> ca.SX:
        """A time-series input whose values each scenario gives; sampled on the grid."""
        return self._declare("data", name, unit=unit)

    # ---- symbols for boundary terms -----------------------------------------------------
    def _state_name(self, x: ca.SX | str, kinds: tuple[str, ...] = ("state",)) -> str:
        name = x if isinstance(x, str) else (x.name() if x.is_symbolic() else None)
        if name is None or name not in self.variables or self.variables[name].kind not in kinds:
            raise ProblemError(f"{x!r} is not a declared {' or '.join(kinds)}")
        return name

    def initial(self, x: ca.SX | str) -> ca.SX:
        """Symbol of state (or algebraic) x at the initial time of a scenario."""
        n = self._state_name(x, ("state", "algebraic"))
        return self._x0.setdefault(n, ca.SX.sym(n + "_0"))

    def final(self, x: ca.SX | str) -> ca.SX:
        """Symbol of state (or algebraic) x at the final time of a scenario."""
        n = self._state_name(x, ("state", "algebraic"))
        return self._xf.setdefault(n, ca.SX.sym(n + "_f"))

    # ---- equations ------------------------------------------------------------------------
    def set_dynamics(self, x: ca.SX | str | Mapping, rhs: Any = None) -> None:
        """Set dx/dt = rhs for a state (or for several: a mapping state -> rhs)."""
        if isinstance(x, Mapping):
            for k, v in x.items():
                self.set_dynamics(k, v)
            return
        n = self._state_name(x)
        self._rhs[n] = self._scalar_expr(f"dynamics of {n!r}", rhs)

    def set_algebraic(
        self, z: ca.SX | str | Mapping, residual: Any = None, scale: float | None = None
    ) -> None:
        """Set the residual equation 0 = residual of an algebraic variable (or of several: a
        mapping algebraic -> residual). The residual may depend on states, algebraics,
        controls, design, parameters, data and t; it must be solvable for its algebraic
        (index 1: the Jacobian of all residuals with respect to all algebraics invertible).
        `scale`: the residual's typical magnitude (the NLP divides the equation by it; 1 if
        not given)."""
        if isinstance(z, Mapping):
            for k, v in z.items():
                self.set_algebraic(k, v, scale)
            return
        n = self._state_name(z, ("algebraic",))
        self._residuals[n] = self._scalar_expr(f"algebraic equation of {n!r}", residual)
        if scale is not None:
            sc = float(scale)
            if not (math.isfinite(sc) and sc > 0):
                raise ProblemError(f"algebraic equation of {n!r}: scale must be positive")
            self._residual_scales[n] = sc

    def has_equation(self, name: str) -> bool:
        """Whether the algebraic variable `name` has its equation."""
        return name in self._residuals

    def residual_scale(self, name: str) -> float:
        """The scale of an algebraic's residual equation (1 unless given)."""
        return self._residual_scales.get(name, 1.0)

    def _scalar_expr(self, what: str, expr: Any) -> ca.SX:
        e = ca.SX(expr) if not isinstance(expr, ca.SX) else expr
        if e.numel() != 1:
            raise ProblemError(f"{what}: expected a scalar expression, got shape {e.shape}")
        return e

    def _vector(self, what: str, expr: Any) -> ca.SX:
        if isinstance(expr, (list, tuple)):
            expr = ca.vertcat(*expr)
        e = ca.SX(expr) if not isinstance(expr, ca.SX) else expr
        if e.numel() == 0:
            raise ProblemError(f"{what}: empty expression")
        return ca.vec(e)

    def _scenario_names(self, what: str, scenarios: Sequence[str] | str | None):
        if scenarios is None:
            return None
        if isinstance(scenarios, str):
            scenarios = (scenarios,)
        return tuple(scenarios)

    def _bound_array(self, what: str, value: Any, n: int, default: float) -> np.ndarray:
        a = np.full(n, default) if value is None else np.asarray(value, dtype=float).ravel()
        if a.size == 1:
            a = np.full(n, float(a[0]))
        if a.size != n:
            raise ProblemError(f"{what}: bound has {a.size} entries, the expression has {n}")
        if np.isnan(a).any():
            raise ProblemError(f"{what}: bound is NaN")
        return a

    def _constraint(
        self, kind: str, name: str, expr: Any, lb: Any, ub: Any, scale: Any, scenarios: Any
    ) -> None:
        what = f"{kind} constraint {name!r}"
        if any(c.name == name for c in self.constraints):
            raise ProblemError(f"{what}: the name is already used")
        e = self._vector(what, expr)
        n = int(e.numel())
        lo = self._bound_array(what, lb, n, -INF)
        hi = self._bound_array(what, ub, n, INF)
        bad = np.nonzero(lo > hi)[0]
        if bad.size:
            i = int(bad[0])
            raise ProblemError(f"{what}: lower bound {lo[i]:g} is above upper bound {hi[i]:g}")
        if scale is None:
            mags = np.where(np.isfinite(lo), np.abs(lo), 0.0)
            mags = np.maximum(mags, np.where(np.isfinite(hi), np.abs(hi), 0.0))
            sc = np.where(mags > 0, mags, 1.0)
        else:
            sc = self._bound_array(what, scale, n, 1.0)
            if (sc <= 0).any() or not np.isfinite(sc).all():
                raise ProblemError(f"{what}: scale must be positive and finite")
        self.constraints.append(
            Constraint(name, kind, e, lo, hi, sc, self._scenario_names(what, scenarios))
        )

    def path_constraint(
        self,
        name: str,
        expr: Any,
        lb: Any = None,
        ub: Any = None,
        scale: Any = None,
        scenarios: Sequence[str] | str | None = None,
    ) -> None:
        """lb <= expr(x, u, design, p, data, t) <= ub at every grid point."""
        self._constraint("path", name, expr, lb, ub, scale, scenarios)

    def boundary_constraint(
        self,
        name: str,
        expr: Any,
        lb: Any = None,
        ub: Any = None,
        scale: Any = None,
        scenarios: Sequence[str] | str | None = None,
    ) -> None:
        """lb <= expr(initial(x), final(x), design, p, tf) <= ub, once per scenario."""
        self._constraint("boundary", name, expr, lb, ub, scale, scenarios)

    def design_constraint(
        self, name: str, expr: Any, lb: Any = None, ub: Any = None, scale: Any = None
    ) -> None:
        """lb <= expr(design, p) <= ub, once for the whole problem."""
        self._constraint("design", name, expr, lb, ub, scale, None)

    def lagrange(
        self,
        name: str,
        expr: Any,
        weight: float = 1.0,
        scenarios: Sequence[str] | str | None = None,
    ) -> None:
        """Cost term weight * integral of expr(x, u, design, p, data, t) dt over each scenario."""
        self._cost("lagrange", name, expr, weight, scenarios)

    def mayer(
        self,
        name: str,
        expr: Any,
        weight: float = 1.0,
        scenarios: Sequence[str] | str | None = None,
    ) -> None:
        """Cost term weight * expr(initial(x), final(x), design, p, tf) in each scenario."""
        self._cost("mayer", name, expr, weight, scenarios)

    def _cost(self, kind, name, expr, weight, scenarios) -> None:
        if any(c.name == name for c in self.costs):
            raise ProblemError(f"cost term {name!r}: the name is already used")
        w = float(weight)
        if not math.isfinite(w):
            raise ProblemError(f"cost term {name!r}: weight is not finite")
        e = self._scalar_expr(f"cost term {name!r}", expr)
        self.costs.append(CostTerm(name, kind, e, w, self._scenario_names(name, scenarios)))

    def scenario(self, name: str, tf: float, N: int, **kw: Any) -> Scenario:
        """Add a scenario (see `Scenario` for the keywords)."""
        if any(s.name == name for s in self.scenarios):
            raise ProblemError(f"scenario {name!r}: the name is already used")
        sc = Scenario(name=name, tf=tf, N=N, **kw)
        self.scenarios.append(sc)
        return sc

    # ---- views used by transcriptions ----------------------------------------------------
    def of_kind(self, kind: str) -> list[Variable]:
        """The declared variables of one kind, in order."""
        return [v for v in self.variables.values() if v.kind == kind]

    @property
    def states(self) -> list[Variable]:
        """The states, in declaration order."""
        return self.of_kind("state")

    @property
    def algebraics(self) -> list[Variable]:
        """The algebraic variables, in declaration order."""
        return self.of_kind("algebraic")

    @property
    def controls(self) -> list[Variable]:
        """The controls, in declaration order."""
        return self.of_kind("control")

    @property
    def designs(self) -> list[Variable]:
        """The design variables, in declaration order."""
        return self.of_kind("design")

    @property
    def parameters(self) -> list[Variable]:
        """The fixed parameters, in declaration order."""
        return self.of_kind("parameter")

    @property
    def data_inputs(self) -> list[Variable]:
        """The data inputs, in declaration order."""
        return self.of_kind("data")

    def initial_design(self) -> dict[str, float]:
        """Where the design starts: a scenario's `guess` of a design variable, else its `init`
        (scenarios that guess it must agree: `validate`)."""
        out = {v.name: v.init for v in self.designs}
        for s in self.scenarios:
            for n, g in s.guess.items():
                if n in out:
                    out[n] = float(g)
        return out

    def syms(self, kind: str) -> ca.SX:
        """The symbols of one kind stacked into a column (empty 0 x 1 if none)."""
        return (
            ca.vertcat(*[v.sym for v in self.of_kind(kind)]) if self.of_kind(kind) else ca.SX(0, 1)
        )

    def parameter_syms(self) -> ca.SX:
        """Parameters, then derived quantities: the `p` argument of every model Function."""
        return ca.vertcat(self.syms("parameter"), self.syms("derived"))

    def derived_function(self) -> ca.Function:
        """Function(design, parameters) -> derived quantities, in declaration order."""
        d, p = self.syms("design"), self.syms("parameter")
        vals: list[ca.SX] = []
        done: list[ca.SX] = []
        for v in self.of_kind("derived"):
            e = self._derived[v.name]
            if done:
                e = ca.substitute([e], done, vals)[0]
            vals.append(e)
            done.append(v.sym)
        out = ca.vertcat(*vals) if vals else ca.SX(0, 1)
        return ca.Function("derived", [d, p], [out], ["d", "p"], ["derived"])

    def boundary_syms(self) -> tuple[ca.SX, ca.SX]:
        """Vectors of initial and final symbols: one per state in state order, then one per
        algebraic in declaration order."""
        ends = [*self.states, *self.algebraics]
        x0 = ca.vertcat(*[self.initial(v.name) for v in ends])
        xf = ca.vertcat(*[self.final(v.name) for v in ends])
        return x0, xf

    def rhs(self) -> ca.SX:
        """The dynamics, one row per state in declaration order."""
        missing = [v.name for v in self.states if v.name not in self._rhs]
        if missing:
            raise ProblemError(f"state {missing[0]!r} has no dynamics")
        return ca.vertcat(*[self._rhs[v.name] for v in self.states])

    def residuals(self) -> ca.SX:
        """The algebraic equations 0 = g, one per algebraic in declaration order."""
        missing = [v.name for v in self.algebraics if v.name not in self._residuals]
        if missing:
            raise ProblemError(f"algebraic {missing[0]!r} has no equation (set_algebraic)")
        zs = self.algebraics
        return ca.vertcat(*[self._residuals[v.name] for v in zs]) if zs else ca.SX(0, 1)

    def validate(self) -> None:
        """Check the definition as a whole; raise ProblemError naming the first fault."""
        if not self.states:
            raise ProblemError(f"problem {self.name!r}: no state declared")
        if not self.scenarios:
            raise ProblemError(f"problem {self.name!r}: no scenario declared")
        self.rhs()
        g = self.residuals()
        names = {s.name for s in self.scenarios}
        for item in [*self.costs, *self.constraints]:
            for s in item.scenarios or ():
                if s not in names:
                    raise ProblemError(f"{item.name!r}: unknown scenario {s!r}")
        allowed = self._allowed_symbols()
        for item, where in (
            [(c, "path") for c in self.constraints if c.kind == "path"]
            + [(c, "lagrange") for c in self.costs if c.kind == "lagrange"]
            + [(c, "boundary") for c in self.constraints if c.kind == "boundary"]
            + [(c, "mayer") for c in self.costs if c.kind == "mayer"]
            + [(c, "design") for c in self.constraints if c.kind == "design"]
        ):
            self._check_free(
                f"{where} {'cost term' if where in ('lagrange', 'mayer') else 'constraint'} "
                f"{item.name!r}",
                item.expr,
                allowed[where],
            )
        for n, e in self._rhs.items():
            self._check_free(f"dynamics of {n!r}", e, allowed["path"])
        for n, e in self._residuals.items():
            self._check_free(f"algebraic equation of {n!r}", e, allowed["path"])
        self.check_index_one(g)
        earlier = {v.name for v in self.designs} | {v.name for v in self.parameters}
        for v in self.of_kind("derived"):
            self._check_free(f"derived {v.name!r}", self._derived[v.name], earlier)
            earlier.add(v.name)
        if not self.costs:
            raise ProblemError(f"problem {self.name!r}: no cost term")
        for s in self.scenarios:
            self._validate_scenario(s)
        self._validate_design_guesses()

    def _validate_design_guesses(self) -> None:
        """A scenario's guess of a design variable is one number within its bounds, the same in
        every scenario that gives one (the design is shared)."""
        seen: dict[str, tuple[str, float]] = {}
        for s in self.scenarios:
            for n, g in s.guess.items():
                v = self.variables[n]
                if v.kind != "design":
                    continue
                try:
                    x = float(g)
                except (TypeError, ValueError):
                    raise ProblemError(
                        f"scenario {s.name!r}.guess.{n}: the guess of a design variable is one "
                        "number"
                    ) from None
                if not (math.isfinite(x) and v.lb <= x <= v.ub):
                    raise ProblemError(
                        f"scenario {s.name!r}.guess.{n}: {x:g} is outside [{v.lb:g}, {v.ub:g}]"
                    )
                if n in seen and seen[n][1] != x:
                    raise ProblemError(
                        f"scenario {s.name!r}.guess.{n}: {x:g}, but scenario {seen[n][0]!r} "
                        f"guesses {seen[n][1]:g} (the design is shared by every scenario)"
                    )
                seen[n] = (s.name, x)

    def _allowed_symbols(self) -> dict[str, set[str]]:
        by_kind = {
            k: {v.name for v in self.of_kind(k)}
            for k in ("state", "algebraic", "control", "design", "parameter", "data", "derived")
        }
        static = by_kind["design"] | by_kind["parameter"] | by_kind["derived"]
        inner = by_kind["state"] | by_kind["algebraic"] | by_kind["control"] | static
        inner |= by_kind["data"] | {"t"}
        ends = {s.name() for s in self._x0.values()} | {s.name() for s in self._xf.values()}
        ends |= static | {"tf"}
        return {
            "path": inner,
            "lagrange": inner,
            "boundary": ends,
            "mayer": ends,
            "design": static,
        }

    def check_index_one(self, g: ca.SX | None = None) -> None:
        """Every algebraic must appear in the residuals (structurally: dg/dz has full rank)."""
        zs = self.algebraics
        g = self.residuals() if g is None else g
        if not zs:
            return
        sp = ca.jacobian(g, self.syms("algebraic")).sparsity()
        rank = ca.sprank(sp)
        if rank < len(zs):
            used = set(sp.get_col())
            lost = [v.name for i, v in enumerate(zs) if i not in used]
            who = (
                f"algebraic {lost[0]!r} appears in no algebraic equation"
                if lost
                else (
                    "the algebraic equations cannot be solved for every algebraic (structurally "
                    "singular: two equations for one variable?)"
                )
            )
            raise ProblemError(f"problem {self.name!r}: {who} (index-1 DAE needed)")

    @staticmethod
    def _check_free(what: str, expr: ca.SX, allowed: set[str]) -> None:
        for s in ca.symvar(expr):
            if s.name() not in allowed:
                raise ProblemError(f"{what}: symbol {s.name()!r} is not allowed here")

    def _validate_scenario(self, s: Scenario) -> None:
        w = f"scenario {s.name!r}"
        if int(s.N) != s.N or s.N <= 0:
            raise ProblemError(f"{w}: N must be a positive integer, got {s.N}")
        if not (math.isfinite(s.tf) and s.tf > s.t0):
            raise ProblemError(f"{w}: tf must be finite and greater than t0, got {s.tf}")
        if not math.isfinite(s.weight) or s.weight < 0:
            raise ProblemError(f"{w}: weight must be finite and non-negative")
        if s.mesh is not None:
            m = np.asarray(s.mesh, dtype=float)
            if m.shape != (s.N,) or not (m > 0).all() or not np.isfinite(m).all():
                raise ProblemError(f"{w}: mesh must hold N positive interval widths")
        if s.free_tf:
            lo, hi = _check_bounds(f"{w} tf_bounds", *s.tf_bounds)
            if not lo > s.t0:
                raise ProblemError(
                    f"{w}: tf_bounds: the lower bound {lo:g} is not after t0 = {s.t0:g} (the "
                    "horizon would be empty or negative)"
                )
            if not lo <= s.tf <= hi:
                raise ProblemError(f"{w}: the guess tf = {s.tf} is outside tf_bounds")
            if self.data_inputs:
                raise ProblemError(f"{w}: data inputs need a fixed final time")
        for n in self.data_inputs:
            if n.name not in s.data:
                raise ProblemError(f"{w}: no values given for data input {n.name!r}")
        for key, kinds in SCENARIO_KEY_KINDS:
            for n in getattr(s, key):
                v = self.variables.get(n)
                if v is None or v.kind not in kinds:
                    raise ProblemError(f"{w}.{key}: {n!r} is not a declared {'/'.join(kinds)}")
        for n, (lo, hi) in s.bounds.items():
            _check_bounds(f"{w}.bounds.{n}", lo, hi)
        for key in ("initial", "final", "parameters"):
            for n, v in getattr(s, key).items():
                if not math.isfinite(float(v)):
                    raise ProblemError(f"{w}.{key}.{n}: value {v} is not finite")
