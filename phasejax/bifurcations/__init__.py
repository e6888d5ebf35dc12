"""Equilibria, Hopf points and Hopf curves, by Newton's method on autodiff Jacobians.

- `find_equilibrium`, `off_mode`: equilibria, their eigenvalues and stability;
- `hopf_points`: every Hopf point along a line in parameter space;
- `hopf_curve`: the Hopf curve in a plane of two parameters (the barrels' (a, ε)) by
  pseudo-arclength continuation;
- `first_lyapunov_coefficient`: super- or subcritical, from the vector field's
  second and third derivatives.

The method and its checks are in docs/bifurcations.md.
"""

from .curve import HopfCurve, hopf_curve
from .equilibria import Equilibrium, characterise, find_equilibria, find_equilibrium, off_mode
from .hopf import HopfPoint, hopf_points, hopf_test_function
from .lyapunov import first_lyapunov_coefficient

__all__ = [
    "Equilibrium",
    "HopfCurve",
    "HopfPoint",
    "characterise",
    "find_equilibria",
    "find_equilibrium",
    "first_lyapunov_coefficient",
    "hopf_curve",
    "hopf_points",
    "hopf_test_function",
    "off_mode",
]
