"""Co-design strategies: how plant and control design variables are searched."""

from . import (  # noqa: F401  (each registers itself)
    continuation,
    nested,
    nested_mpc,
    nested_qp,
    partial,
    simultaneous,
)
from .base import COMPARED, STRATEGIES, CoDesignSetup, StrategyResult, run_strategy

__all__ = ["COMPARED", "STRATEGIES", "CoDesignSetup", "StrategyResult", "run_strategy"]
