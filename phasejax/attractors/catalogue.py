"""The attractor catalogue of one parameter point: every attractor reached
from a set of initial conditions, classified, deduplicated modulo symmetries,
with basin fractions."""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from .._display import html_table, text_table, value_text
from ..errors import check_value
from ..models import AbstractModel, AbstractParams
from ..models._base import GENERIC_VELOCITY, Quantity
from .certify import SEED_ONLY, CertifyOptions, certify_cells, wrapped_state
from .certify import certified_catalogue  # noqa: F401  (importable from here, as it was defined here)
from .classify import Outcome
from .group import group_records, symmetry_classes
from .kinds import Kind
from .mapping import GroupingOptions, MappingOptions, MappingResult, map_initial_conditions, orbit_sampler
from .sampling import default_box, sample_box


@dataclasses.dataclass
class Attractor:
    """One attractor (or, for kinds ``unresolved``/``diverged``, one bin of
    initial conditions that reached none)."""

    kind: Kind
    label: str | None
    p: int | None
    q: int | None
    direction: int
    mean_velocity: float | None
    period: float | None
    amplitude: float | None
    count: int
    basin_fraction: float
    basin_fraction_se: float
    symmetry_class: int
    state: list[float]
    certified: str | None = None  # "stable" | "unstable" | "not_converged"; None: not applicable or not certified
    max_multiplier: float | None = None  # largest nontrivial Floquet |mu| of the refined cycle
    multipliers: list | None = None  # Floquet multipliers of the refined cycle, [[re, im], ...] by decreasing |mu|
    trivial_multiplier_error: float | None = None
    leading_eigenvalue: float | None = None  # largest Re(lambda) of a refined fixpoint (1/s)
    note: str | None = None

    def __post_init__(self):
        self.kind = Kind(self.kind)  # a kind given by name (JSON, tests) becomes the enum member

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclasses.dataclass
class Catalogue:
    model: str
    params: dict
    n_ic: int
    seed: int | None
    attractors: list[Attractor]
    labels: np.ndarray  # attractor index of each initial condition
    stats: dict
    certified: bool = False  # entries refined by Newton (`certify`), merged where one orbit
    n_r_sampled: int | None = None  # n_r before certification (None: not certified, then n_r)
    statuses: np.ndarray | None = None  # how each initial condition's integration ended (flow.Status codes)
    velocity: Quantity = GENERIC_VELOCITY  # what the model's mean velocity is (the model's `velocity_quantity`)
    amplitude_units: str = ""  # the model's `amplitude_units`

    def _classes(self, counted) -> int:
        """Symmetry classes of the kinds `counted(kind)` holds for; once certified, of certified stable
        entries only."""
        return len({a.symmetry_class for a in self.attractors
                    if counted(a.kind) and (not self.certified or a.certified == "stable")})

    @property
    def n_r(self) -> int:
        """Distinct stable rolling limit cycles, a mode and its mirror image once
        (certified stable ones, if the catalogue is certified)."""
        return self._classes(lambda kind: kind is Kind.ROLLING)

    @property
    def n_backforth(self) -> int:
        return self._classes(lambda kind: kind.is_backforth)

    @property
    def n_nonrolling(self) -> int:
        return self._classes(lambda kind: kind.is_nonrolling)

    def _count(self, kind) -> int:
        return sum(a.count for a in self.attractors if a.kind == kind)

    def _columns(self) -> tuple[str, ...]:
        return ("class", "kind", "label", "dir", self.velocity.heading(), "period s",
                f"ampl {self.amplitude_units}".rstrip(), "basin", "± se", "certified", "max|mu|")

    def _rows(self):
        return [(a.symmetry_class, a.kind, a.label, a.direction, a.mean_velocity, a.period, a.amplitude,
                 round(a.basin_fraction, 4), round(a.basin_fraction_se, 4), a.certified, a.max_multiplier)
                for a in self.attractors]

    def _title(self) -> str:
        # the barrels' plane (a, ε) when the model has it, else every parameter
        shown = [k for k in ("a", "eps") if k in self.params] or list(self.params)
        where = ", ".join(f"{k} = {value_text(self.params[k])}" for k in shown)
        sampled = ("" if not self.certified or self.n_r_sampled in (None, self.n_r)
                   else f" (sampled: {self.n_r_sampled})")
        return (f"{self.model} at {where}: {self.n_ic} initial conditions, seed {self.seed}"
                + (", certified" if self.certified else "")
                + f"; n_r = {self.n_r}{sampled}, n_backforth = {self.n_backforth}, "
                  f"n_nonrolling = {self.n_nonrolling}, unresolved = {self._count(Kind.UNRESOLVED)}, "
                  f"diverged = {self._count(Kind.DIVERGED)}")

    def __repr__(self) -> str:
        return f"Catalogue({self._title()})\n" + text_table(self._columns(), self._rows())

    def _repr_html_(self) -> str:
        return html_table(self._columns(), self._rows(), caption=self._title())

    def as_dict(self) -> dict:
        return {
            "model": self.model, "params": self.params, "n_ic": self.n_ic, "seed": self.seed,
            "n_r": self.n_r, "n_r_sampled": self.n_r if self.n_r_sampled is None else self.n_r_sampled,
            "certified": self.certified, "n_backforth": self.n_backforth, "n_nonrolling": self.n_nonrolling,
            "n_unresolved": self._count(Kind.UNRESOLVED), "n_diverged": self._count(Kind.DIVERGED),
            "attractors": [a.as_dict() for a in self.attractors], "stats": self.stats,
            "units": {"mean_velocity": self.velocity.units, "period": "s", "amplitude": self.amplitude_units},
        }


