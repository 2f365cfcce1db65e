"""Paths and run lists shared by the suspension tests."""

from __future__ import annotations

from pathlib import Path

from codesign_ocp.report import compare
from codesign_ocp.strategies import COMPARED

ROOT = Path(__file__).resolve().parents[2]
SHORT = ROOT / "problems" / "suspension" / "short.yaml"
THESIS = ROOT / "problems" / "suspension" / "thesis.yaml"
#: MPC horizons of the thesis (Table 2.6)
HORIZONS = (0.05, 0.1, 0.2)
#: options that keep the fast tests fast: one outer iteration of the MPC co-design (each outer
#: iteration is eight closed-loop runs of a hundred QPs per road); slow tests run it to the end
FAST_OPTIONS = {"nested_mpc": "max_outer=1"}


def all_runs(fast: bool = True) -> list[compare.Run]:
    """Every strategy that compare runs, nested_mpc at the thesis's three horizons."""
    extra = FAST_OPTIONS.get("nested_mpc") if fast else None
    variants = {f"nested_mpc:horizon_s={h}" + (f",{extra}" if extra else ""): 0.0 for h in HORIZONS}
    return compare.default_runs(list(COMPARED), variants)


def mpc_costs(outcomes: dict[str, compare.Outcome]) -> list[tuple[float, float]]:
    """(horizon, J) of the nested_mpc runs, by increasing horizon."""
    out = []
    for oc in outcomes.values():
        if oc.run.strategy == "nested_mpc" and oc.result is not None:
            out.append((float(dict(oc.run.options)["horizon_s"]), oc.result.objective))
    return sorted(out)
