"""The points of a study: `--vary KEY=V1,V2,...` read, combined as a grid or zipped, checked.

Values are read as `--set` reads them (YAML: `100` an int, `1e-6` a float, `[0.1, 10]` a list);
commas inside brackets do not split. `linspace(A, B, N)` and `geomspace(A, B, N)` stand for N
evenly or geometrically spaced numbers from A to B. Every point is loaded as the workers will load
it before anything is written, so a bad key or value is one error line, not a failed study.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, ProblemError
from ..io.overrides import parse_value

#: `linspace(A, B, N)` / `geomspace(A, B, N)`
_RANGE = re.compile(r"^\s*(linspace|geomspace)\(\s*([^,()]+),\s*([^,()]+),\s*([^,()]+)\)\s*$")
#: the blocks of a problem file that declare names: a varied key must name one the file declares
DECLARATIONS = ("parameters", "states", "controls", "design", "data", "expressions", "dynamics")


@dataclass(frozen=True)
class Vary:
    """One varied key and its values (as `--set` texts, and as read)."""

    key: str
    texts: tuple[str, ...]
    values: tuple[Any, ...]


@dataclass
class Point:
    """One solve of a study: `overrides` are `--set` texts; `values` the varied ones by key;
    `start` a start design (multistart); `after` the point it is warm-started from."""

    index: int
    values: dict[str, Any]
    overrides: tuple[str, ...]
    start: dict[str, float] | None = None
    after: int | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return f"{self.index:04d}"


def split_top_level(text: str) -> list[str]:
    """`text` split at the commas outside brackets and braces."""
    parts, depth, cur = [], 0, []
    for ch in text:
        if ch in "[{(":
            depth += 1
        elif ch in "]})":
            depth -= 1
        if ch == "," and depth == 0:
            parts.append("".join(cur))
            cur = []
        else:
            cur.append(ch)
    parts.append("".join(cur))
    return [p.strip() for p in parts]


def _range(kind: str, a: str, b: str, n: str, where: str) -> list[str]:
    try:
        lo, hi, count = float(a), float(b), int(n)
    except ValueError:
        raise InputError(
            f"{kind}({a}, {b}, {n}): expected two numbers and a count", location=where
        ) from None
    if count < 1:
        raise InputError(f"{kind}: the count must be at least 1, not {count}", location=where)
    if kind == "geomspace" and (lo <= 0 or hi <= 0):
        raise InputError("geomspace: both ends must be positive", location=where)
    xs = np.linspace(lo, hi, count) if kind == "linspace" else np.geomspace(lo, hi, count)
    return [repr(float(x)) for x in xs]


def parse_vary(text: str) -> Vary:
    """`KEY=V1,V2,...` (or KEY=linspace(A, B, N)) into a Vary; raises InputError."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    where = f"--vary {key or text}"
    if not sep or not key:
        raise InputError("expected KEY=V1,V2,...", location=f"--vary {text}")
    if not raw.strip():
        raise InputError("no values given (expected KEY=V1,V2,...)", location=where)
    texts: list[str] = []
    for part in split_top_level(raw):
        m = _RANGE.match(part)
        if m:
            texts.extend(_range(*m.groups(), where))
        elif not part:
            raise InputError(f"empty value in {raw!r}", location=where)
        else:
            texts.append(part)
    values = []
    for t in texts:
        try:
            values.append(parse_value(t))
        except Exception as e:  # a YAML error: the value cannot be read
            raise InputError(f"cannot read the value {t!r}: {e}", location=where) from None
    return Vary(key, tuple(texts), tuple(values))


def combine(varies: Sequence[Vary], zipped: bool = False) -> list[dict[str, tuple[str, Any]]]:
    """The points as {key: (text, value)}: the grid of the values (the last key fastest), or
    the values zipped (all lists of one length)."""
    keys = [v.key for v in varies]
    if len(set(keys)) != len(keys):
        dup = next(k for k in keys if keys.count(k) > 1)
        raise InputError("the same key is varied twice", location=f"--vary {dup}")
    pairs = [list(zip(v.texts, v.values)) for v in varies]
    if zipped:
        lengths = {len(p) for p in pairs}
        if len(lengths) > 1:
            sizes = ", ".join(f"{v.key}: {len(v.texts)}" for v in varies)
            raise InputError(f"--zip needs lists of one length ({sizes})", location="--zip")
        combos = list(zip(*pairs))
    else:
        combos = list(itertools.product(*pairs))
    return [dict(zip(keys, c)) for c in combos]