def _attractor(model, rep: Outcome, count: int, n: int, symmetry_class: int) -> Attractor:
    f = rep.features
    settled = rep.p is not None
    irregular = rep.kind.is_irregular
    fraction = count / n
    return Attractor(
        kind=rep.kind, label=rep.label, p=None if rep.p is None else abs(rep.p), q=rep.q,
        direction=rep.direction,
        mean_velocity=float(f.mean_velocity) if (settled or irregular) and model.rolls else None,
        period=float(f.period) if settled else None,
        amplitude=float(f.amplitude) if settled or irregular else None,
        count=count, basin_fraction=fraction, basin_fraction_se=math.sqrt(fraction * (1 - fraction) / n),
        symmetry_class=symmetry_class, state=wrapped_state(model, f.state) if f.state is not None else [],
    )


def _assemble(model: AbstractModel, params_dict: dict, mapped: MappingResult, rows: np.ndarray, clusters, reps,
              seed, stats: dict, grouping: GroupingOptions) -> Catalogue:
    """One parameter point's catalogue from its trajectories `rows` of `mapped`, grouped
    into `clusters` (positions within `rows`) with representatives `reps` (`group_records`)."""
    classes = symmetry_classes(model, reps, grouping)
    class_size = {k: sum(len(clusters[c]) for c in range(len(reps)) if classes[c] == k) for k in set(classes)}
    order = sorted(range(len(reps)), key=lambda c: (not reps[c].kind.is_attractor,
                                                     -class_size[classes[c]], classes[c], -reps[c].direction))
    n = len(rows)
    attractors, labels = [], np.empty(n, dtype=int)
    for new, c in enumerate(order):
        attractors.append(_attractor(model, reps[c], len(clusters[c]), n, classes[c]))
        labels[clusters[c]] = new
    class_ids: dict[int, int] = {}
    for a in attractors:  # classes numbered in order of appearance in the sorted list
        a.symmetry_class = class_ids.setdefault(a.symmetry_class, len(class_ids))
    statuses = np.asarray(mapped.records.status[rows], dtype=np.int8)
    return Catalogue(model.name, params_dict, n, seed, attractors, labels, stats, statuses=statuses,
                     velocity=model.velocity_quantity, amplitude_units=model.amplitude_units)


def _catalogues(model, params, mapped: MappingResult, cells: list[np.ndarray], cell_params: list[dict], seed,
                stats: dict, options: MappingOptions) -> list[Catalogue]:
    """A catalogue per cell (`cells[c]`: its trajectories), grouped with the orbit samples of
    all cells' representatives integrated together."""
    grouped = group_records(model, mapped, cells, orbit_sampler(model, params, mapped, options), options.grouping)
    return [_assemble(model, p, mapped, rows, clusters, reps, seed, stats, options.grouping)
            for p, rows, (clusters, reps) in zip(cell_params, cells, grouped)]


def _stats(mapped, wall: float) -> dict:
    return {
        "wall_s": round(wall, 3), "rounds": mapped.rounds, "settled_time_median": round(float(np.median(
            mapped.records.time)), 2) if len(mapped) else 0.0,
        "integrated_time": round(mapped.integrated_time, 1), "budget_time": mapped.budget_time,
        "early_stop_saving": round(1 - mapped.integrated_time / mapped.budget_time, 4),
    }


