"""Basin maps: the attractor reached from every pixel of a 2-D slice of initial conditions.

A thin `tiles.TiledSweep` over the tile loop phase diagrams run too (`tiles.run_tiles`).

Two state coordinates vary on a grid (`y` indexes rows, `x` columns; the
dimensions are named ``<coordinate>_0``: initial values), the others are
fixed, at one parameter point. Rows are computed in tiles of about
`TRAJECTORIES_PER_TILE` pixels, one catalogue per pixel row; each row's
attractors are matched to the classes found before by mode family, direction
and features
(`classes.ClassRegistry` with `fold_mirror=False`: a left and a right 1:1
mode are different basins). Once every row is in, the map's basin entropy,
boundary basin entropy and uncertainty exponent are derived from the labels
(`basin_entropy.py`, docs/robustness.md).
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import xarray as xr

from ..models import get_model
from .basin_entropy import BOX_SIZE, basin_entropy, uncertainty_exponent
from .classes import NO_CLASS, ClassRegistry
from .phase_diagram import STATUS_DOC, TRAJECTORIES_PER_TILE, certify_options, mapping_options
from .provenance import provenance
from .tiles import TiledSweep, run_tiles


def _axes(job):
    ic = job.initial_conditions
    return (f"{ic.y.coordinate}_0", ic.y.array()), (f"{ic.x.coordinate}_0", ic.x.array())


def _template(job, model, params) -> xr.Dataset:
    (ydim, ys), (xdim, xs) = _axes(job)
    ic = job.initial_conditions
    ds = xr.Dataset(
        {"label": ((ydim, xdim), np.full((len(ys), len(xs)), NO_CLASS, np.int32),
                   {"long_name": "attractor class reached from each initial condition",
                    "description": "index into the class coordinate"}),
         "status": ((ydim, xdim), np.zeros((len(ys), len(xs)), np.int8),
                    {"long_name": "how each initial condition's integration ended", "description": STATUS_DOC})},
        coords={dim: (dim, values, {"long_name": f"initial {model.state_symbols[model.state_names.index(name)]}",
                                    "units": model.state_units[model.state_names.index(name)]})
                for dim, values, name in ((ydim, ys, ic.y.coordinate), (xdim, xs, ic.x.coordinate))})
    ds.attrs.update(provenance(job), kind="basins", title=f"basins of {job.model}",
                    params=json.dumps(params.as_dict()), fixed=json.dumps(_fixed(job, model)), grid_dims=[ydim, xdim],
                    parameter_point=", ".join(f"{k} = {float(v):g}" for k, v in params.as_dict().items()
                                              if k in job.params) or "the model's default parameters")
    return ds


def _fixed(job, model) -> dict:
    ic = job.initial_conditions
    return {n: float(ic.fixed.get(n, 0.0)) for n in model.state_names if n not in (ic.x.coordinate, ic.y.coordinate)}


class BasinSweep(TiledSweep):
    """A basin map as `tiles.run_tiles` runs it: tiles of whole pixel rows, one
    catalogue per pixel row, all rows of a tile in one batch."""

    fold_mirror = False

    def __init__(self, job):
        self.job = job
        self.model = get_model(job.model)
        self.params = self.model.default_params().replace(**job.params).validate()
        self.options = mapping_options(job)
        ic = job.initial_conditions
        (self.tiled_dim, self.ys), (_, self.xs) = _axes(job)
        rows_per_tile = job.executor.cells_per_tile // len(self.xs) if job.executor.cells_per_tile else \
            round(TRAJECTORIES_PER_TILE / len(self.xs))
        rows_per_tile = max(1, rows_per_tile)
        self.tiles = [range(r, min(r + rows_per_tile, len(self.ys))) for r in range(0, len(self.ys), rows_per_tile)]
        self.row_size = len(self.xs)
        names = self.model.state_names
        self.base_state = np.array([_fixed(job, self.model).get(n, 0.0) for n in names])
        self.iy, self.ix = names.index(ic.y.coordinate), names.index(ic.x.coordinate)

    def template(self) -> xr.Dataset:
        return _template(self.job, self.model, self.params)

    def compute(self, rows, executor, registry, store):
        row_y0 = []
        for i in rows:
            y0 = np.tile(self.base_state, (len(self.xs), 1))
            y0[:, self.iy], y0[:, self.ix] = self.ys[i], self.xs
            row_y0.append(y0)
        cats = executor.catalogues(self.model, [self.params] * len(rows), row_y0, seed=None, options=self.options,
                                   certify=certify_options(self.job))
        labels = np.stack([np.asarray(registry.assign(cat.attractors), dtype=np.int32)[cat.labels] for cat in cats])
        statuses = np.stack([np.zeros(len(self.xs), np.int8) if cat.statuses is None else cat.statuses
                             for cat in cats])
        return {"label": labels, "status": statuses}, labels.size

    def finish(self, stored, registry, log):
        return _derived(stored, registry, self.model)

    def tile_line(self, tile, cells_done, total, computed_now, rate, eta):
        return (f"[{self.job.name}] tile {tile + 1}/{len(self.tiles)}: {computed_now} pixels now, {rate:,.0f} "
                f"trajectories/s, ETA {eta:.0f} s")


def run_basins(job, directory, *, log=print, progress=None, restart=False) -> tuple[xr.Dataset, dict]:
    """Compute (or resume) the basin map into `directory`/<name>.zarr; return it and a run summary.

    `log` and `progress` as for `run_phase_diagram` (pixels instead of cells)."""
    sweep = BasinSweep(job)
    ds, run = run_tiles(sweep, directory, log=log, progress=progress, restart=restart)
    return ds, {"job": job.name, "dataset": str(run.path), "pixels": len(sweep.ys) * len(sweep.xs),
                "tiles": len(sweep.tiles), "tiles_computed_now": run.tiles_computed_now, "wall_s": round(run.wall, 2),
                "trajectories_per_s": round(run.trajectories / run.wall, 1) if run.trajectories else None,
                "classes": {str(n): round(float(f), 4)
                            for n, f in zip(ds["class"].values, ds["basin_fraction"].values)},
                **_uncertainty_summary(ds["label"].values)}


def _measures(label: np.ndarray):
    """The label map's basin entropy, in boxes of `BOX_SIZE` pixels (the shorter side on a
    smaller map), and its uncertainty exponent (`basin_entropy.py`)."""
    return basin_entropy(label, min(BOX_SIZE, *label.shape)), uncertainty_exponent(label)


def _uncertainty_summary(label: np.ndarray) -> dict:
    """The run summary's `basin_entropy` and `uncertainty_exponent`, as JSON has them (NaN as None)."""
    entropy, exponent = _measures(label)
    plain = lambda d: {k: None if isinstance(v, float) and math.isnan(v) else list(v) if isinstance(v, tuple) else v
                       for k, v in d.items()}
    return {"basin_entropy": plain(dataclasses.asdict(entropy)) | {"fractal_boundary": entropy.fractal_boundary},
            "uncertainty_exponent": plain(dataclasses.asdict(exponent))}


