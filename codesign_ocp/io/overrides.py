"""`--set a.b.c=value` overrides, applied to the raw YAML tree before it is validated.

The value is read as YAML (so `100` is an int, `1e-6` a float, `true` a bool, `[0.1, 10]` a list);
list items are addressed by their index (`scenarios.0.N=100`). Missing mapping keys are created,
so an unknown key is rejected by the schema afterwards, under the override's name.
"""

from __future__ import annotations

import copy
import re
from collections.abc import Sequence
from typing import Any

import yaml

from ..errors import InputError

Loc = tuple[str | int, ...]

#: YAML 1.2 floats that YAML 1.1 (PyYAML) reads as strings: 1e-6, 2E+3
FLOAT_EXPONENT = re.compile(r"^[-+]?(?:\d[\d_]*(?:\.[\d_]*)?|\.\d[\d_]*)[eE][-+]?\d+$")


def parse_value(text: str) -> Any:
    """A command-line value read as YAML, with 1e-6 style floats."""
    if FLOAT_EXPONENT.match(text.strip()):
        return float(text.strip().replace("_", ""))
    return yaml.safe_load(text) if text.strip() else None


def parse_override(text: str) -> tuple[list[str], Any]:
    """Split `a.b.c=value` into the key path and the parsed value."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise InputError("expected KEY.PATH=VALUE", location=f"--set {text}")
    parts = key.split(".")
    if any(not p.strip() for p in parts):
        raise InputError("empty part in the key path", location=f"--set {key}")
    try:
        value = parse_value(raw)
    except yaml.YAMLError as e:
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise InputError(
            f"cannot read the value {raw!r}: {problem}", location=f"--set {key}"
        ) from None
    return [p.strip() for p in parts], value


def apply_overrides(tree: Any, overrides: Sequence[str]) -> tuple[Any, list[tuple[Loc, str]]]:
    """A copy of `tree` with the overrides applied, and (key path, override key) for each."""
    tree = {} if tree is None else copy.deepcopy(tree)
    applied: list[tuple[Loc, str]] = []
    for text in overrides:
        parts, value = parse_override(text)
        where = f"--set {'.'.join(parts)}"
        node, loc = tree, []
        for i, part in enumerate(parts):
            last = i == len(parts) - 1
            if isinstance(node, list):
                if not re.fullmatch(r"-?\d+", part):
                    raise InputError(
                        f"{'.'.join(parts[:i]) or 'the file'} is a list: give an "
                        f"index, not {part!r}",
                        location=where,
                    )
                idx = int(part)
                if not 0 <= idx < len(node):
                    raise InputError(
                        f"index {idx} is out of range: {'.'.join(parts[:i])} has {len(node)} items",
                        location=where,
                    )
                key: str | int = idx
            elif isinstance(node, dict):
                key = part
                if not last and not isinstance(node.get(key), dict | list):
                    if key in node and node[key] is not None:
                        raise InputError(
                            f"{'.'.join(parts[: i + 1])} is not a mapping or a list", location=where
                        )
                    node[key] = {}
            else:
                raise InputError(
                    f"{'.'.join(parts[:i])} is not a mapping or a list", location=where
                )
            loc.append(key)
            if last:
                node[key] = value
            else:
                node = node[key]
        applied.append((tuple(loc), ".".join(parts)))
    return tree, applied
