"""The YAML problem file as pydantic models: every key, its type and its default.

`validate_tree` checks a parsed YAML tree and returns a `ProblemFile`, or raises `SchemaError`
holding each fault as (key path, message). Numbers may be written as constant expressions of the
file's parameters and `pi` (e.g. `ub: pi/2`); they are evaluated here, so the validated file holds
plain floats. Cross-key checks (lb <= ub, names that must be declared) are the loader's.
"""

from __future__ import annotations

import math
import types
import typing
from collections.abc import Mapping
from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, ValidationError, ValidationInfo, model_validator
from pydantic.functional_validators import PlainValidator
from pydantic_core import PydanticCustomError

from ..errors import InputError
from ..transcription import SCHEMES
from .expressions import did_you_mean, evaluate_constant

#: the registered strategies (codesign_ocp.strategies; a test keeps the two lists equal)
STRATEGIES = (
    "passive",
    "sequential",
    "iterative",
    "nested",
    "nested_qp",
    "nested_mpc",
    "simultaneous",
    "continuation",
)
#: IPOPT options written into the resolved configuration unless the file sets them
DEFAULT_IPOPT = {"tol": 1e-8, "max_iter": 3000}

Loc = tuple[str | int, ...]


class SchemaError(Exception):
    """The tree does not match the schema: `errors` lists (key path, message), first first."""

    def __init__(self, errors: list[tuple[Loc, str]]) -> None:
        self.errors = errors
        super().__init__("; ".join(f"{format_loc(loc)}: {msg}" for loc, msg in errors))


