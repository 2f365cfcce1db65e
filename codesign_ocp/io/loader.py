"""YAML problem files to a `ProblemSpec`: the Problem and how to transcribe, solve and store it.

The file is read with YAML safe-load semantics, keeping the line of every key, so that each fault
is reported as `file:line: key.path: message` (an `InputError`). Overrides (`--set`) are applied
to the tree, the tree is validated by the schema, then the Problem is built: from the file's own
declarations, or from a registered model component that the file's declarations extend.
"""

from __future__ import annotations

import csv
import keyword
import math
import re
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import yaml

from ..errors import InputError, ProblemError
from ..models import registry
from ..problem import SCENARIO_KEY_KINDS, Problem
from .expressions import (
    ENDPOINT_FUNCTIONS,
    RESERVED,
    did_you_mean,
    evaluate_constant,
    free_symbols,
    parse_expression,
)
from .overrides import FLOAT_EXPONENT, Loc, apply_overrides
from .schema import ProblemFile, SchemaError, SourceSpec, format_loc, show, validate_tree

MAX_NODES = 200_000
_PLAIN_TAGS = ("tag:yaml.org,2002:map", "tag:yaml.org,2002:seq")


@dataclass
class ProblemSpec:
    """A loaded problem file: the Problem and everything needed to solve it."""

    path: Path
    config: dict  # resolved configuration, defaults filled in (config.resolved.yaml)
    problem: Problem
    transcription: dict  # {"scheme", "degree", "lift_designs", "lift_block"}
    solver_options: dict  # IPOPT options by bare IPOPT name, plus "expand"
    strategy: str
    strategy_options: dict
    output_dir: str | None
    #: mesh refinement {tol, max_rounds, max_split}, or None (solver.refine)
    refine: dict | None = None
    overrides: tuple[str, ...] = ()  # the `--set` texts it was loaded with
    time_limit_s: float | None = None  # wall-clock limit of a solve command [s]

    @property
    def name(self) -> str:
        """The problem name."""
        return self.config["name"]

    @property
    def description(self) -> str:
        """The file's description."""
        return self.config["description"]

    @property
    def reference(self) -> dict | None:
        """The file's reference optimum, if any."""
        return self.config["reference"]


# ---- reading YAML with lines ----------------------------------------------------------------
class YamlLoader(getattr(yaml, "CSafeLoader", yaml.SafeLoader)):  # libyaml's: 3x faster
    """SafeLoader that also reads YAML 1.2 floats such as 1e-8 (YAML 1.1 makes them strings)."""


YamlLoader.add_implicit_resolver("tag:yaml.org,2002:float", FLOAT_EXPONENT, list("-+0123456789."))


def read_yaml(path: Path) -> tuple[Any, dict[Loc, int]]:
    """The parsed tree of a YAML file and the line (1-based) of every key and list item."""
    file = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("file not found", file=file) from None
    except IsADirectoryError:
        raise InputError("is a directory, not a problem file", file=file) from None
    except UnicodeDecodeError as e:
        raise InputError(f"not UTF-8 text ({e.reason})", file=file) from None
    except OSError as e:
        raise InputError(f"cannot read the file: {e.strerror}", file=file) from None
    loader = YamlLoader(text)
    lines: dict[Loc, int] = {(): 1}
    try:
        node = loader.get_single_node()
        if node is None:
            raise InputError(
                "the file is empty (expected a mapping: name:, states:, ...)", file=file, line=1
            )
        lines[()] = node.start_mark.line + 1
        tree = _Tree(loader, lines, file).build(node, ())
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        what = e.problem or e.context or "syntax error"
        ctx = f" ({e.context})" if e.context and e.problem else ""
        kind = (
            "YAML error"
            if isinstance(e, yaml.constructor.ConstructorError)
            else "YAML syntax error"
        )
        line = mark.line + 1 if mark else None
        raise InputError(f"{kind}: {what}{ctx}", file=file, line=line) from None
    except yaml.YAMLError as e:
        raise InputError(f"YAML error: {e}", file=file) from None
    finally:
        loader.dispose()
    return tree, lines


