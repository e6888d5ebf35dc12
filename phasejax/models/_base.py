"""What every phasejax model provides.

A model is an `equinox.Module` whose fields are its *structure* (static: number
of rods, rod angles) and whose methods are pure functions of `(t, y, params)`.
The numbers that can be swept or batched live in a separate parameter pytree,
so that one model object serves a whole grid of parameters.

State layout (the one convention every layer relies on; docs/models.md):

- A state is a vector of `dim` numbers in the order of `state_names`.
- `vector_field` and the integration hooks take the coordinate axis *first*,
  (dim, *batch); everything the layers above store and hand to the
  observables (`velocity`, windows, orbits) has it *last*, (..., dim).
- The coordinates in `angle_indices` live on a circle and are integrated
  unwrapped, so they count turns. One period of a periodic orbit adds 2πp to
  each of them with one winding number p (the engine's orbits carry one p):
  a model whose angles wind at different rates (a drive phase beside a
  rotation) writes the faster one as a point (cos, sin) on a limit cycle.
- The layers above read the state only through the hooks of `AbstractModel`,
  never by column number or coordinate name.
"""

from __future__ import annotations

import abc
import dataclasses
import functools
import math
from typing import Callable, ClassVar, Iterable

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._display import html_table, value_text, with_units
from ..errors import ParameterError, check_value

StateMap = Callable[[jnp.ndarray], jnp.ndarray]


@dataclasses.dataclass(frozen=True)
class Quantity:
    """How tables, figures and stores name an observable: ``Quantity("barrel velocity",
    "v_b", "m/s")`` is printed as ``<v_b> m/s`` in a table's heading and
    ``<v_b> = 1.6 m/s`` in a line of text (docs/models.md)."""

    name: str  # in words, for long names of stored variables and axis labels
    symbol: str  # plain text in tables; figures set it in $…$, so "v_b" is v with a subscript b
    units: str = ""

    def heading(self) -> str:
        """The heading of a column of its means: ``<v_b> m/s``."""
        return f"<{self.symbol}> {self.units}".rstrip()

    def mean_text(self, value: str) -> str:
        """``<v_b> = {value} m/s`` for an already formatted value."""
        return f"<{self.symbol}> = {value} {self.units}".rstrip()


#: What a model that does not name its velocity (`AbstractModel.velocity_quantity`) prints.
GENERIC_VELOCITY = Quantity("velocity", "v")


def replace_field(tree, name: str, value):
    """The pytree `tree` (an `equinox.Module`) with attribute `name` set to `value`, the
    rest kept: `eqx.tree_at` for one field, by replacing the field's leaf in the flattened
    tree (its index found once per tree structure), ~20 µs where `eqx.tree_at` takes ~150
    (docs/performance.md). No constructor runs: nothing is converted or checked."""
    leaves, treedef = jax.tree.flatten(tree)
    index = _leaf_index(treedef, name)
    if index is None:  # not a leaf of its own (a None field, a nested pytree): the general route
        return eqx.tree_at(lambda t: getattr(t, name), tree, value)
    leaves[index] = value
    return jax.tree.unflatten(treedef, leaves)


class _Mark:
    """A placeholder leaf that knows its index (no static field can hold one)."""

    def __init__(self, index: int):
        self.index = index


@functools.cache
def _leaf_index(treedef, name: str) -> int | None:
    """The index among `treedef`'s leaves of attribute `name` of the root, or None (a static
    field, a nested pytree, or a pytree class that will not unflatten placeholders)."""
    try:
        value = getattr(jax.tree.unflatten(treedef, [_Mark(i) for i in range(treedef.num_leaves)]), name, None)
    except Exception:  # noqa: BLE001  (a user's pytree that checks its leaves: the general route)
        return None
    return value.index if isinstance(value, _Mark) else None


