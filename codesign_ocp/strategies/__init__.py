"""Co-design strategies: how plant and control design variables are searched."""

from . import simultaneous  # noqa: F401  (registers itself)
from .base import STRATEGIES, StrategyResult, run_strategy

__all__ = ["STRATEGIES", "StrategyResult", "run_strategy"]
