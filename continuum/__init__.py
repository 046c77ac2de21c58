"""Continuum granular flows with the single-grain rheology (Andreotti 2007, EPL 79, 34001)."""

from continuum.laws.rheology import ExponentialLaw, FrictionLaw, JopLaw, inertial_number

__all__ = ["ExponentialLaw", "FrictionLaw", "JopLaw", "inertial_number"]
