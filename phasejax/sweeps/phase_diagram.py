"""Phase diagrams: an attractor catalogue in every cell of a parameter grid.

The grid (one or two swept parameters; the first indexes rows) is computed
row block by row block ("tiles"), each tile one batch of trajectories, each
written to the store before the next starts. With seeding on, a tile is one
row (unless `executor.cells_per_tile` says otherwise: seeds only cross tile
boundaries). A cell's initial conditions are
`count` samples of the box (seed sequence (seed, cell)) plus up to
`seed_from_neighbours` states on the attractors found in its neighbouring
cells of earlier tiles (the row before: j − 1, j, j + 1), so that an attractor
with a small basin is not lost between cells where it was found. Seeded
initial conditions count towards which attractors exist (n_r), never towards
basin fractions, which are over the random samples alone.

With `certify` on (the default) every fixpoint and cycle of a cell is
refined by Newton (`attractors.certify`) and n_r counts the certified stable
rolling cycles; `n_r_sampled` keeps the count of the sampled catalogue.

A cell is flagged `near_boundary` when its catalogue is sensitive to sampling
or round-off; `NEAR_BOUNDARY_DOC` says when, and is stored as the flag's
description.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import xarray as xr

from ..attractors import Kind, MappingOptions, default_box, sample_box
from ..attractors.certify import CODES, NOT_CONVERGED, UNSTABLE, CertifyOptions
from ..flow import Solver
from ..models import MODEL_NAMES, get_model
from .classes import NO_CLASS, ClassRegistry
from .provenance import provenance
from .store import TileStore
from .tiles import TiledSweep, run_tiles

STATUS_DOC = ("0 ok (settled, or ran its whole budget), 1 max_steps (an adaptive solver ran out of steps), "
              "2 non_finite (diverged), 3 off_rod (a ball left its rod), 4 solver_failed")
#: when a cell is flagged `near_boundary`: the variable's description in every dataset (a stored text)
NEAR_BOUNDARY_DOC = ("`near_boundary` when its catalogue is sensitive to sampling\n"
                     "or round-off: some of its random initial conditions stayed unresolved, or\n"
                     "(certified) a certified attractor is within `MARGIN` of losing stability\n"
                     "(|1 - max |mu|| < 0.05 for a cycle, |max Re lambda| < 0.05 /s for a fixpoint),\n"
                     "or the sampled and the certified n_r differ; (not certified) some attractor\n"
                     "was reached by at most `FEW` random initial conditions (or only by seeds).")
MAX_SLOTS = 24  # attractors stored per cell (a cell with more keeps the largest basins and says so)
FEW = 2
MARGIN = 0.05
TRAJECTORIES_PER_TILE = 4096


def mapping_options(job) -> MappingOptions:
    m = job.mapping
    solver = Solver(method=m.solver.method, dt=m.solver.dt, rtol=m.solver.rtol, atol=m.solver.atol)
    return MappingOptions(t_transient=m.t_transient, window=m.window, save_dt=m.save_dt, max_time=m.max_time,
                          settle_tol=m.settle_tol, solver=solver)


def certify_options(job):
    """False, or the certification of a job: the job's step when it integrates with fixed steps."""
    if not job.certify:
        return False
    solver = job.mapping.solver
    return CertifyOptions(dt=solver.dt) if solver.fixed_step else CertifyOptions()


class _Grid:
    def __init__(self, job):
        self.names = list(job.grid)
        self.axes = [job.grid[n].array() for n in self.names]
        self.shape = tuple(len(a) for a in self.axes)
        self.n_rows = self.shape[0]
        self.n_cols = self.shape[1] if len(self.shape) == 2 else 1

    def cell(self, i, j) -> dict:
        values = {self.names[0]: float(self.axes[0][i])}
        if len(self.names) == 2:
            values[self.names[1]] = float(self.axes[1][j])
        return values