def format_loc(loc: Loc) -> str:
    """A key path as written in messages: `scenarios[0].N`."""
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def show(value: Any) -> str:
    """A value as quoted in a message."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, Mapping):
        return "a mapping"
    if isinstance(value, list | tuple):
        return "a list"
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _fault(message: str) -> PydanticCustomError:
    return PydanticCustomError("codesign", "{message}", {"message": message})


# ---- scalar types with their own messages -------------------------------------------------
def _number(
    value: Any,
    info: ValidationInfo | None,
    *,
    allow_inf: bool = False,
    positive: bool = False,
    nonnegative: bool = False,
) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise _fault(f"must be a number, got {show(value)}")
    if isinstance(value, str):
        try:
            v = float(value)
        except ValueError:
            numbers = dict((info.context or {}).get("numbers", {})) if info else {}
            try:
                v = evaluate_constant(value, numbers)
            except InputError as e:
                raise _fault(f"must be a number or a constant expression: {e.message}") from None
    else:
        try:
            v = float(value)
        except OverflowError:
            raise _fault(f"the number {show(value)} is too large") from None
    if math.isnan(v) or (math.isinf(v) and not allow_inf):
        raise _fault(f"must be a finite number, got {show(value)}")
    if positive and not v > 0:
        raise _fault(f"must be a positive number, got {show(value)}")
    if nonnegative and not v >= 0:
        raise _fault(f"must be a non-negative number, got {show(value)}")
    return v


def _bound(value: Any, info: ValidationInfo) -> float | None:
    return None if value is None else _number(value, info, allow_inf=True)


def _expr(value: Any) -> str | float:
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise _fault(f"must be an expression (a string or a number), got {show(value)}")
    if isinstance(value, str) and not value.strip():
        raise _fault("must be an expression, got an empty string")
    if isinstance(value, float) and not math.isfinite(value):
        raise _fault(f"must be a finite number, got {show(value)}")
    if isinstance(value, int):
        try:
            return float(value)  # `x: 0` in dynamics; an int is not what the schema stores
        except OverflowError:
            raise _fault(f"the number {show(value)} is too large") from None
    return value


def _positive_int(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
        raise _fault(f"must be a positive integer, got {show(value)}")
    return value


def _name(value: Any) -> str:
    if not isinstance(value, str) or not value.isidentifier():
        raise _fault(f"must be a name (letters, digits, _), got {show(value)}")
    return value


def _pair(value: Any, info: ValidationInfo) -> tuple[float, float]:
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise _fault(f"must be a list [lower, upper], got {show(value)}")
    lo, hi = (
        -math.inf if value[0] is None else _number(value[0], info, allow_inf=True),
        math.inf if value[1] is None else _number(value[1], info, allow_inf=True),
    )
    if lo > hi:
        raise _fault(f"lower bound {lo:g} is above upper bound {hi:g}")
    return lo, hi


def _column(value: Any) -> str | int:
    if isinstance(value, bool) or not isinstance(value, str | int):
        raise _fault(f"must be a column name or a 0-based column index, got {show(value)}")
    return value


def _choice(what: str, options: tuple[str, ...]):
    def check(value: Any) -> str:
        if not isinstance(value, str) or value not in options:
            hint = did_you_mean(value, options) if isinstance(value, str) else ""
            raise _fault(f"unknown {what} {show(value)}{hint} (choose one of {', '.join(options)})")
        return value

    return check


def _at_least_two(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 2:
        raise _fault(f"must be an integer of at least 2, got {show(value)}")
    return value


def _degree(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 9:
        raise _fault(f"must be an integer from 1 to 9, got {show(value)}")
    return value


def _option_value(value: Any) -> str | int | float:
    if isinstance(value, bool):
        return "yes" if value else "no"  # IPOPT spells its switches yes / no
    if isinstance(value, str):
        try:
            return float(value) if any(c in value for c in ".eE") else int(value)
        except ValueError:
            return value
    if isinstance(value, int | float):
        if isinstance(value, float) and math.isnan(value):
            raise _fault("must not be NaN")
        return value
    raise _fault(f"must be a number or a string, got {show(value)}")


Number = Annotated[float, PlainValidator(_number)]
PositiveNumber = Annotated[float, PlainValidator(lambda v, i: _number(v, i, positive=True))]
NonNegative = Annotated[float, PlainValidator(lambda v, i: _number(v, i, nonnegative=True))]
Bound = Annotated[float | None, PlainValidator(_bound)]
Expr = Annotated[str | float, PlainValidator(_expr)]
PositiveInt = Annotated[int, PlainValidator(_positive_int)]
Name = Annotated[str, PlainValidator(_name)]
Pair = Annotated[tuple[float, float], PlainValidator(_pair)]
Column = Annotated[str | int, PlainValidator(_column)]
Scheme = Annotated[str, PlainValidator(_choice("transcription scheme", tuple(SCHEMES)))]
Strategy = Annotated[str, PlainValidator(_choice("strategy", STRATEGIES))]
Degree = Annotated[int, PlainValidator(_degree)]
Parameterization = Annotated[
    str, PlainValidator(_choice("control parameterization", ("constant", "linear", "node")))
]
Extrapolate = Annotated[str, PlainValidator(_choice("extrapolation", ("hold",)))]
OptionValue = Annotated[str | int | float, PlainValidator(_option_value)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)

    @model_validator(mode="before")
    @classmethod
    def _null_is_empty(cls, data: Any) -> Any:
        return {} if data is None else data


# ---- declarations ---------------------------------------------------------------------
class StateSpec(_Model):
    """A state: bounds (null = unbounded), initial guess, scale (default: from bounds), unit."""

    lb: Bound = None
    ub: Bound = None
    init: Number | None = None
    scale: PositiveNumber | None = None
    unit: str = ""


class AlgebraicSpec(StateSpec):
    """An algebraic variable (index-1 DAE): its equation 0 = expr is given in `equations`;
    `residual_scale`: the equation's typical magnitude (default 1)."""

    residual_scale: PositiveNumber | None = None


class ControlSpec(StateSpec):
    """A control input: its parameterization (default: the scheme's), `hold` (held over that
    many grid intervals: piecewise constant) and a bound on its rate |du/dt|."""

    parameterization: Parameterization | None = None
    hold: PositiveInt | None = None
    rate: PositiveNumber | None = None


class DesignSpec(StateSpec):
    """A static design variable in a group (plant, control, ...); init default: mid-range."""

    group: Name = "plant"


class DataSpec(_Model):
    """A time-series input; its values are given per scenario."""

    unit: str = ""


class ConstraintSpec(_Model):
    """lb <= expr <= ub (at every grid point, at the ends, or once for the design)."""

    name: Name | None = None
    expr: Expr
    lb: Bound = None
    ub: Bound = None
    scale: PositiveNumber | None = None
    scenarios: list[str] | None = None


class CostSpec(_Model):
    """A named cost term: weight * integral of expr (lagrange) or weight * expr (mayer)."""

    name: Name | None = None
    expr: Expr
    weight: Number = 1.0
    scenarios: list[str] | None = None