def check_declared(config: dict, key: str, has_model: bool) -> None:
    """A varied key under a declaration block must name what the file declares (else `--set`
    would declare a new, unused name and every point would be the same solve)."""
    parts = key.split(".")
    if has_model and parts[0] == "parameters":
        return  # the model component checks its own settings
    if parts[0] in DECLARATIONS and len(parts) >= 2:
        block = config.get(parts[0]) or {}
        if parts[1] not in block:
            known = ", ".join(block) or "none"
            raise InputError(
                f"{parts[1]!r} is not declared under {parts[0]} (declared: {known})",
                location=f"--vary {key}",
            )


def validate_points(path: str, base: Sequence[str], points: Sequence[Point]) -> dict:
    """Load every point as a worker will, and check its IPOPT options; raises the first fault
    as an InputError naming the varied key (or the point's values); returns the first point's
    resolved configuration."""
    from ..io.loader import load_config, load_problem

    plain = load_config(path, list(base))
    for key in points[0].values if points else ():
        check_declared(plain, key, plain.get("model") is not None)
    first = None
    options_seen: set[str] = set()
    for p in points:
        where = "--vary " + ", ".join(f"{k}={v}" for k, v in p.values.items())
        try:
            spec = load_problem(path, list(p.overrides))
            _check_solver_options(spec.solver_options, options_seen)
        except InputError as e:
            vary = [k for k in p.values if f"--set {k}" in (e.location or "")]
            if vary:
                loc = (e.location or "").replace(f"--set {vary[0]}", f"--vary {vary[0]}")
                raise InputError(e.message, e.file, loc, e.line) from None
            if p.values:  # a fault the model component found in this point's values
                inner = f"{e.location}: " if e.location else ""
                raise InputError(inner + e.message, e.file, where) from None
            raise
        except ProblemError as e:
            raise InputError(str(e), path, where) from None
        first = first or spec.config
    return first or plain


def model_name(config: dict) -> str | None:
    """The model component a resolved configuration names (None: none)."""
    model = config.get("model")
    return model.get("name") if isinstance(model, dict) else None


def _check_solver_options(options: dict, seen: set[str]) -> None:
    """IPOPT refuses unknown options only when a solver is made: try each distinct set once on
    a one-variable NLP (ProblemError naming the option)."""
    from ..solver import _name_bad_option, ipopt_options

    opts = {k: v for k, v in options.items() if k not in ("expand", "warm_start")}
    key = repr(sorted(opts.items()))
    if key not in seen:
        seen.add(key)
        _name_bad_option(ipopt_options(opts))


def file_source(path: str | Path) -> dict[str, str]:
    """What a worker needs to read the problem file: its absolute path, text and hash."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise InputError("file not found", file=str(path)) from None
    except OSError as e:
        raise InputError(f"cannot read the file: {e.strerror}", file=str(path)) from None
    text = data.decode("utf-8", errors="replace")
    return {"path": str(p.resolve()), "text": text, "sha": hashlib.sha256(data).hexdigest()}


#: study settings that do not change a point's solve (a rerun with them changed skips it)
NOT_IDENTITY = ("plots", "reuse")


def identity(source: dict, point: Point, settings: dict) -> str:
    """A hash of everything that decides a point's solve (file, overrides, start, strategy and
    study settings): a finished point folder with the same identity is not solved again."""
    blob = json.dumps(
        {
            "file": source["sha"],
            "overrides": list(point.overrides),
            "start": point.start,
            "extra": point.extra,
            "settings": {k: v for k, v in settings.items() if k not in NOT_IDENTITY},
        },
        sort_keys=True,
        default=repr,
    )
    return hashlib.sha256(blob.encode()).hexdigest()