class _Tree:
    """Builds Python values from the YAML node tree, recording lines and refusing duplicates."""

    def __init__(self, loader: YamlLoader, lines: dict[Loc, int], file: str) -> None:
        self.loader, self.lines, self.file = loader, lines, file
        self.count, self.stack = 0, set()

    def fail(self, node: yaml.Node, loc: Loc, message: str) -> InputError:
        return InputError(message, self.file, format_loc(loc) or None, node.start_mark.line + 1)

    def build(self, node: yaml.Node, loc: Loc) -> Any:
        self.count += 1
        if self.count > MAX_NODES:
            raise self.fail(node, loc, f"more than {MAX_NODES} values (aliases expanding?)")
        if id(node) in self.stack:
            raise self.fail(node, loc, "recursive alias")
        if isinstance(node, yaml.ScalarNode):
            return self.loader.construct_object(node, deep=True)
        if node.tag not in _PLAIN_TAGS:
            raise self.fail(
                node,
                loc,
                f"YAML error: could not determine a constructor for the "
                f"tag {node.tag!r} (only plain mappings and lists are read)",
            )
        self.stack.add(id(node))
        try:
            if isinstance(node, yaml.SequenceNode):
                out = []
                for i, item in enumerate(node.value):
                    self.lines[(*loc, i)] = item.start_mark.line + 1
                    out.append(self.build(item, (*loc, i)))
                return out
            self.loader.flatten_mapping(node)
            result: dict = {}
            for key_node, value_node in node.value:
                if not isinstance(key_node, yaml.ScalarNode):
                    raise self.fail(
                        key_node, loc, "a key must be a plain name, not a mapping or a list"
                    )
                key = self.loader.construct_object(key_node)
                if key in result:
                    raise self.fail(key_node, (*loc, key), f"duplicate key {str(key)!r}")
                self.lines[(*loc, key)] = key_node.start_mark.line + 1
                result[key] = self.build(value_node, (*loc, key))
            return result
        finally:
            self.stack.discard(id(node))


# ---- locations ----------------------------------------------------------------------------------
class _Places:
    """Turns key paths into (location, line), taking overrides into account."""

    def __init__(
        self, file: str, tree: Any, lines: dict[Loc, int], applied: list[tuple[Loc, str]]
    ) -> None:
        self.file, self.tree, self.lines, self.applied = file, tree, lines, applied

    def trim(self, loc: Loc) -> Loc:
        """The part of `loc` present in the file (plus one missing key of a mapping)."""
        node, out = self.tree, []
        for part in loc:
            if isinstance(node, dict):
                out.append(part)
                if part not in node:
                    break
                node = node[part]
            elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
                out.append(part)
                node = node[part]
            else:
                break
        return tuple(out)

    def where(self, loc: Loc) -> tuple[str | None, int | None]:
        loc = self.trim(loc)
        for path, key in reversed(self.applied):
            created = path[: len(loc)] == loc and loc not in self.lines
            if loc[: len(path)] == path or created:
                inner = f" ({format_loc(loc)})" if len(loc) > len(path) else ""
                return f"--set {key}{inner}", None
        for n in range(len(loc), -1, -1):
            if loc[:n] in self.lines:
                return format_loc(loc) or None, self.lines[loc[:n]]
        return format_loc(loc) or None, None

    def error(self, loc: Loc, message: str) -> InputError:
        location, line = self.where(loc)
        return InputError(message, self.file, location, line)


# ---- loading ----------------------------------------------------------------------------------
def _parameter_values(tree: Any, places: _Places) -> dict[str, float]:
    """Top-level parameter values, in order; each may use the ones before it."""
    params = tree.get("parameters") if isinstance(tree, dict) else None
    numbers: dict[str, float] = {}
    if not isinstance(params, dict):
        return numbers
    for name, value in params.items():
        if isinstance(value, bool) or not isinstance(value, int | float | str):
            continue  # the schema reports it
        if isinstance(value, str):
            try:
                numbers[name] = evaluate_constant(value, numbers)
            except InputError as e:
                raise places.error(("parameters", name), e.message) from None
        elif math.isfinite(value):
            numbers[name] = float(value)
    return numbers