class Constraints(_Model):
    path: list[ConstraintSpec] = []
    boundary: list[ConstraintSpec] = []
    design: list[ConstraintSpec] = []


class Cost(_Model):
    lagrange: list[CostSpec] = []
    mayer: list[CostSpec] = []


# ---- scenarios ------------------------------------------------------------------------
class SourceSpec(_Model):
    """Values over time: a constant, a table t / values, or two columns of a CSV file.

    A bare number is short for `{constant: number}`. A data table must cover the scenario's
    horizon unless `extrapolate: hold` says to hold its first and last values beyond it.
    """

    constant: Number | None = None
    t: list[Number] | None = None
    values: list[Number] | None = None
    table: str | None = None
    columns: list[Column] | None = None
    extrapolate: Extrapolate | None = None

    @model_validator(mode="before")
    @classmethod
    def _shorthand(cls, data: Any) -> Any:
        return data if isinstance(data, Mapping) or data is None else {"constant": data}


class ScenarioSpec(_Model):
    """One case: horizon, grid, weight, data, parameter values, end conditions, guess."""

    name: Name | None = None
    tf: Number
    N: PositiveInt
    weight: NonNegative = 1.0
    free_tf: bool = False
    tf_bounds: Pair | None = None
    t0: Number = 0.0
    mesh: list[PositiveNumber] | None = None
    data: dict[str, SourceSpec] = {}
    parameters: dict[str, Number] = {}
    initial: dict[str, Number] = {}
    final: dict[str, Number] = {}
    bounds: dict[str, Pair] = {}
    guess: dict[str, SourceSpec] = {}


# ---- how to solve -----------------------------------------------------------------------
def _lift(value: Any) -> bool | str:
    if isinstance(value, bool) or value == "auto":
        return value
    raise _fault(f"must be true, false or auto, got {show(value)}")


class TranscriptionSpec(_Model):
    """The collocation scheme; `lift_designs`: copy the design to blocks of `lift_block`
    intervals (a banded Hessian, more variables; auto: not lifted, see `TranscribedNLP`)."""

    scheme: Scheme = "radau"
    degree: Degree = 3
    lift_designs: Annotated[bool | str, PlainValidator(_lift)] = "auto"
    lift_block: PositiveInt = 1


class RefineSpec(_Model):
    """Mesh refinement (codesign_ocp.refine): split intervals whose estimated relative error
    exceeds tol, for at most max_rounds rounds, each interval into at most max_split."""

    tol: PositiveNumber = 1e-6
    max_rounds: PositiveInt = 5
    max_split: Annotated[int, PlainValidator(_at_least_two)] = 4


class SolverSpec(_Model):
    """IPOPT options by their IPOPT names, and CasADi's expand (SX evaluation of the NLP)."""

    ipopt: dict[str, OptionValue] = Field(default_factory=lambda: dict(DEFAULT_IPOPT))
    expand: bool = True
    #: how the constraint Jacobian and Lagrangian Hessian are formed (without expand):
    #: casadi (CasADi's AD of the NLP graph), blocks (each mapped model Function differentiated
    #: once, in SX), compiled (blocks compiled by gcc, kept between runs)
    derivatives: Literal["auto", "casadi", "blocks", "compiled"] = "auto"
    #: IPOPT options of warm-started solves only (continuation, design steps), over the
    #: defaults of codesign_ocp.solver.WARM_START
    warm_start: dict[str, OptionValue] = Field(default_factory=dict)
    #: mesh refinement rounds (null: solve on the given mesh only)
    refine: RefineSpec | None = None
    #: wall-clock limit of a whole solve command (every stage of its strategy) [s]
    time_limit_s: PositiveNumber | None = None

    @model_validator(mode="after")
    def _defaults(self) -> SolverSpec:
        self.ipopt = {**DEFAULT_IPOPT, **self.ipopt}
        return self


class _Named(_Model):
    @model_validator(mode="before")
    @classmethod
    def _shorthand(cls, data: Any) -> Any:
        return {"name": data} if isinstance(data, str) else data


class StrategySpec(_Named):
    """A co-design strategy by name, with its options; a bare name is short for {name: ...}."""

    name: Strategy = "simultaneous"
    options: dict[str, Any] = {}


class ModelSpec(_Named):
    """A model component from the registry; a bare name is short for {name: ...}."""

    name: str
    options: dict[str, Any] = {}


