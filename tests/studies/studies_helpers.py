"""Helpers of the study tests: shipped problem files and small problems written for a test."""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
ACTUATOR = str(REPO / "problems" / "benchmarks" / "actuator_sizing.yaml")
SHORT = str(REPO / "problems" / "suspension" / "short.yaml")

#: a design variable with two local optima: J(a) = (a^2 - 1)^2 + 0.2 a (u = 0 is optimal)
TWO_WELLS = """
name: two_wells
description: "two local optima in a: J = (a^2 - 1)^2 + 0.2 a + int u^2"
design:
  a: {group: plant, lb: -2, ub: 2, init: 0.5}
states:
  x: {}
controls:
  u: {}
dynamics:
  x: u
cost:
  lagrange: [{name: effort, expr: u^2}]
  mayer: [{name: wells, expr: (a^2 - 1)^2 + 0.2*a}]
scenarios:
  - {name: s, tf: 1, N: 10, initial: {x: 0}}
transcription: {scheme: trapezoidal}
"""


def two_wells(folder: Path) -> str:
    path = Path(folder) / "two_wells.yaml"
    path.write_text(TWO_WELLS, encoding="utf-8")
    return str(path)