def _validate(path: Path, overrides: Sequence[str]) -> tuple[ProblemFile, _Places]:
    tree, lines = read_yaml(path)
    try:
        tree, applied = apply_overrides(tree, overrides)
    except InputError as e:
        raise InputError(e.message, str(path), e.location, None) from None
    places = _Places(str(path), tree, lines, applied)
    numbers = _parameter_values(tree, places)
    try:
        pf = validate_tree(tree, numbers)
    except SchemaError as e:
        errors = e.errors
        typo_parents = {loc[:-1] for loc, msg in errors if msg.startswith("unknown key")}
        # a misspelt key also shows as a missing one: report the misspelling
        errors = [
            (loc, msg)
            for loc, msg in errors
            if not (msg.startswith("missing required key") and loc[:-1] in typo_parents)
        ]
        faults = [places.error(loc, msg) for loc, msg in errors]
        raise min(faults, key=lambda f: math.inf if f.line is None else f.line) from None
    return pf, places


def _check_strategy_options(pf: ProblemFile, places: _Places) -> None:
    """The file's strategy options against the strategy's declaration (strategies.options)."""
    from ..strategies import STRATEGIES  # noqa: F401 (registers the strategies)
    from ..strategies.options import OptionError, resolve

    try:
        resolve(pf.strategy.name, pf.strategy.options)
    except OptionError as e:
        raise places.error(("strategy", "options", e.key), e.message) from None


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def _resolve(pf: ProblemFile, path: Path) -> dict:
    """The configuration with defaults and generated names filled in."""
    pf.name = pf.name or re.sub(r"\W", "_", path.stem)
    for i, sc in enumerate(pf.scenarios):
        sc.name = sc.name or ("nominal" if i == 0 else f"scenario_{i}")
    for kind in ("path", "boundary", "design"):
        for i, c in enumerate(getattr(pf.constraints, kind)):
            c.name = c.name or f"{kind}_{i}"
    for kind in ("lagrange", "mayer"):
        for i, c in enumerate(getattr(pf.cost, kind)):
            c.name = c.name or f"{kind}_{i}"
    pf.output.dir = pf.output.dir or f"runs/{pf.name}"
    return _plain(pf.model_dump())


def load_config(path: str | Path, overrides: Sequence[str] = ()) -> dict:
    """The validated, resolved configuration of a problem file, without building the Problem."""
    path = Path(path)
    pf, _ = _validate(path, overrides)
    return _resolve(pf, path)


def load_problem(path: str | Path, overrides: Sequence[str] = ()) -> ProblemSpec:
    """Load a YAML problem file (with `--set` style overrides) into a ProblemSpec.

    Raises InputError naming the file, the line or key path and the fault.
    """
    path = Path(path)
    pf, places = _validate(path, overrides)
    _check_strategy_options(pf, places)
    config = _resolve(pf, path)
    problem = _Builder(pf, config, path, places).build()
    return ProblemSpec(
        path=path,
        config=config,
        problem=problem,
        transcription=pf.transcription.model_dump(),
        solver_options={
            **pf.solver.ipopt,
            "expand": pf.solver.expand,
            **({"derivatives": pf.solver.derivatives} if pf.solver.derivatives != "auto" else {}),
            **({"warm_start": dict(pf.solver.warm_start)} if pf.solver.warm_start else {}),
        },
        strategy=pf.strategy.name,
        strategy_options=dict(pf.strategy.options),
        output_dir=pf.output.dir,
        refine=pf.solver.refine.model_dump() if pf.solver.refine is not None else None,
        overrides=tuple(overrides),
        time_limit_s=pf.solver.time_limit_s,
    )


# ---- building the Problem ---------------------------------------------------------------------
_BOUNDARY = "boundary constraints and mayer terms"


