"""Each strategy's options, declared once: name, kind, default, description, allowed values.

A strategy registers its options with `base.register(name, options=...)`; its function takes
exactly those keywords (checked at registration), without defaults of its own. `resolve` checks
a mapping of options (a problem file's `strategy.options`, `compare`'s `name:key=value`, a
Python call) against the declaration: an unknown name is an error with a "did you mean", a
value of the wrong kind or outside its choices too; the defaults fill the rest. `markdown`
writes the table that docs/yaml.md shows (a test keeps the page equal to it).
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..errors import ProblemError

#: what a value of each kind may be (YAML gives integers for whole numbers: a number takes them)
KINDS = {
    "number": "a number",
    "positive number": "a positive number",
    "integer": "an integer",
    "positive integer": "a positive integer",
    "bool": "true or false",
    "text": "a string",
    "numbers": "a list of numbers",
    "mapping": "a mapping of names to numbers",
}


class OptionError(ProblemError):
    """A strategy option is unknown or has a bad value; `key` names it."""

    def __init__(self, strategy: str, key: str, message: str) -> None:
        self.strategy, self.key, self.message = strategy, key, message
        super().__init__(f"strategy {strategy!r}, option {key!r}: {message}")


@dataclass(frozen=True)
class Option:
    """One option of a strategy; `default` None means "not set" (allowed for any kind)."""

    name: str
    kind: str
    default: Any
    description: str
    choices: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"option {self.name!r}: unknown kind {self.kind!r}")

    def check(self, value: Any) -> Any:
        """The value, as the strategy takes it; a message (str) raised as ValueError if bad."""
        if value is None and self.default is None:
            return None
        k = self.kind
        ok = True
        if k in ("number", "positive number"):
            ok = isinstance(value, int | float) and not isinstance(value, bool)
            ok = ok and math.isfinite(value) and (k == "number" or value > 0)
            value = float(value) if ok else value
        elif k in ("integer", "positive integer"):
            ok = isinstance(value, int) and not isinstance(value, bool)
            ok = ok and (k == "integer" or value > 0)
        elif k == "bool":
            ok = isinstance(value, bool)
        elif k == "text":
            ok = isinstance(value, str)
        elif k == "numbers":
            ok = isinstance(value, list | tuple) and all(
                isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                for v in value
            )
            value = [float(v) for v in value] if ok else value
        elif k == "mapping":
            ok = isinstance(value, Mapping) and all(
                isinstance(n, str) and isinstance(v, int | float) and not isinstance(v, bool)
                for n, v in value.items()
            )
            value = {n: float(v) for n, v in value.items()} if ok else value
        if not ok:
            raise ValueError(f"must be {KINDS[k]}, got {_shown(value)}")
        if self.choices is not None and value not in self.choices:
            hint = difflib.get_close_matches(str(value), self.choices, n=1, cutoff=0.6)
            mean = f"; did you mean {hint[0]!r}?" if hint else ""
            raise ValueError(
                f"unknown value {value!r}{mean} (choose one of {', '.join(self.choices)})"
            )
        return value


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


#: the declared options of each registered strategy, by strategy name
DECLARED: dict[str, tuple[Option, ...]] = {}


def resolve(strategy: str, options: Mapping[str, Any]) -> dict[str, Any]:
    """`options` checked against the strategy's declaration, defaults filled in.

    A strategy without a declaration (one registered by a test, say) takes them as given."""
    declared = DECLARED.get(strategy)
    if declared is None:
        return dict(options)
    by_name = {o.name: o for o in declared}
    for key in options:
        if key not in by_name:
            close = difflib.get_close_matches(str(key), list(by_name), n=1, cutoff=0.6)
            hint = (
                f"; did you mean {close[0]!r}?"
                if close
                else (f" (its options: {', '.join(by_name)})" if by_name else " (it has none)")
            )
            raise OptionError(strategy, str(key), f"strategy {strategy!r} has no such option{hint}")
    out = {}
    for o in declared:
        try:
            out[o.name] = o.check(options[o.name]) if o.name in options else o.default
        except ValueError as e:
            raise OptionError(strategy, o.name, str(e)) from None
    return out


def _default(o: Option) -> str:
    if o.default is None:
        return "–"
    if isinstance(o.default, bool):
        return "`true`" if o.default else "`false`"
    return f"`{o.default:g}`" if isinstance(o.default, float) else f"`{o.default}`"


def markdown() -> str:
    """Every strategy's options as Markdown tables (the text docs/yaml.md holds)."""
    lines = []
    for name, declared in DECLARED.items():
        lines += [f"`{name}`" + ("" if declared else ": no options"), ""]
        if not declared:
            continue
        lines += ["| option | kind | default | meaning |", "|---|---|---|---|"]
        for o in declared:
            kind = o.kind if o.choices is None else " / ".join(f"`{c}`" for c in o.choices)
            lines.append(f"| `{o.name}` | {kind} | {_default(o)} | {o.description} |")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


# ---- options several strategies share ------------------------------------------------------
PLANT_GROUP = Option(
    "plant_group", "text", "plant", "the design group searched as the plant; the others are control"
)
PASSIVE_INPUT = Option(
    "passive_input", "number", 0.0, "value of every input in the passive (plant-only) solve"
)
GAMMA = Option("gamma", "positive number", 1000.0, "weight of the QP's slack α (thesis: 1000)")


def max_outer(default: int) -> Option:
    return Option("max_outer", "positive integer", default, "outer (SLSQP) iteration limit")


def outer_tol(default: float) -> Option:
    return Option("outer_tol", "positive number", default, "SLSQP's tolerance (ftol)")


def qp_solver(default: str) -> Option:
    return Option(
        "qp_solver", "text", default, "CasADi conic plugin of the QPs (qpoases, daqp, ...)"
    )
