"""Problem files: YAML to a `ProblemSpec` (loader), its schema, expressions and overrides."""

from .expressions import evaluate_constant, parse_expression
from .loader import ProblemSpec, load_config, load_problem, read_yaml
from .overrides import apply_overrides, parse_override

__all__ = [
    "ProblemSpec",
    "apply_overrides",
    "evaluate_constant",
    "load_config",
    "load_problem",
    "parse_expression",
    "parse_override",
    "read_yaml",
]
