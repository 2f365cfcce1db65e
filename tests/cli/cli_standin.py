"""A stand-in for `codesign_ocp.io.loader`, so the CLI tests do not depend on the YAML schema.

A stand-in file names a Python reference problem of `codesign_ocp.examples` and its grid:

    name: brachistochrone
    description: ...
    example: brachistochrone
    N: 20
    design_bounds: {b: [0.1, 1.0]}     # optional: new bounds of design variables
    solver: {ipopt: {max_iter: 3000}, expand: true}

`--set a.b=value` replaces an existing key (any key under solver.ipopt).
"""

from __future__ import annotations

import copy
import sys
import types
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import yaml

from codesign_ocp import examples
from codesign_ocp.errors import InputError
from codesign_ocp.problem import Problem

DEFAULTS = {
    "name": None, "description": "", "example": None, "N": 20, "design_bounds": {},
    "transcription": {"scheme": "radau", "degree": 3},
    "solver": {"ipopt": {"tol": 1e-8, "max_iter": 3000}, "expand": True},
    "strategy": {"name": "simultaneous", "options": {}},
    "output": {"dir": None},
}


@dataclass
class ProblemSpec:
    path: Path
    config: dict
    problem: Problem
    transcription: dict
    solver_options: dict
    strategy: str
    strategy_options: dict
    output_dir: str | None


def _merge(base: dict, new: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in new.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _override(cfg: dict, text: str, file: str) -> None:
    key, sep, raw = text.partition("=")
    if not sep:
        raise InputError("expected KEY.PATH=VALUE", file=file, location=f"--set {text}")
    parts = key.split(".")
    node = cfg
    for part in parts[:-1]:
        if not isinstance(node.get(part), dict):
            raise InputError("unknown key", file=file, location=f"--set {key}")
        node = node[part]
    free = parts[:-1] == ["solver", "ipopt"]
    if parts[-1] not in node and not free:
        raise InputError("unknown key", file=file, location=f"--set {key}")
    node[parts[-1]] = yaml.safe_load(raw)


def load_problem(path: str | Path, overrides: Sequence[str] = ()) -> ProblemSpec:
    path = Path(path)
    if not path.is_file():
        raise InputError("file not found", file=str(path))
    cfg = _merge(DEFAULTS, yaml.safe_load(path.read_text()) or {})
    for text in overrides:
        _override(cfg, text, str(path))
    builder = getattr(examples, str(cfg["example"]), None)
    if builder is None:
        raise InputError(f"unknown example {cfg['example']!r}", file=str(path), line=1,
                         location="example")
    problem = builder(N=int(cfg["N"]))
    for n, (lb, ub) in cfg["design_bounds"].items():
        v = problem.variables[n]
        v.lb, v.ub, v.init = lb, ub, min(max(v.init, lb), ub)
    cfg["name"] = cfg["name"] or problem.name
    problem.name = cfg["name"]
    return ProblemSpec(path, cfg, problem, dict(cfg["transcription"]),
                       {**cfg["solver"]["ipopt"], "expand": cfg["solver"]["expand"]},
                       cfg["strategy"]["name"], dict(cfg["strategy"]["options"]),
                       cfg["output"]["dir"])


def install() -> None:
    """Make `codesign_ocp.io.loader` this module (for a subprocess running the CLI)."""
    module = types.ModuleType("codesign_ocp.io.loader")
    module.load_problem = load_problem
    module.ProblemSpec = ProblemSpec
    sys.modules["codesign_ocp.io.loader"] = module
