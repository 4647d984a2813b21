"""Reference trajectories: flat outputs and their first three derivatives at any time."""

from wmr_adrc.trajectories.base import Reference
from wmr_adrc.trajectories.bspline import BSplineReference, SplineReference
from wmr_adrc.trajectories.periodic import Circle, FigureEight
from wmr_adrc.trajectories.polynomial import Hermite, Polynomial, PolynomialReference, hermite_reference

__all__ = [
    "BSplineReference",
    "Circle",
    "FigureEight",
    "Hermite",
    "Polynomial",
    "PolynomialReference",
    "Reference",
    "SplineReference",
    "hermite_reference",
]
