"""Tethered drone with a winch-spring base station (SPEC §3, thesis chapter 3): physics only.

Modules, one idea each: ``quadcopter`` (rigid body, mixer), ``controller`` (nested pole-placed
loops), ``tether`` (lumped masses, elastic catenary), ``station`` (winch, spring, dead-zone law),
``reference`` (minimum-jerk waypoints), ``switching`` (exact / smoothed kinks) and ``system``
(the closed-loop ODE, cost, constraints, initial state, scenarios, simulation).
"""

from .station import StationDesign, StationParams
from .switching import Switching
from .system import (
    CODESIGN_60S,
    VALIDATION_200S,
    Scenario,
    SystemParams,
    TetheredDroneModel,
    simulate,
)

__all__ = [
    "CODESIGN_60S",
    "VALIDATION_200S",
    "Scenario",
    "StationDesign",
    "StationParams",
    "Switching",
    "SystemParams",
    "TetheredDroneModel",
    "simulate",
]
