"""Model components by name, for problem files that say `model: <name>`.

A component is a builder `builder(config: dict, spec_path: Path) -> Problem` that receives the
validated, resolved file contents (its `parameters`, `model.options`, `scenarios`, ...) and
returns a Problem; the loader then adds what else the file declares. Components register
themselves with `register`; a name not yet registered is looked up by importing
`codesign_ocp.models.<name>` (or `codesign_ocp.models.<name>.component`), which may register it;
the built-in components whose module is not named after them are listed in `BUILTIN_MODULES`.
"""

from __future__ import annotations

import difflib
import importlib
import pkgutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ProblemError
from ..problem import Problem

Builder = Callable[[dict[str, Any], Path], Problem]


@dataclass(frozen=True)
class Component:
    """A registered model component."""

    name: str
    builder: Builder
    description: str = ""


_COMPONENTS: dict[str, Component] = {}
#: built-in components whose builder lives beside their physics module, not in it
BUILTIN_MODULES: dict[str, str] = {"suspension": f"{__package__}.suspension_problem"}


def register(
    name: str, builder: Builder, description: str = "", *, replace: bool = False
) -> Component:
    """Register `builder` under `name`; registering a taken name needs `replace=True`."""
    if not isinstance(name, str) or not name.isidentifier():
        raise ProblemError(f"model component name {name!r} is not an identifier")
    if not callable(builder):
        raise ProblemError(f"model component {name!r}: the builder is not callable")
    old = _COMPONENTS.get(name)
    if old is not None and not replace and old.builder is not builder:
        raise ProblemError(f"model component {name!r} is already registered")
    comp = Component(name, builder, description)
    _COMPONENTS[name] = comp
    return comp


def unregister(name: str) -> None:
    """Remove a component (tests)."""
    _COMPONENTS.pop(name, None)


def _try_import(name: str) -> None:
    candidates = [f"{__package__}.{name}", f"{__package__}.{name}.component"]
    if name in BUILTIN_MODULES:
        candidates.insert(0, BUILTIN_MODULES[name])
    for module in candidates:
        try:
            importlib.import_module(module)
        except ModuleNotFoundError as e:
            if e.name is None or not module.startswith(e.name):
                raise
        if name in _COMPONENTS:
            return


def _module_names() -> list[str]:
    here = Path(__file__).parent
    return [m.name for m in pkgutil.iter_modules([str(here)]) if m.name != "registry"]


def get(name: str) -> Component:
    """The component registered as `name`; ProblemError with a did-you-mean if there is none."""
    if name not in _COMPONENTS and isinstance(name, str) and name.isidentifier():
        _try_import(name)
    comp = _COMPONENTS.get(name)
    if comp is None:
        known = sorted(set(_COMPONENTS) | set(_module_names()))
        close = difflib.get_close_matches(str(name), known, n=1, cutoff=0.6)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        listed = ", ".join(sorted(_COMPONENTS)) or "none registered"
        raise ProblemError(f"unknown model component {name!r}{hint} (known: {listed})")
    return comp