def _rows_per_tile(job, grid: _Grid) -> int:
    per_cell = job.initial_conditions.count + job.initial_conditions.seed_from_neighbours
    if job.executor.cells_per_tile is not None:
        return max(1, job.executor.cells_per_tile // grid.n_cols)
    if job.initial_conditions.seed_from_neighbours:
        return 1  # seeds come from the rows of earlier tiles: one row a tile seeds every row
    return max(1, round(TRAJECTORIES_PER_TILE / (grid.n_cols * per_cell)))


@dataclasses.dataclass(frozen=True)
class _Variable:
    """A variable stored per cell: its dimensions after the grid's (sized by `_sizes`), the
    value of an empty cell, seed or slot, its dtype, and its attributes, where a name in
    braces is filled in per job (`_context`)."""

    dims: tuple[str, ...]
    fill: object
    dtype: object
    attrs: dict


_COUNTS = "number of distinct attractors, a mode and its mirror image once"
_NOT_A_CYCLE = "NaN: not a certified cycle"

#: What a phase diagram stores in every cell, in the order of the dataset: `_template`
#: lays it out over the grid, `_cell_record` starts each cell's record from it.
CELL_VARIABLES = {
    "n_r": _Variable((), 0, np.int16, {"long_name": "stable rolling limit cycles (n_r)", "units": "1",
                                       "description": _COUNTS + "{n_r_basis}"}),
    "n_r_sampled": _Variable((), 0, np.int16, {"long_name": "rolling limit cycles of the sampled catalogue",
                                               "units": "1", "description": _COUNTS + ", before certification"}),
    "n_backforth": _Variable((), 0, np.int16, {"long_name": "back-and-forth modes", "units": "1",
                                               "description": _COUNTS}),
    "n_nonrolling": _Variable((), 0, np.int16, {"long_name": "non-rolling attractors (fixpoints, 0:q cycles)",
                                                "units": "1", "description": _COUNTS}),
    "n_unresolved": _Variable((), 0, np.int16, {"long_name": "random initial conditions left unresolved",
                                                "units": "1"}),
    "n_diverged": _Variable((), 0, np.int16, {"long_name": "random initial conditions that diverged or left "
                                              "the rod", "units": "1"}),
    "near_boundary": _Variable((), False, bool, {"long_name": "catalogue sensitive to sampling",
                                                 "description": NEAR_BOUNDARY_DOC}),
    "label": _Variable(("ic",), NO_CLASS, np.int32,
                       {"long_name": "attractor class reached from each random initial condition",
                        "description": "index into the class coordinate"}),
    "status": _Variable(("ic",), 0, np.int8, {"long_name": "how each random initial condition's integration ended",
                                              "description": STATUS_DOC}),
    "seed_label": _Variable(("seed",), NO_CLASS, np.int32,
                            {"long_name": "attractor class reached from each neighbour-seeded initial condition",
                             "description": "-1: no seed in this slot"}),
    "attractor_class": _Variable(("slot",), NO_CLASS, np.int32, {"long_name": "class of each attractor found in "
                                                                              "the cell", "description": "-1: empty"}),
    "attractor_direction": _Variable(("slot",), 0, np.int8,
                                     {"long_name": "rolling direction (sign of <{velocity_symbol}>)", "units": "1"}),
    "attractor_fraction": _Variable(("slot",), 0.0, float,
                                    {"long_name": "basin fraction (random initial conditions)", "units": "1"}),
    "attractor_velocity": _Variable(("slot",), np.nan, float,
                                    {"long_name": "mean {velocity_name} <{velocity_symbol}>",
                                     "units": "{velocity_units}",
                                     "description": "NaN: empty slot or not a motion with a mean velocity"}),
    "attractor_period": _Variable(("slot",), np.nan, float, {"long_name": "period", "units": "s",
                                                             "description": "NaN: empty slot or not periodic"}),
    "attractor_state": _Variable(("slot", "coordinate"), np.nan, float,
                                 {"long_name": "a state on the attractor", "description": "NaN: empty slot"}),
    "attractor_certified": _Variable(("slot",), CODES[None], np.int8,
                                     {"long_name": "Newton's verdict on the attractor",
                                      "description": "1 stable, 0 unstable, -1 not converged, -2 not applicable "
                                                     "(quasi-periodic, chaotic, unresolved, diverged, empty slot, "
                                                     "or certification off)"}),
    "attractor_max_multiplier": _Variable(("slot",), np.nan, float,
                                          {"long_name": "largest nontrivial Floquet multiplier |mu| of the refined "
                                                        "cycle", "units": "1", "description": _NOT_A_CYCLE}),
    "attractor_trivial_error": _Variable(("slot",), np.nan, float,
                                         {"long_name": "|mu_trivial - 1| of the refined cycle", "units": "1",
                                          "description": _NOT_A_CYCLE}),
    "attractors_truncated": _Variable((), False, bool, {"long_name": f"more than {MAX_SLOTS} attractors: the "
                                                                     "smallest basins not stored"}),
}


def _sizes(n_ic: int, n_seed: int, dim: int) -> dict[str, int]:
    """The length of each per-cell dimension of `CELL_VARIABLES`."""
    return {"ic": n_ic, "seed": n_seed, "slot": MAX_SLOTS, "coordinate": dim}


def _context(job, model) -> dict[str, str]:
    """What the braces of `CELL_VARIABLES`' attributes stand for in this job."""
    velocity = model.velocity_quantity
    return {"velocity_name": velocity.name, "velocity_symbol": velocity.symbol, "velocity_units": velocity.units,
            "n_r_basis": ", certified stable by Newton" if job.certify else ", as sampled"}


def _empty(sizes: dict[str, int], cells: tuple[int, ...] = ()) -> dict[str, np.ndarray]:
    """Every variable at its fill value, over `cells` (the grid's shape; () for one cell)."""
    return {name: np.full(cells + tuple(sizes[d] for d in var.dims), var.fill, dtype=var.dtype)
            for name, var in CELL_VARIABLES.items()}


def _template(job, grid: _Grid, model, hopf) -> xr.Dataset:
    n_ic, n_seed = job.initial_conditions.count, job.initial_conditions.seed_from_neighbours
    dims = tuple(grid.names)
    context = _context(job, model)
    empty = _empty(_sizes(n_ic, n_seed, model.dim), grid.shape)
    data = {name: (dims + var.dims, empty[name],
                   {k: v.format(**context) if isinstance(v, str) else v for k, v in var.attrs.items()})
            for name, var in CELL_VARIABLES.items()}
    params = type(model.default_params())  # the units and names its parameters declare
    coords = {name: (name, axis, {"long_name": params.long_names.get(name, name),
                                  **({"units": params.units[name]} if name in params.units else {})})
              for name, axis in zip(grid.names, grid.axes)}
    coords.update(ic=np.arange(n_ic), seed=np.arange(n_seed), slot=np.arange(MAX_SLOTS),
                  coordinate=list(model.state_names))
    ds = xr.Dataset(data, coords=coords)
    if hopf is not None:
        ds["hopf_a"] = ("hopf_point", hopf[0], {"long_name": "Hopf line of model A (fixed rod): gain a",
                                                  "units": "1/m"})
        ds["hopf_eps"] = ("hopf_point", hopf[1], {"long_name": "Hopf line of model A (fixed rod): adaption rate ε",
                                                    "units": "m²/s"})
        ds["hopf_component"] = ("hopf_point", hopf[2], {"long_name": "connected piece of the Hopf line"})
    ds.attrs.update(provenance(job), kind="phase_diagram", title=f"phase diagram of {job.model}",
                    grid_dims=list(grid.names))
    return ds


def _hopf_line(job, grid: _Grid):
    """Model A's Hopf line over the grid's (a, ε) range, where a barrel job's grid sweeps both
    (a user's model with parameters of those names has nothing to do with model A's line)."""
    if not job.hopf_line or set(grid.names) != {"a", "eps"} or job.model not in MODEL_NAMES:
        return None
    if min(len(axis) for axis in grid.axes) < 2 or min(grid.axes[grid.names.index("eps")]) <= 0:
        return None  # no box to trace the curve in (one value on an axis, or ε from 0)
    from ..bifurcations import hopf_curve

    model = get_model("fixed_rod")
    shared = {k: v for k, v in job.params.items() if k in model.default_params().field_names()}
    params = model.default_params().replace(**shared)
    a_axis, eps_axis = grid.axes[grid.names.index("a")], grid.axes[grid.names.index("eps")]
    curve = hopf_curve(model, params, ranges={"a": (float(a_axis.min()), float(a_axis.max())),
                                              "eps": (float(eps_axis.min()), float(eps_axis.max()))},
                       lyapunov=False)
    a, eps = np.asarray(curve.values["a"], dtype=float), np.asarray(curve.values["eps"], dtype=float)
    gap = ~(np.isfinite(a) & np.isfinite(eps))  # NaN rows separate the curve's components
    component = np.cumsum(gap)[~gap]
    return a[~gap], eps[~gap], component.astype(np.int16)


def _seeds(prev: dict | None, j: int, n_seed: int, dim: int) -> np.ndarray:
    """States (m, dim) on the attractors of cells (prev row, j − 1 .. j + 1), one per (class, direction)."""
    if prev is None or n_seed == 0:
        return np.empty((0, dim))
    out, seen = [], set()
    for jj in (j, j - 1, j + 1):
        if not 0 <= jj < prev["cls"].shape[0]:
            continue
        for s in range(MAX_SLOTS):
            key = (int(prev["cls"][jj, s]), int(prev["dir"][jj, s]))
            if key[0] == NO_CLASS or not prev["seedable"][jj, s] or key in seen:
                continue
            seen.add(key)
            out.append(prev["state"][jj, s])
    return np.asarray(out[:n_seed]).reshape(-1, dim)


def _cell_record(cat, ids, n_ic, n_seed, dim):
    """The stored variables of one cell from its catalogue and class ids."""
    labels = np.asarray(ids, dtype=np.int32)[cat.labels]
    random_labels, seed_labels = labels[:n_ic], labels[n_ic:]
    atts = cat.attractors
    hits = np.bincount(cat.labels[:n_ic], minlength=len(atts))
    order = sorted(range(len(atts)), key=lambda k: -hits[k])[:MAX_SLOTS]
    rec = _empty(_sizes(n_ic, n_seed, dim))
    # counts as numbers: the store casts them to the stored dtype as it writes the tile
    rec.update({"n_r": cat.n_r, "n_r_sampled": cat.n_r if cat.n_r_sampled is None else cat.n_r_sampled,
                "n_backforth": cat.n_backforth, "n_nonrolling": cat.n_nonrolling,
                "n_unresolved": int(sum(hits[k] for k, a in enumerate(atts) if a.kind is Kind.UNRESOLVED)),
                "n_diverged": int(sum(hits[k] for k, a in enumerate(atts) if a.kind is Kind.DIVERGED)),
                "attractors_truncated": len(atts) > MAX_SLOTS})
    rec["label"][:] = random_labels
    if cat.statuses is not None:
        rec["status"][:] = cat.statuses[:n_ic]
    rec["seed_label"][:len(seed_labels)] = seed_labels
    real = [k for k, a in enumerate(atts) if a.kind.is_attractor]
    class_hits: dict[int, int] = {}
    for k in real:
        class_hits[ids[k]] = class_hits.get(ids[k], 0) + int(hits[k])
    if cat.certified:
        margins = [m for a in atts if a.certified in ("stable", "unstable")
                   for m in [_margin(a)] if m is not None]
        rec["near_boundary"] = (rec["n_unresolved"] > 0 or any(m < MARGIN for m in margins)
                                or rec["n_r"] != rec["n_r_sampled"])
    else:
        rec["near_boundary"] = rec["n_unresolved"] > 0 or any(h <= FEW for h in class_hits.values())
    for s, k in enumerate(order):
        a = atts[k]
        rec["attractor_class"][s] = ids[k]
        rec["attractor_direction"][s] = a.direction
        rec["attractor_fraction"][s] = hits[k] / n_ic
        if a.mean_velocity is not None:
            rec["attractor_velocity"][s] = a.mean_velocity
        if a.period is not None:
            rec["attractor_period"][s] = a.period
        if a.state:
            rec["attractor_state"][s] = a.state
        rec["attractor_certified"][s] = CODES[a.certified]
        if a.max_multiplier is not None:
            rec["attractor_max_multiplier"][s] = a.max_multiplier
        if a.trivial_multiplier_error is not None:
            rec["attractor_trivial_error"][s] = a.trivial_multiplier_error
    return rec


def _margin(att) -> float | None:
    """How far a certified attractor is from losing stability (`NEAR_BOUNDARY_DOC`)."""
    if att.max_multiplier is not None:
        return abs(1.0 - att.max_multiplier)
    if att.leading_eigenvalue is not None:
        return abs(att.leading_eigenvalue)
    return None


def _tile_arrays(records, grid: _Grid, rows) -> dict[str, np.ndarray]:
    """The records of a tile's cells stacked into arrays over (rows, columns, ...)."""
    out = {}
    for name in records[0][0]:
        stacked = np.stack([np.asarray(r[name]) for row in records for r in row])
        out[name] = stacked.reshape((len(rows),) + grid.shape[1:] + stacked.shape[1:])
    return out


def _previous_row(store: TileStore, row: int, grid: _Grid) -> dict | None:
    """The attractors of grid row `row` as stored (to seed the next row after a resume)."""
    if row < 0:
        return None
    ds = store.read_index(row, ["attractor_class", "attractor_direction", "attractor_state", "attractor_certified"])
    return _seed_source(ds["attractor_class"].values, ds["attractor_direction"].values,
                        ds["attractor_state"].values, ds["attractor_certified"].values, grid)


def _seed_source(cls, direction, state, certified, grid: _Grid) -> dict:
    """Seeds are states on the attractors of a row: not on those Newton found
    unstable (an exact unstable equilibrium, seeded, would stay on it)."""
    cls = np.asarray(cls).reshape(grid.n_cols, MAX_SLOTS)
    state = np.asarray(state).reshape(grid.n_cols, MAX_SLOTS, -1)
    certified = np.asarray(certified).reshape(grid.n_cols, MAX_SLOTS)
    return {"cls": cls, "dir": np.asarray(direction).reshape(grid.n_cols, MAX_SLOTS), "state": state,
            "seedable": np.isfinite(state).all(axis=-1) & (certified != CODES[UNSTABLE])}


def _derived(ds: xr.Dataset, registry: ClassRegistry, model) -> xr.Dataset:
    """Per-class basin fractions, mean speeds (named by `model.velocity_quantity`) and
    presence from the stored cells."""
    dims = ds["n_r"].dims
    n_class = len(registry.names)
    label = ds["label"].values
    fraction = np.stack([(label == k).mean(axis=-1) for k in range(n_class)], axis=-1)
    # an entry Newton found unstable, or could not confirm, is not counted as present (as in n_r)
    verdict = ds["attractor_certified"].values
    cls = np.where((verdict == CODES[UNSTABLE]) | (verdict == CODES[NOT_CONVERGED]), NO_CLASS,
                   ds["attractor_class"].values)
    speed = np.abs(ds["attractor_velocity"].values)
    velocity = model.velocity_quantity
    in_class = cls[..., None] == np.arange(n_class)  # (..., slot, class)
    found = in_class.any(axis=-2)
    with_speed = in_class & np.isfinite(speed)[..., None]
    count = with_speed.sum(axis=-2)
    total = np.where(with_speed, np.nan_to_num(speed)[..., None], 0.0).sum(axis=-2)
    mean_speed = np.where(count > 0, total / np.maximum(count, 1), np.nan)
    return xr.Dataset({
        "basin_fraction": (dims + ("class",), fraction,
                           {"long_name": "basin fraction of each attractor class (random initial conditions)",
                            "units": "1"}),
        "found": (dims + ("class",), found, {"long_name": "the class has an attractor in the cell",
                                             "description": "from random or neighbour-seeded initial conditions; "
                                                            "not counting entries certified unstable or not "
                                                            "converged"}),
        "mean_speed": (dims + ("class",), mean_speed,
                       {"long_name": f"|<{velocity.symbol}>| of the class's attractors in the cell",
                        "units": velocity.units,
                        "description": "NaN: the class is absent, or has no mean velocity (chaos, unresolved)"}),
    }, coords={"class": ("class", list(registry.names), {"long_name": "attractor class (mode family)"})})


def _finished(job, model, stored: xr.Dataset, registry: ClassRegistry, log) -> tuple[xr.Dataset, float | None]:
    """What is added to the store once every tile is in: per-class variables, and the borders if
    asked for; and the borders' wall time in s (None without borders)."""
    derived = _derived(stored, registry, model)
    if job.borders is None:
        return derived, None
    from .borders import borders_dataset

    start = time.perf_counter()
    borders = borders_dataset(job, xr.merge([stored, derived], combine_attrs="override"), model, log)
    wall = time.perf_counter() - start
    log(f"[{job.name}] borders computed in {wall:.0f} s")
    return xr.merge([derived, borders], combine_attrs="drop_conflicts"), wall


class PhaseDiagramSweep(TiledSweep):
    """A phase diagram as `tiles.run_tiles` runs it: tiles of whole grid rows, each
    row's catalogues seeded from the attractors of the row before (module docstring)."""

    fold_mirror = True

    def __init__(self, job):
        self.job = job
        self.model = get_model(job.model)
        self.grid = _Grid(job)
        self.options = mapping_options(job)
        rows_per_tile = _rows_per_tile(job, self.grid)
        self.tiles = [range(r, min(r + rows_per_tile, self.grid.n_rows))
                      for r in range(0, self.grid.n_rows, rows_per_tile)]
        self.row_size = self.grid.n_cols
        self.tiled_dim = self.grid.names[0]
        self.base = self.model.default_params().replace(**job.params)
        # jobs sample the fixed box they always had (their configs widen phi' themselves)
        self.box = default_box(self.model, self.base, scaled=False) | {
            k: tuple(v) for k, v in (job.initial_conditions.box or {}).items()}
        self.prev = None  # the seed source: attractors of the last row computed (or read back)
        self.borders_wall = None  # s, once `finish` has computed the borders

    def template(self) -> xr.Dataset:
        return _template(self.job, self.grid, self.model, _hopf_line(self.job, self.grid))

    def skipped(self, rows):
        self.prev = None

    def compute(self, rows, executor, registry, store):
        """The tile's stored arrays and the number of trajectories integrated; keeps the
        seed source for the next tile."""
        job, model, grid = self.job, self.model, self.grid
        if self.prev is None:
            self.prev = _previous_row(store, rows[0] - 1, grid)
        n_ic, n_seed = job.initial_conditions.count, job.initial_conditions.seed_from_neighbours
        cell_params, cell_y0 = [], []
        for i in rows:
            for j in range(grid.n_cols):
                p = self.base.replace(**grid.cell(i, j)).validate()
                y0 = sample_box(model, self.box, n_ic, [job.initial_conditions.seed, i * grid.n_cols + j])
                seeds = _seeds(self.prev if i == rows[0] else None, j, n_seed, model.dim)
                cell_params.append(p)
                cell_y0.append(np.concatenate([y0, seeds]))
        cats = executor.catalogues(model, cell_params, cell_y0, seed=job.initial_conditions.seed,
                                   options=self.options, certify=certify_options(job))
        records = [[_cell_record(cat, registry.assign(cat.attractors), n_ic, n_seed, model.dim)
                    for cat in cats[r * grid.n_cols:(r + 1) * grid.n_cols]] for r in range(len(rows))]
        last = records[-1]
        self.prev = _seed_source([r["attractor_class"] for r in last], [r["attractor_direction"] for r in last],
                                 [r["attractor_state"] for r in last], [r["attractor_certified"] for r in last],
                                 grid)
        return _tile_arrays(records, grid, rows), sum(len(y) for y in cell_y0)

    def finish(self, stored, registry, log):
        ds, self.borders_wall = _finished(self.job, self.model, stored, registry, log)
        return ds

    def tile_line(self, tile, cells_done, total, computed_now, rate, eta):
        return (f"[{self.job.name}] tile {tile + 1}/{len(self.tiles)}: {cells_done}/{total} cells, "
                f"{rate:,.0f} trajectories/s, ETA {eta:.0f} s")


def run_phase_diagram(job, directory, *, log=print, progress=None, restart=False) -> tuple[xr.Dataset, dict]:
    """Compute (or resume) the job into `directory`/<name>.zarr; return the dataset and a run summary.

    `log` gets one line per tile (unless `progress` is given) and per stage; `progress`, if given, is
    called at the start and after every tile with (cells done, cells in all, trajectories/s, ETA in s)."""
    sweep = PhaseDiagramSweep(job)
    ds, run = run_tiles(sweep, directory, log=log, progress=progress, restart=restart)
    summary = {"job": job.name, "dataset": str(run.path), "cells": sweep.grid.n_rows * sweep.grid.n_cols,
               "tiles": len(sweep.tiles), "tiles_computed_now": run.tiles_computed_now, "wall_s": round(run.wall, 2),
               # of wall_s: the borders' continuation (None when the job has none or they were read back)
               "borders_s": None if sweep.borders_wall is None else round(sweep.borders_wall, 2),
               "trajectories_now": run.trajectories,
               "trajectories_per_s": round(run.trajectories / run.wall, 1) if run.trajectories else None,
               "n_r_cells": {int(k): int((ds["n_r"].values == k).sum()) for k in np.unique(ds["n_r"].values)},
               "near_boundary_cells": int(ds["near_boundary"].values.sum()), "classes": list(ds["class"].values)}
    if "border_agreement" in ds:
        from .borders import agreement_summary

        summary["border_agreement"] = agreement_summary(ds)
    if job.certify:
        verdicts = ds["attractor_certified"].values
        summary["certified"] = {name: int((verdicts == code).sum()) for name, code in CODES.items() if name}
        summary["cells_n_r_changed_by_certification"] = int((ds["n_r"].values != ds["n_r_sampled"].values).sum())
    return ds, summary
