"""What every phasejax model provides.

A model is an `equinox.Module` whose fields are its *structure* (static: number
of rods, rod angles) and whose methods are pure functions of `(t, y, params)`.
The numbers that can be swept or batched live in a separate parameter pytree,
so that one model object serves a whole grid of parameters.
"""

from __future__ import annotations

import abc
import dataclasses
from typing import Callable, ClassVar

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._display import html_table, value_text
from .spec import ParameterError, check_value

StateMap = Callable[[jnp.ndarray], jnp.ndarray]


class AbstractParams(eqx.Module):
    """Parameters as a pytree of scalars (or broadcastable arrays, for batches).

    Subclasses declare `constraints`: for each field, ``">0"``, ``">=0"`` or
    ``"any"``; every field must also be finite.
    """

    constraints: ClassVar[dict[str, str]] = {}

    def replace(self, **changes) -> "AbstractParams":
        unknown = set(changes) - set(self.field_names())
        if unknown:
            name = sorted(unknown)[0]
            raise ParameterError(name, changes[name], f"one of {', '.join(self.field_names())}")
        return dataclasses.replace(self, **changes)

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))

    def batch_shape(self) -> tuple[int, ...]:
        """The broadcast shape of all fields."""
        return np.broadcast_shapes(*(np.shape(getattr(self, n)) for n in self.field_names()))

    def broadcast(self, shape: tuple[int, ...], dtype=float) -> "AbstractParams":
        """Every field as a numpy array of `shape` (for `jax.vmap`)."""
        return dataclasses.replace(
            self, **{n: np.broadcast_to(np.asarray(getattr(self, n), dtype=dtype), shape) for n in self.field_names()}
        )

    def as_dict(self) -> dict[str, float | list]:
        """Plain Python numbers (scalars) or nested lists (batched fields)."""
        out = {}
        for name in self.field_names():
            value = np.asarray(getattr(self, name))
            out[name] = value.item() if value.ndim == 0 else value.tolist()
        return out

    def __repr__(self) -> str:
        fields = ", ".join(f"{n}={value_text(getattr(self, n))}" for n in self.field_names())
        return f"{type(self).__name__}({fields})"

    def _repr_html_(self) -> str:
        return html_table(("parameter", "value"), [(n, getattr(self, n)) for n in self.field_names()],
                          caption=type(self).__name__)

    def validate(self) -> "AbstractParams":
        """Raise `ParameterError` for the first field outside its allowed range."""
        for name in self.field_names():
            check_value(name, getattr(self, name), self.constraints.get(name, "any"))
        return self


class AbstractModel(eqx.Module):
    """An autonomous ODE dy/dt = f(y; params) on a cylinder.

    Subclasses provide the vector field, the names of the state coordinates
    (in the order of the state vector), which of them are angles (they live on
    a circle and are integrated unwrapped), the domain in which the model is
    valid, and the symmetries of the flow.
    """

    name: ClassVar[str]
    #: True for models whose barrel rolls (they define `velocity`).
    rolls: ClassVar[bool] = False

    @property
    @abc.abstractmethod
    def state_names(self) -> tuple[str, ...]:
        """Names of the state coordinates, in order."""

    @property
    def dim(self) -> int:
        return len(self.state_names)

    @property
    def angle_indices(self) -> tuple[int, ...]:
        """Indices of state coordinates that are angles (mod 2π)."""
        return ()

    @abc.abstractmethod
    def default_params(self) -> AbstractParams:
        """The paper's parameter values."""

    @abc.abstractmethod
    def vector_field(self, t, y, params):
        """dy/dt at state `y`, of shape (dim, *batch) — the coordinate axis first,
        so that one call can evaluate a structure-of-arrays batch; parameter
        fields are scalars or broadcast against the batch axes."""

    def outside_domain(self, y, params):
        """True where the state has left the region where the model holds."""
        return jnp.zeros(jnp.shape(y)[1:], dtype=bool)

    # Integration coordinates: a model may integrate in other coordinates u
    # than its state y (e.g. with cos φ, sin φ carried along). u has the same
    # leading entries as y; the defaults are the identity.

    def to_integration(self, y):
        """u from y, shape (dim_u, *batch)."""
        return y

    def from_integration(self, u):
        """y from u."""
        return u

    def renormalise(self, u):
        """Project u back onto its constraint surface (called between segments)."""
        return u

    def integration_rates(self, rows, params):
        """du/dt as a tuple of rows, from u as a tuple of rows (each of the batch
        shape). The RK4 engine calls this; the default stacks the rows and calls
        `vector_field`, a model can do better by computing on rows directly."""
        return tuple(self.vector_field(0.0, jnp.stack(rows), params))

    def outside_domain_rows(self, rows, params):
        """`outside_domain` on u as a tuple of rows."""
        return self.outside_domain(jnp.stack(rows), params)

    def same_motion_maps(self) -> tuple[StateMap, ...]:
        """Generators of the maps y ↦ y' under which y and y' are the same physical
        state (e.g. the rod described from its other end). Attractors related by
        them must be counted once."""
        return ()

    def mirror_maps(self) -> tuple[StateMap, ...]:
        """Generators of the maps that send a motion to a *different* motion
        related by a symmetry of the physics (e.g. the left–right mirror)."""
        return ()

    def velocity(self, y, params):
        """The rolling velocity v_b; only for models with `rolls = True`."""
        raise NotImplementedError(f"model {self.name!r} does not roll: it has no velocity v_b")

    def mean_velocity(self, y_start, y_end, duration, params):
        """⟨v_b⟩ over a window, from the unwrapped rolling angle at its two ends."""
        raise NotImplementedError(f"model {self.name!r} does not roll: it has no mean velocity")