class OutputSpec(_Model):
    dir: str | None = None


class ReferenceSpec(_Model):
    """A known optimum that tools may compare against."""

    value: Number | None = None
    source: str = ""
    rtol: PositiveNumber = 1e-3
    design: dict[str, Number] = {}


class ProblemFile(_Model):
    """A whole problem file."""

    name: Name | None = None
    description: str = ""
    reference: ReferenceSpec | None = None
    model: ModelSpec | None = None
    parameters: dict[str, Number] = {}
    states: dict[str, StateSpec] = {}
    algebraic: dict[str, AlgebraicSpec] = {}
    controls: dict[str, ControlSpec] = {}
    design: dict[str, DesignSpec] = {}
    data: dict[str, DataSpec] = {}
    expressions: dict[str, Expr] = {}
    dynamics: dict[str, Expr] = {}
    equations: dict[str, Expr] = {}
    constraints: Constraints = Constraints()
    cost: Cost = Cost()
    scenarios: list[ScenarioSpec] = []
    transcription: TranscriptionSpec = TranscriptionSpec()
    solver: SolverSpec = SolverSpec()
    strategy: StrategySpec = StrategySpec()
    output: OutputSpec = OutputSpec()


# ---- validation with messages ------------------------------------------------------------
def _unwrap(tp: Any) -> Any:
    while True:
        origin = typing.get_origin(tp)
        if origin is Annotated:
            tp = typing.get_args(tp)[0]
        elif origin in (Union, types.UnionType):
            args = [a for a in typing.get_args(tp) if a is not type(None)]
            if len(args) != 1:
                return tp
            tp = args[0]
        else:
            return tp


def keys_at(loc: Loc) -> list[str] | None:
    """The keys allowed in the mapping at `loc`, if it is a schema model."""
    tp: Any = ProblemFile
    for part in loc:
        tp = _unwrap(tp)
        if isinstance(tp, type) and issubclass(tp, BaseModel):
            field = tp.model_fields.get(str(part))
            if field is None:
                return None
            tp = field.annotation
        elif typing.get_origin(tp) in (dict, list):
            tp = typing.get_args(tp)[-1]
        else:
            return None
    tp = _unwrap(tp)
    return list(tp.model_fields) if isinstance(tp, type) and issubclass(tp, BaseModel) else None


def _message(err: dict) -> tuple[Loc, str]:
    loc, kind, value = tuple(err["loc"]), err["type"], err.get("input")
    if "[key]" in loc:
        loc = loc[: loc.index("[key]")]
        hint = (
            " (quote words YAML reads as true/false: 'on', 'no', ...)"
            if isinstance(loc[-1], bool)
            else ""
        )
        return loc, f"key {show(loc[-1])} must be a name (a string){hint}"
    if kind == "codesign":
        return loc, str(err["ctx"]["message"])
    if kind == "missing":
        return loc, f"missing required key {loc[-1]!r}"
    if kind == "extra_forbidden":
        allowed = keys_at(loc[:-1]) or []
        hint = did_you_mean(loc[-1], allowed)
        return loc, f"unknown key {str(loc[-1])!r}" + (
            hint or (f" (allowed: {', '.join(allowed)})" if allowed else "")
        )
    if kind in ("dict_type", "model_type", "model_attributes_type"):
        keys = keys_at(loc)
        what = f" (keys: {', '.join(keys)})" if keys else ""
        return loc, f"must be a mapping{what}, got {show(value)}"
    if kind in ("list_type", "tuple_type"):
        return loc, f"must be a list, got {show(value)}"
    if kind == "string_type":
        return loc, f"must be a string, got {show(value)}"
    if kind == "bool_type":
        return loc, f"must be true or false, got {show(value)}"
    return loc, f"{err['msg']}, got {show(value)}"


def validate_tree(tree: Any, numbers: Mapping[str, float] | None = None) -> ProblemFile:
    """Validate a parsed file; `numbers` are the parameter values constant expressions may use."""
    if not isinstance(tree, Mapping):
        raise SchemaError(
            [((), f"the file must hold a mapping of keys (name:, states:, ...), got {show(tree)}")]
        )
    try:
        return ProblemFile.model_validate(tree, context={"numbers": dict(numbers or {})})
    except ValidationError as e:
        raise SchemaError([_message(err) for err in e.errors()]) from None
