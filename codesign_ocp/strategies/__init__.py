"""Co-design strategies: how plant and control design variables are searched."""

from . import nested, nested_mpc, nested_qp, partial, simultaneous  # noqa: F401  (each registers itself)
from .base import STRATEGIES, CoDesignSetup, StrategyResult, run_strategy

__all__ = ["STRATEGIES", "CoDesignSetup", "StrategyResult", "run_strategy"]
