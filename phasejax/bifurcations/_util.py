"""Small helpers shared by the bifurcation modules."""

from __future__ import annotations

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import jax
import numpy as np

from .._exported import filter_jit


def as_arrays(params):
    """Every parameter field as a float64 array.

    `filter_jit`, like `equinox.filter_jit`, treats Python floats as static, so a
    parameter passed as a float would recompile for every new value; arrays are
    traced instead and one compilation serves a whole scan or continuation. They
    are numpy arrays: a jitted function takes them as it takes jax arrays (same
    dtype, not weakly typed), and making them costs microseconds where
    `jnp.asarray` dispatches a conversion per field (a third of a Hopf scan's
    time)."""
    return jax.tree.map(lambda v: np.asarray(v, dtype=float), params)


def field(model, params):
    """y ↦ f(y; params) on one state of shape (dim,)."""
    return lambda y: model.vector_field(0.0, y, params)


@filter_jit
def jacobian(model, params, y):
    """J = ∂f/∂y at y, by forward-mode autodiff (dim forward passes)."""
    return jax.jacfwd(field(model, params))(y)