class AbstractParams(eqx.Module):
    """Parameters as a pytree of scalars (or broadcastable arrays, for batches).

    Subclasses declare `constraints`: for each field, ``">0"``, ``">=0"`` or
    ``"any"``; every field must also be finite. They may declare `units` and
    `long_names` (field -> text) for tables, figures and stores (`label`).

    A batch of parameter points is one instance with array fields (leading axes
    the batch): `stack` makes one from points, `take` takes points out of one,
    `broadcast` gives every field the batch's shape.
    """

    constraints: ClassVar[dict[str, str]] = {}
    #: field -> its units ("1/m"); absent: unknown or dimensionless.
    units: ClassVar[dict[str, str]] = {}
    #: field -> what it is, in words ("neuron gain a"); absent: the field's name.
    long_names: ClassVar[dict[str, str]] = {}

    @classmethod
    def label(cls, name: str) -> str:
        """An axis label for field `name`: ``neuron gain a (1/m)``, or the bare name."""
        return with_units(cls.long_names.get(name, name), cls.units.get(name, ""))

    def replace(self, **changes) -> "AbstractParams":
        unknown = set(changes) - set(self.field_names())
        if unknown:
            name = sorted(unknown)[0]
            raise ParameterError(name, changes[name], f"one of {', '.join(self.field_names())}")
        return dataclasses.replace(self, **changes)

    def with_value(self, name: str, value) -> "AbstractParams":
        """These parameters with field `name` set to `value` (a number, an array, or a value
        traced inside a compiled function), the others kept: ``replace(**{name: value})``
        for the one field a continuation or a scan moves, at a fraction of its cost
        (`replace_field`: no constructor runs). Refuses a name that is not a field."""
        try:
            return replace_field(self, name, value)
        except AttributeError:
            raise ParameterError(name, value, f"one of {', '.join(self.field_names())}") from None

    def take(self, index) -> "AbstractParams":
        """The point or points at `index` of a batch: every field, broadcast to the batch
        shape, indexed as numpy indexes (``field[index]``): an integer gives one point of a
        1-D batch (numpy scalars: compiled functions trace them rather than specialise on
        them), an integer array a batch of those points (repeated indices pad a batch).
        ``Params.stack(points).take(i)`` is ``points[i]``."""
        shape = self.batch_shape()
        return jax.tree.map(lambda leaf: np.broadcast_to(np.asarray(leaf), shape)[index], self)

    @classmethod
    def stack(cls, points: Iterable["AbstractParams"], dtype=float) -> "AbstractParams":
        """One batch of the parameter points `points` (instances of one class): every field
        the points' values stacked along a new leading axis, a numpy array of shape
        (len(points), *the field's shape) and of `dtype` (as `broadcast`: float64)."""
        points = list(points)
        kinds = {type(p) for p in points}
        if len(kinds) != 1 or not issubclass(next(iter(kinds)), cls):
            raise ParameterError("points", f"{len(points)} points of {', '.join(sorted(k.__name__ for k in kinds))}"
                                 if points else "[]", f"one or more points of one {cls.__name__} class")
        return jax.tree.map(lambda *leaves: np.stack([np.asarray(leaf, dtype=dtype) for leaf in leaves]), *points)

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
    """An autonomous ODE dy/dt = f(y; params) on a cylinder (the state layout: module docstring).

    A subclass must provide `name`, `state_names`, `default_params` and
    `vector_field`; every other hook has a default. The hooks, and who uses them
    (docs/models.md):

    Dynamics
      `state_names`, `dim`, `angle_indices`: the coordinates, and which are angles.
      `default_params()`: the parameter pytree (an `AbstractParams`).
      `vector_field(t, y, params)`: dy/dt (flow, cycles, bifurcations).
      `outside_domain(y, params)`: where the model stops holding (flow: `Status.OUTSIDE_DOMAIN`).
      `to_integration`, `from_integration`, `renormalise`, `integration_rates`,
      `outside_domain_rows`: other integration coordinates (flow's RK4 engine).
    Symmetries
      `same_motion_maps()`, `mirror_maps()`: orbits counted once / mirror twins (group).
    Attractor search (attractors/detect.py, sampling.py, cycles/shooting.py)
      `winding_index`: the angle whose turns per period are the winding p.
      `actuator_indices`: the coordinates whose cycles per period are q, and
      whose range is an orbit's amplitude.
      `section_index`, `section_level(params)`: the Poincaré section, upward
      crossings of that coordinate through that level.
      `sampling_box(params, scaled)`: where initial conditions are drawn from.
    Rotation observable (a model with `rolls = True`; detect, cycles, plotting)
      `velocity(y, params)`: the velocity whose sign is the direction of motion.
      `mean_velocity(y_start, y_end, duration, params)`: ⟨v⟩ from the winding angle.
    Units and names (tables, figures, stores)
      `velocity_quantity`: name, symbol and units of `velocity` (a `Quantity`).
      `state_symbols`, `state_units`: how each coordinate is written, and its units;
      `amplitude_units`: the units of an orbit's amplitude.
    Bifurcations (bifurcations/)
      `equilibrium_guess(params)`: where Newton starts for the reference equilibrium.
      `log_scaled_params`: parameters continued in log (positive, spanning decades).
    """

    name: ClassVar[str]
    #: True for models that roll (or rotate): they define `velocity` and `mean_velocity`.
    rolls: ClassVar[bool] = False
    #: Parameters that are naturally log-scaled: the Hopf curve is continued in log of them.
    log_scaled_params: ClassVar[tuple[str, ...]] = ()
    #: Name, symbol and units of `velocity` and `mean_velocity`, as tables and figures print them.
    velocity_quantity: ClassVar[Quantity] = GENERIC_VELOCITY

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

    @property
    def state_symbols(self) -> tuple[str, ...]:
        """How figures and stores write each coordinate (plain text: "φ'"); default its name."""
        return tuple(self.state_names)

    @property
    def state_units(self) -> tuple[str, ...]:
        """The units of each coordinate, in the order of `state_names` ("" where
        unknown or dimensionless: the default)."""
        return ("",) * self.dim

    @property
    def amplitude_units(self) -> str:
        """The units of an orbit's amplitude: those of the first actuator coordinate."""
        return self.state_units[self.actuator_indices[0]] if self.actuator_indices else ""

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

    # -- attractor search ------------------------------------------------------

    @property
    def winding_index(self) -> int | None:
        """The angle whose turns per period are an orbit's winding p (None: no angle,
        p = 0 always). Default: the first of `angle_indices`."""
        return self.angle_indices[0] if self.angle_indices else None

    @property
    def actuator_indices(self) -> tuple[int, ...]:
        """The coordinates whose cycles per period are q (the p:q label) and whose
        largest half range is an orbit's amplitude. With one, q counts its swings;
        with several on a winding orbit, the winding of the first two about the
        origin (docs/attractors.md). Default: the first coordinate that is not an angle."""
        return tuple(i for i in range(self.dim) if i not in self.angle_indices)[:1]

    @property
    def section_index(self) -> int:
        """The coordinate whose upward crossings of `section_level` are the Poincaré
        section. Default: the first actuator coordinate."""
        return self.actuator_indices[0]

    def section_level(self, params):
        """The level of the Poincaré section (a number, or an array broadcast against
        the parameters' batch), or None for the midpoint of the section coordinate's
        range over each window (the default: it suits any oscillating coordinate)."""
        return None

    def sampling_box(self, params, *, scaled: bool = True) -> dict[str, tuple[float, float]]:
        """name -> (low, high) for every state coordinate: where initial conditions are
        drawn from (`attractors.sample_box`). `scaled`: a box sized by the parameters
        (the catalogue's default) rather than the fixed one phase-diagram jobs keep.
        Default: the whole circle for angles, (−1, 1) for every other coordinate."""
        return {name: (0.0, 2 * math.pi) if i in self.angle_indices else (-1.0, 1.0)
                for i, name in enumerate(self.state_names)}

    # -- rotation observable (models with rolls = True) -----------------------

    def velocity(self, y, params):
        """The rolling velocity v_b of states y (..., dim); only for models with `rolls = True`."""
        raise NotImplementedError(f"model {self.name!r} does not roll: it has no velocity v_b")

    def mean_velocity(self, y_start, y_end, duration, params):
        """⟨v_b⟩ over a window, from the unwrapped rolling angle at its two ends."""
        raise NotImplementedError(f"model {self.name!r} does not roll: it has no mean velocity")

    # -- bifurcations -----------------------------------------------------------

    def equilibrium_guess(self, params) -> np.ndarray:
        """A state near the model's reference equilibrium (the barrels' off mode), where
        Newton starts (`bifurcations.off_mode`, the Hopf scans). Default: the origin."""
        return np.zeros(self.dim)

