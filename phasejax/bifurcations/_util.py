"""Small helpers shared by the bifurcation modules."""

from __future__ import annotations

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import jax
import jax.numpy as jnp

from .._exported import filter_jit


def as_arrays(params):
    """Every parameter field as a float64 jax array.

    `filter_jit`, like `equinox.filter_jit`, treats Python floats as static, so a parameter passed as a
    float would recompile for every new value; arrays are traced instead and one
    compilation serves a whole scan or continuation."""
    return jax.tree.map(lambda v: jnp.asarray(v, dtype=float), params)


def field(model, params):
    """y ↦ f(y; params) on one state of shape (dim,)."""
    return lambda y: model.vector_field(0.0, y, params)


@filter_jit
def jacobian(model, params, y):
    """J = ∂f/∂y at y, by forward-mode autodiff (dim forward passes)."""
    return jax.jacfwd(field(model, params))(y)
