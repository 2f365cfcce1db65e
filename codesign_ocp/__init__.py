"""Optimal co-design of dynamic systems by direct collocation."""