def catalogue(model: AbstractModel, params, initial_conditions=None, *, n_ic: int = 256, seed: int = 0,
              box=None, seeds=None, options: MappingOptions = MappingOptions(), certify=True,
              progress=None) -> Catalogue:
    """Every attractor reached from `initial_conditions` (or from `n_ic` samples
    of `box`, default `sampling.default_box`, with `seed`) at one parameter point.

    `seeds`: further states (m, dim) integrated with the others, to reach
    attractors whose basins the sample misses (a state near a known orbit, an
    orbit continued from elsewhere). Their attractors join the catalogue, but
    basin fractions count the sampled states only: an attractor reached from
    seeds alone has basin 0 and a note saying so.

    `certify`: True (default) or a `CertifyOptions` refines every fixpoint and
    cycle by Newton and decides its stability (`certify.py`); False keeps the
    sampled catalogue. `progress(stage, done, total)`, if given, is called with
    ``"integrating"`` (trajectories settled) after every round and with
    ``"certifying"`` (catalogue entries) before and after the certification."""
    params = params.validate()
    if initial_conditions is None:
        y0 = sample_box(model, box if box is not None else default_box(model, params), n_ic, seed)
    else:
        y0 = np.asarray(initial_conditions, dtype=float).reshape(-1, model.dim)
        seed = None
    n_sampled = len(y0)
    if seeds is not None:
        seeds = np.asarray(seeds, dtype=float).reshape(-1, model.dim)
        check_value("seeds", seeds, "any")
        y0 = np.concatenate([y0, seeds])
    start = time.perf_counter()
    mapped = map_initial_conditions(model, params, y0, options,
                                    None if progress is None else lambda done, n: progress("integrating", done, n))
    stats = _stats(mapped, 0.0)
    cat = _catalogues(model, params.broadcast((len(y0),)), mapped, [np.arange(len(y0))], [params.as_dict()], seed,
                      stats, options)[0]
    if len(y0) > n_sampled:
        cat = _sampled_basins(cat, n_sampled)
    if certify:
        if progress is not None:
            progress("certifying", 0, len(cat.attractors))
        cat = _certify(model, [params], [cat], certify)[0]
        if progress is not None:
            progress("certifying", len(cat.attractors), len(cat.attractors))
    cat.stats["wall_s"] = round(time.perf_counter() - start, 3)
    return cat


def _sampled_basins(cat: Catalogue, n_sampled: int) -> Catalogue:
    """Counts and basin fractions from the first `n_sampled` initial conditions
    (the sample); the rest were seeds. Labels keep the sample's."""
    labels = cat.labels[:n_sampled]
    for k, a in enumerate(cat.attractors):
        a.count = int(np.sum(labels == k))
        a.basin_fraction = a.count / n_sampled
        a.basin_fraction_se = math.sqrt(a.basin_fraction * (1 - a.basin_fraction) / n_sampled)
        if a.count == 0:
            a.note = SEED_ONLY
    stats = dict(cat.stats, n_seeds=len(cat.labels) - n_sampled)
    return dataclasses.replace(cat, n_ic=n_sampled, labels=labels, stats=stats)


def _certify(model, cell_params, cats, certify):
    return certify_cells(model, cell_params, cats, options=certify if isinstance(certify, CertifyOptions)
                         else CertifyOptions())


def catalogue_cells(model: AbstractModel, cell_params: list, cell_y0: list[np.ndarray], *,
                     seed=None, options: MappingOptions = MappingOptions(), certify=True) -> list[Catalogue]:
    """One catalogue per cell, every cell's initial conditions integrated as one batch.

    `cell_params[c]` is cell c's (validated, scalar) parameter point and
    `cell_y0[c]` its initial conditions (n_c, dim); the counts may differ.
    Each catalogue's stats hold the whole batch's mapping figures.
    """
    counts = [len(y) for y in cell_y0]
    trajectory_params = AbstractParams.stack(cell_params).take(np.repeat(np.arange(len(counts)), counts))
    start = time.perf_counter()
    mapped = map_initial_conditions(model, trajectory_params, np.concatenate(cell_y0), options)
    stats = _stats(mapped, 0.0)
    bounds = np.concatenate([[0], np.cumsum(counts)])
    cells = [np.arange(bounds[c], bounds[c + 1]) for c in range(len(counts))]
    out = _catalogues(model, trajectory_params, mapped, cells, [p.as_dict() for p in cell_params], seed, stats,
                      options)
    stats["wall_s"] = round(time.perf_counter() - start, 3)
    if certify:
        out = _certify(model, cell_params, out, certify)
    return out


def catalogue_grid(model: AbstractModel, params, *, n_ic: int = 64, seed: int = 0, box=None,
                   options: MappingOptions = MappingOptions(), certify=True) -> np.ndarray:
    """A catalogue for every cell of a parameter grid, all cells integrated as one batch.

    `params` fields broadcast to the grid's shape (e.g. a of shape (n_a, 1) and
    eps of shape (1, n_eps)); cell c gets `n_ic` samples of `box` drawn with
    the seed sequence (seed, c). Returns an object array of `Catalogue`s with
    the grid's shape; each one's stats hold the whole grid's mapping figures.
    """
    params = params.validate()
    shape = params.batch_shape()
    cells = math.prod(shape)
    flat = params.broadcast(shape)
    per_cell = [flat.take(np.unravel_index(c, shape)) for c in range(cells)]
    y0 = [sample_box(model, box if box is not None else default_box(model, p), n_ic, [seed, c])
          for c, p in enumerate(per_cell)]
    out = np.empty(cells, dtype=object)
    out[:] = catalogue_cells(model, per_cell, y0, seed=seed, options=options, certify=certify)
    return out.reshape(shape)
