"""Figures of the single grain, the rheology, the flows and the fronts (matplotlib)."""
