"""Constitutive laws of the continuum: mu(I), the thickness laws, the grain-derived law, fits."""