class _Builder:
    """Declares the file's variables, equations and scenarios on a Problem."""

    def __init__(self, pf: ProblemFile, config: dict, path: Path, places: _Places) -> None:
        self.pf, self.config, self.path, self.places = pf, config, path, places
        self.expressions: dict[str, ca.SX] = {}
        self.scenario_names = [sc.name for sc in pf.scenarios]

    def error(self, loc: Loc, message: str) -> InputError:
        return self.places.error(loc, message)

    @contextmanager
    def at(self, *loc: str | int) -> Iterator[None]:
        """Report ProblemErrors and file-less InputErrors raised inside at `loc`."""
        try:
            yield
        except InputError as e:
            if e.file is not None:
                raise
            raise self.error(loc, e.message) from None
        except ProblemError as e:
            raise self.error(loc, str(e)) from None

    def build(self) -> Problem:
        pf = self.pf
        if pf.model is not None:
            with self.at("model", "name"):
                component = registry.get(pf.model.name)
            with self.at("model"):
                problem = component.builder(self.config, self.path)
            if not isinstance(problem, Problem):
                raise TypeError(
                    f"model component {pf.model.name!r} returned "
                    f"{type(problem).__name__}, not a Problem"
                )
        else:
            problem = Problem(self.config["name"])
        self.problem = problem
        self.declare()
        self.define_expressions()
        self.dynamics()
        self.equations()
        self.constraints()
        self.costs()
        self.scenarios()
        self.check_complete()
        return problem

    # ---- declarations ---------------------------------------------------------------------
    def check_name(self, loc: Loc, name: str) -> None:
        if not isinstance(name, str) or not name.isidentifier() or name.startswith("_"):
            raise self.error(
                loc,
                f"{show(name)} is not a valid name (letters, digits and _, "
                "not starting with a digit or _)",
            )
        if name in RESERVED:
            raise self.error(loc, f"{name!r} is reserved (a function, constant or the time)")
        if keyword.iskeyword(name):
            raise self.error(
                loc, f"{name!r} is a keyword of the expression language; choose another name"
            )
        if name in self.problem.variables or name in self.expressions:
            raise self.error(loc, f"{name!r} is already declared")

    def check_bounds(self, loc: Loc, lb: float | None, ub: float | None) -> None:
        if lb is not None and ub is not None and lb > ub:
            raise self.error((*loc, "lb"), f"lower bound {lb:g} is above upper bound {ub:g}")

    def declare(self) -> None:
        pf, p = self.pf, self.problem
        if pf.model is None:
            for name, value in pf.parameters.items():
                self.check_name(("parameters", name), name)
                with self.at("parameters", name):
                    p.parameter(name, value)
        inf = math.inf
        blocks = (
            ("states", pf.states),
            ("algebraic", pf.algebraic),
            ("controls", pf.controls),
            ("design", pf.design),
        )
        for key, block in blocks:
            for name, v in block.items():
                loc = (key, name)
                self.check_name(loc, name)
                self.check_bounds(loc, v.lb, v.ub)
                lb = -inf if v.lb is None else v.lb
                ub = inf if v.ub is None else v.ub
                common = {"lb": lb, "ub": ub, "init": v.init, "scale": v.scale, "unit": v.unit}
                with self.at(*loc):
                    if key == "states":
                        p.state(name, **common)
                    elif key == "algebraic":
                        p.algebraic(name, **common)
                    elif key == "controls":
                        self.check_parameterization(loc, v)
                        p.control(
                            name,
                            hold=v.hold,
                            parameterization=v.parameterization,
                            rate=v.rate,
                            **common,
                        )
                    else:
                        if v.init is not None and not lb <= v.init <= ub:
                            raise self.error(
                                (*loc, "init"),
                                f"initial value {v.init:g} is outside [{lb:g}, {ub:g}]",
                            )
                        p.design(name, group=v.group, **common)
        for name, v in pf.data.items():
            self.check_name(("data", name), name)
            with self.at("data", name):
                p.data(name, unit=v.unit)

    def check_parameterization(self, loc: Loc, v: Any) -> None:
        """What the file's scheme can do with a control (transcription.controls)."""
        scheme, degree = self.pf.transcription.scheme, self.pf.transcription.degree
        kind = v.parameterization
        if v.hold is not None and kind not in (None, "constant"):
            raise self.error((*loc, "hold"), f"hold holds the input constant; it cannot be {kind}")
        kind = kind or ("constant" if v.hold is not None else None)
        if kind == "node" and scheme == "trapezoidal":
            raise self.error(
                (*loc, "parameterization"),
                "node: trapezoidal has no collocation nodes inside its intervals "
                "(use linear or constant)",
            )
        if v.rate is not None:
            if kind == "constant":
                raise self.error(
                    (*loc, "rate"), "a piecewise-constant input has no rate (use linear or node)"
                )
            if kind in (None, "node") and scheme in ("radau", "legendre") and degree == 1:
                raise self.error(
                    (*loc, "rate"),
                    f"{scheme} of degree 1 holds node controls constant in each interval: "
                    "no rate (use linear, or degree 2 or more)",
                )

    # ---- expressions ------------------------------------------------------------------------
    def names(self, context: str) -> tuple[dict[str, Any], dict[str, str], dict[str, Any]]:
        """Names, unavailable names with the reason, and endpoint functions of a context.

        Contexts: all (named expressions), path (dynamics, path constraints, lagrange terms),
        boundary (boundary constraints, mayer terms), design (design constraints).
        """
        p = self.problem
        by_kind: dict[str, dict[str, ca.SX]] = {}
        for v in p.variables.values():
            by_kind.setdefault(v.kind, {})[v.name] = v.sym
        names: dict[str, Any] = {}
        unavailable: dict[str, str] = {}
        static = {**by_kind.get("design", {}), **by_kind.get("parameter", {})}
        names.update(static)
        timed = {k: by_kind.get(k, {}) for k in ("state", "algebraic", "control", "data")}
        endpoints = {"initial": p.initial, "final": p.final}
        where = {
            "path": "dynamics, path constraints and lagrange terms",
            "boundary": _BOUNDARY,
            "design": "design constraints",
        }.get(context, "")
        if context in ("all", "path"):
            for block in timed.values():
                names.update(block)
            names["t"] = p.t
        else:
            for kind, block in timed.items():
                for n in block:
                    article = "an" if kind == "algebraic" else "a"
                    unavailable[n] = (
                        f"is {article} {kind}: write initial({n}) or final({n})"
                        if kind in ("state", "algebraic") and context == "boundary"
                        else f"is a {kind.replace('data', 'data input')}, not available in {where}"
                    )
            unavailable["t"] = (
                "(time) is not available in "
                + where
                + ("; use tf" if context == "boundary" else "")
            )
        if context in ("all", "boundary"):
            names["tf"] = p.final_time
        else:
            unavailable["tf"] = f"(final time) is only available in {_BOUNDARY}"
            endpoints_reason = f"is only available in {_BOUNDARY}"
            unavailable.update({f: endpoints_reason for f in ENDPOINT_FUNCTIONS})
            endpoints = {}
        if context != "all":
            allowed = set(names)  # the keys are the symbols' names
            if context == "boundary":
                for n in [*by_kind.get("state", {}), *by_kind.get("algebraic", {})]:
                    allowed |= {f"{n}_0", f"{n}_f"}
            for n, e in self.expressions.items():
                bad = [s for s in free_symbols(e) if s not in allowed]
                if bad:
                    unavailable[n] = (
                        f"(an expression) uses {bad[0]!r}, which is not available in {where}"
                    )
                else:
                    names[n] = e
        else:
            names.update(self.expressions)
        return names, unavailable, endpoints

    def parse(self, loc: Loc, text: Any, context: str) -> ca.SX:
        names, unavailable, endpoints = self.names(context)
        states = tuple(v.name for v in [*self.problem.states, *self.problem.algebraics])
        with self.at(*loc):
            return parse_expression(
                text, names, endpoints=endpoints, states=states, unavailable=unavailable
            )

    def define_expressions(self) -> None:
        for name, text in self.pf.expressions.items():
            loc = ("expressions", name)
            self.check_name(loc, name)
            self.expressions[name] = self.parse(loc, text, "all")

    def dynamics(self) -> None:
        states = [v.name for v in self.problem.states]
        for name, text in self.pf.dynamics.items():
            loc = ("dynamics", name)
            if name not in states:
                raise self.error(
                    loc, f"{name!r} is not a declared state{did_you_mean(name, states)}"
                )
            rhs = self.parse(loc, text, "path")
            with self.at(*loc):
                self.problem.set_dynamics(name, rhs)
        try:
            self.problem.rhs()
        except ProblemError as e:
            m = re.search(r"state '(\w+)'", str(e))
            name = m.group(1) if m else "?"
            loc = ("states", name) if name in self.pf.states else ("dynamics",)
            raise self.error(loc, f"state {name!r} has no dynamics (add dynamics.{name})") from None

    def equations(self) -> None:
        """The algebraic equations 0 = expr, one per algebraic variable."""
        algebraics = [v.name for v in self.problem.algebraics]
        for name, text in self.pf.equations.items():
            loc = ("equations", name)
            if name not in algebraics:
                raise self.error(
                    loc,
                    f"{name!r} is not a declared algebraic variable"
                    f"{did_you_mean(name, algebraics)} (equations are keyed by the algebraic "
                    "they determine)",
                )
            residual = self.parse(loc, text, "path")
            spec = self.pf.algebraic.get(name)
            with self.at(*loc):
                self.problem.set_algebraic(
                    name, residual, scale=spec.residual_scale if spec else None
                )
        for name in algebraics:
            if not self.problem.has_equation(name):
                loc = ("algebraic", name) if name in self.pf.algebraic else ("equations",)
                raise self.error(loc, f"algebraic {name!r} has no equation (add equations.{name})")
        try:
            self.problem.check_index_one()
        except ProblemError as e:
            m = re.search(r"algebraic '(\w+)'", str(e))
            loc = ("equations", m.group(1)) if m else ("equations",)
            raise self.error(loc, str(e).split(": ", 1)[-1]) from None

    def check_scenarios(self, loc: Loc, names: list[str] | None) -> tuple[str, ...] | None:
        if names is None:
            return None
        for j, s in enumerate(names):
            if s not in self.scenario_names:
                raise self.error(
                    (*loc, "scenarios", j),
                    f"unknown scenario {s!r}{did_you_mean(s, self.scenario_names)}",
                )
        return tuple(names)

    def constraints(self) -> None:
        add = {
            "path": self.problem.path_constraint,
            "boundary": self.problem.boundary_constraint,
            "design": self.problem.design_constraint,
        }
        for kind, fn in add.items():
            for i, c in enumerate(getattr(self.pf.constraints, kind)):
                loc = ("constraints", kind, i)
                if c.lb is None and c.ub is None:
                    raise self.error(loc, "give lb, ub or both (lb = ub for an equality)")
                self.check_bounds(loc, c.lb, c.ub)
                expr = self.parse((*loc, "expr"), c.expr, kind)
                extra = (
                    {}
                    if kind == "design"
                    else {"scenarios": self.check_scenarios(loc, c.scenarios)}
                )
                if kind == "design" and c.scenarios is not None:
                    raise self.error(
                        (*loc, "scenarios"), "design constraints hold for all scenarios at once"
                    )
                with self.at(*loc):
                    fn(c.name, expr, lb=c.lb, ub=c.ub, scale=c.scale, **extra)

    def costs(self) -> None:
        for kind, context in (("lagrange", "path"), ("mayer", "boundary")):
            for i, c in enumerate(getattr(self.pf.cost, kind)):
                loc = ("cost", kind, i)
                expr = self.parse((*loc, "expr"), c.expr, context)
                scenarios = self.check_scenarios(loc, c.scenarios)
                with self.at(*loc):
                    getattr(self.problem, kind)(c.name, expr, weight=c.weight, scenarios=scenarios)

    # ---- scenarios ----------------------------------------------------------------------------
    def check_keys(self, loc: Loc, mapping: Mapping[str, Any], kinds: tuple[str, ...]) -> None:
        ok = [v.name for v in self.problem.variables.values() if v.kind in kinds]
        declared = {v.kind for v in self.problem.variables.values()}
        shown = [k for k in kinds if k in declared or k == kinds[0]]  # the kinds this file has
        for n in mapping:
            if n not in ok:
                what = " or ".join(k.replace("data", "data input") for k in shown)
                raise self.error((*loc, n), f"{n!r} is not a declared {what}{did_you_mean(n, ok)}")

    def source(
        self, loc: Loc, spec: SourceSpec, what: str, horizon: tuple[float, float] | None = None
    ) -> Any:
        """A constant or a table (t, values); a data table (`horizon` given) must cover the
        horizon unless it says `extrapolate: hold`."""
        forms = [
            spec.constant is not None,
            spec.t is not None or spec.values is not None,
            spec.table is not None,
        ]
        if sum(forms) != 1:
            raise self.error(
                loc,
                f"{what}: give exactly one of constant:, t: with values:, or "
                "table: (with columns:)",
            )
        if spec.constant is not None:
            if spec.extrapolate is not None:
                raise self.error(
                    (*loc, "extrapolate"), f"{what}: a constant needs no extrapolation"
                )
            return spec.constant
        if spec.table is None:
            if spec.t is None or spec.values is None:
                missing = "t" if spec.t is None else "values"
                raise self.error(
                    loc,
                    f"{what}: {missing}: is missing (a table needs t: and values: of equal length)",
                )
            t, v = spec.t, spec.values
        else:
            if spec.columns is not None and len(spec.columns) != 2:
                raise self.error((*loc, "columns"), "give two columns: [time, value]")
            t, v = self.read_table((*loc, "table"), spec.table, spec.columns or [0, 1])
        if len(t) != len(v) or not t:
            raise self.error(loc, f"{what}: t has {len(t)} entries, values has {len(v)}")
        if any(b <= a for a, b in zip(t, t[1:], strict=False)):
            raise self.error(loc, f"{what}: the times must increase")
        if horizon is not None and spec.extrapolate is None:
            t0, tf = horizon
            slack = 1e-9 * max(abs(tf - t0), 1.0)
            if t[0] > t0 + slack or t[-1] < tf - slack:
                raise self.error(
                    loc,
                    f"{what}: the table covers [{t[0]:g}, {t[-1]:g}] s, the horizon is "
                    f"[{t0:g}, {tf:g}] s (extend the table, or write extrapolate: hold to hold "
                    "its end values)",
                )
        return (np.asarray(t, float), np.asarray(v, float))

    def read_table(self, loc: Loc, name: str, columns: list[str | int]) -> tuple[list, list]:
        file = (self.path.parent / name) if not Path(name).is_absolute() else Path(name)
        try:
            with open(file, newline="", encoding="utf-8") as fh:
                rows = [
                    (i + 1, r)
                    for i, r in enumerate(csv.reader(fh))
                    if r and not r[0].lstrip().startswith("#")
                ]
        except OSError as e:
            raise self.error(loc, f"cannot read table {name!r}: {e.strerror}") from None
        if not rows:
            raise self.error(loc, f"table {name!r} is empty")
        header = None
        try:
            [float(c) for c in rows[0][1]]
        except ValueError:
            header = [c.strip() for c in rows[0][1]]
            rows = rows[1:]
        idx = []
        for c in columns:
            if isinstance(c, int):
                idx.append(c)
            elif header is not None and c in header:
                idx.append(header.index(c))
            else:
                raise self.error(
                    loc,
                    f"table {name!r} has no column {c!r}"
                    + (did_you_mean(c, header) if header else " (no header row)"),
                )
        out: tuple[list, list] = ([], [])
        for line, r in rows:
            try:
                for k, j in enumerate(idx):
                    out[k].append(float(r[j]))
            except (ValueError, IndexError):
                raise self.error(
                    loc, f"table {name!r}, line {line}: expected numbers in columns {columns}"
                ) from None
        if not all(math.isfinite(x) for col in out for x in col):
            raise self.error(loc, f"table {name!r} holds non-finite values")
        return out

    def scenarios(self) -> None:
        p = self.problem
        existing = {s.name for s in p.scenarios}
        for i, sc in enumerate(self.pf.scenarios):
            loc: Loc = ("scenarios", i)
            if sc.name in existing:
                continue  # built by the model component
            if sc.name in [s.name for s in p.scenarios]:
                raise self.error((*loc, "name"), f"scenario name {sc.name!r} is already used")
            for key, kinds in SCENARIO_KEY_KINDS:
                self.check_keys((*loc, key), getattr(sc, key), kinds)
            if not sc.tf > sc.t0:
                raise self.error(
                    (*loc, "tf"), f"tf = {sc.tf:g} must be greater than t0 = {sc.t0:g}"
                )
            tf_bounds = sc.tf_bounds
            if sc.free_tf and tf_bounds is not None and not tf_bounds[0] > sc.t0:
                raise self.error(
                    (*loc, "tf_bounds"),
                    f"the lower bound {tf_bounds[0]:g} is not after t0 = {sc.t0:g} (the "
                    "horizon would be empty or negative)",
                )
            if sc.free_tf and tf_bounds is not None and not tf_bounds[0] <= sc.tf <= tf_bounds[1]:
                raise self.error(
                    (*loc, "tf"),
                    f"the guess tf = {sc.tf:g} is outside tf_bounds "
                    f"[{tf_bounds[0]:g}, {tf_bounds[1]:g}]",
                )
            if sc.mesh is not None and len(sc.mesh) != sc.N:
                raise self.error((*loc, "mesh"), f"mesh has {len(sc.mesh)} widths, N = {sc.N}")
            for d in p.data_inputs:
                if d.name not in sc.data:
                    raise self.error((*loc, "data"), f"no values for data input {d.name!r}")
            if sc.free_tf and p.data_inputs:
                raise self.error((*loc, "free_tf"), "data inputs need a fixed final time")
            designs = {v.name: v for v in p.designs}
            for n, g in sc.guess.items():
                if n in designs and g.constant is None:
                    raise self.error(
                        (*loc, "guess", n), "the guess of a design variable is one number"
                    )
                v = designs.get(n)
                if v is not None and not v.lb <= g.constant <= v.ub:
                    raise self.error(
                        (*loc, "guess", n),
                        f"{g.constant:g} is outside the bounds [{v.lb:g}, {v.ub:g}] of {n!r}",
                    )
            with self.at(*loc):
                p.scenario(
                    sc.name,
                    tf=sc.tf,
                    N=sc.N,
                    weight=sc.weight,
                    free_tf=sc.free_tf,
                    tf_bounds=tf_bounds,
                    t0=sc.t0,
                    mesh=None if sc.mesh is None else np.asarray(sc.mesh, float),
                    data={
                        n: self.source((*loc, "data", n), s, f"data {n!r}", (sc.t0, sc.tf))
                        for n, s in sc.data.items()
                    },
                    parameters=dict(sc.parameters),
                    initial=dict(sc.initial),
                    final=dict(sc.final),
                    bounds={n: tuple(b) for n, b in sc.bounds.items()},
                    guess={
                        n: self.source((*loc, "guess", n), s, f"guess of {n!r}")
                        for n, s in sc.guess.items()
                    },
                )

    def check_complete(self) -> None:
        p = self.problem
        if not p.states:
            raise self.error(("states",), "no state declared")
        if not p.costs:
            raise self.error(("cost",), "no cost term (give cost.lagrange or cost.mayer)")
        if not p.scenarios:
            raise self.error(("scenarios",), "no scenario (give scenarios: with tf and N)")
        try:
            p.validate()
        except ProblemError as e:
            names = [s.name for s in p.scenarios]
            m = re.match(r"scenario '(\w+)'", str(e))
            loc: Loc = ("scenarios", names.index(m.group(1))) if m and m.group(1) in names else ()
            raise self.error(loc, str(e)) from None