def _uncertainty(label: np.ndarray) -> xr.Dataset:
    """The dataset's variables of `_measures` (docs/jobs.md)."""
    entropy, exponent = _measures(label)
    boxes = {"units": "nat", "box_size": entropy.box_size, "n_boxes": entropy.n_boxes,
             "n_boundary_boxes": entropy.n_boundary_boxes}
    error = {"units": "nat", "description": "the spread of the boxes' entropies / sqrt(boxes averaged); "
                                            "NaN with fewer than two"}
    return xr.Dataset({
        "basin_entropy": ((), entropy.basin_entropy,
                          {"long_name": "basin entropy S_b: mean Gibbs entropy of the boxes of box_size x box_size "
                                        "pixels", **boxes}),
        "basin_entropy_stderr": ((), entropy.basin_entropy_stderr, {"long_name": "standard error of S_b", **error}),
        "boundary_basin_entropy": ((), entropy.boundary_basin_entropy,
                                   {"long_name": "boundary basin entropy S_bb: the mean over the boxes holding more "
                                                 "than one class", **boxes,
                                    "description": "S_bb > log 2: a fractal boundary (a sufficient condition); "
                                                   "NaN: no box holds two classes"}),
        "boundary_basin_entropy_stderr": ((), entropy.boundary_basin_entropy_stderr,
                                          {"long_name": "standard error of S_bb", **error}),
        "uncertainty_exponent": ((), exponent.alpha,
                                 {"long_name": "uncertainty exponent alpha: uncertain_fraction ~ eps^alpha",
                                  "units": "1", "description": "1: a smooth boundary, below 1 a fractal one (of "
                                  "box-counting dimension 2 - alpha); NaN: fewer than two eps with uncertain pixels"}),
        "uncertainty_exponent_stderr": ((), exponent.alpha_stderr,
                                        {"long_name": "standard error of alpha, from the residuals of its fit",
                                         "units": "1", "description": "NaN: fewer than three eps fitted"}),
        "uncertain_fraction": ("uncertainty_eps", np.array(exponent.fraction, float),
                               {"long_name": "fraction of the pixels tested whose class differs from that of a "
                                             "pixel eps rows or columns away", "units": "1",
                                "n_pixels": exponent.n_cells,
                                "description": "the same pixels at every eps: those at least max(eps) pixels "
                                               "from every edge"}),
    }, coords={"uncertainty_eps": ("uncertainty_eps", np.array(exponent.eps, np.int32),
                                   {"long_name": "distance eps of the uncertainty exponent", "units": "pixels"})})


def _derived(ds: xr.Dataset, registry: ClassRegistry, model) -> xr.Dataset:
    label = ds["label"].values
    n_class = len(registry.names)
    velocity = [math.nan if f[0] is None else float(f[0]) for f in registry.features]
    period = [math.nan if f[1] is None else float(f[1]) for f in registry.features]
    return xr.merge([xr.Dataset({
        "basin_fraction": ("class", np.array([(label == k).mean() for k in range(n_class)]),
                           {"long_name": "fraction of the slice's pixels in each basin", "units": "1"}),
        "class_mean_velocity": ("class", np.array(velocity),
                                {"long_name": f"<{model.velocity_quantity.symbol}> of each class's first "
                                              "attractor", "units": model.velocity_quantity.units,
                                 "symbol": model.velocity_quantity.symbol,
                                 "description": "NaN: not a motion with a mean velocity"}),
        "class_period": ("class", np.array(period), {"long_name": "period", "units": "s",
                                                     "description": "NaN: not periodic"}),
    }, coords={"class": ("class", list(registry.names), {"long_name": "attractor class"})}), _uncertainty(label)])
