"""Basin maps: the attractor reached from every pixel of a 2-D slice of initial conditions.

Two state coordinates vary on a grid (`y` indexes rows, `x` columns; the
dimensions are named ``<coordinate>_0``: initial values), the others are
fixed, at one parameter point. Rows are computed in tiles of about
`TRAJECTORIES_PER_TILE` pixels, one catalogue per pixel row; each row's
attractors are matched to the classes found before by mode family, direction
and features
(`classes.ClassRegistry` with `fold_mirror=False`: a left and a right 1:1
mode are different basins).
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np
import xarray as xr

from ..interrupt import check as check_interrupt
from ..models import get_model
from .classes import NO_CLASS, ClassRegistry
from .executors import executor_for
from .phase_diagram import STATUS_DOC, TRAJECTORIES_PER_TILE, certify_options, mapping_options
from .provenance import provenance
from .store import TileStore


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
        coords={dim: (dim, values, {"long_name": f"initial {_symbol(name)}", "units": _unit(name)})
                for dim, values, name in ((ydim, ys, ic.y.coordinate), (xdim, xs, ic.x.coordinate))})
    ds.attrs.update(provenance(job), kind="basins", title=f"basins of {job.model}",
                    params=json.dumps(params.as_dict()), fixed=json.dumps(_fixed(job, model)), grid_dims=[ydim, xdim],
                    parameter_point=f"a = {float(params.a):g}, ε = {float(params.eps):g}")
    return ds


def _symbol(coordinate: str) -> str:
    name, index = coordinate.rstrip("0123456789"), coordinate[len(coordinate.rstrip("0123456789")):]
    symbol = {"phi": "φ", "dphi": "φ'", "x": "x", "dx": "x'", "v": "v", "b": "b"}.get(name, name)
    return symbol.replace("'", f"{index}'") if index and "'" in symbol else symbol + index


def _unit(coordinate: str) -> str:
    name = coordinate.rstrip("0123456789")
    return {"phi": "rad", "dphi": "rad/s", "x": "m", "dx": "m/s", "v": "m/s", "b": "m"}.get(name, "")


def _fixed(job, model) -> dict:
    ic = job.initial_conditions
    return {n: float(ic.fixed.get(n, 0.0)) for n in model.state_names if n not in (ic.x.coordinate, ic.y.coordinate)}


def run_basins(job, directory, *, log=print, progress=None) -> tuple[xr.Dataset, dict]:
    """Compute (or resume) the basin map into `directory`/<name>.zarr; return it and a run summary.

    `log` and `progress` as for `run_phase_diagram` (pixels instead of cells)."""
    model = get_model(job.model)
    params = model.default_params().replace(**job.params).validate()
    options = mapping_options(job)
    ic = job.initial_conditions
    (ydim, ys), (xdim, xs) = _axes(job)
    rows_per_tile = job.executor.cells_per_tile // len(xs) if job.executor.cells_per_tile else \
        round(TRAJECTORIES_PER_TILE / len(xs))
    rows_per_tile = max(1, rows_per_tile)
    tiles = [range(r, min(r + rows_per_tile, len(ys))) for r in range(0, len(ys), rows_per_tile)]
    path = Path(directory) / f"{job.name}.zarr"
    from ..config import resolved

    store = TileStore.open_or_create(path, lambda: _template(job, model, params), ydim, len(tiles), resolved(job),
                                     ClassRegistry(fold_mirror=False).as_dict(), tile_size=rows_per_tile)
    registry = ClassRegistry.from_dict(store.registry)
    done = store.tiles_done
    base_state = np.array([_fixed(job, model).get(n, 0.0) for n in model.state_names])
    iy, ix = model.state_names.index(ic.y.coordinate), model.state_names.index(ic.x.coordinate)
    start, pixels, total = time.perf_counter(), 0, len(ys) * len(xs)
    if progress is not None:
        progress(sum(len(tiles[k]) for k in range(len(tiles)) if done[k]) * len(xs), total, math.nan, math.nan)
    with executor_for(job.executor, needed=not all(done)) as executor:
        for t, rows in enumerate(tiles):
            check_interrupt()  # a Ctrl-C whose exception was lost (phasejax/interrupt.py)
            if done[t]:
                continue
            # one catalogue per pixel row, all rows of the tile in one batch
            row_y0 = []
            for i in rows:
                y0 = np.tile(base_state, (len(xs), 1))
                y0[:, iy], y0[:, ix] = ys[i], xs
                row_y0.append(y0)
            cats = executor.catalogues(model, [params] * len(rows), row_y0, seed=None, options=options,
                                       certify=certify_options(job))
            labels = np.stack([np.asarray(registry.assign(cat.attractors), dtype=np.int32)[cat.labels]
                               for cat in cats])
            statuses = np.stack([np.zeros(len(xs), np.int8) if cat.statuses is None else cat.statuses
                                 for cat in cats])
            store.write_tile(t, slice(rows[0], rows[-1] + 1), {"label": labels, "status": statuses},
                             registry.as_dict())
            pixels += labels.size
            elapsed = time.perf_counter() - start
            left = sum(len(tiles[k]) for k in range(t + 1, len(tiles)) if not done[k]) * len(xs)
            if progress is not None:
                progress(total - left, total, pixels / elapsed, elapsed / pixels * left)
            else:
                log(f"[{job.name}] tile {t + 1}/{len(tiles)}: {pixels} pixels now, {pixels / elapsed:,.0f} "
                    f"trajectories/s, ETA {elapsed / pixels * left:.0f} s")
    wall = time.perf_counter() - start
    ds = store.result(lambda stored: _derived(stored, registry))
    summary = {"job": job.name, "dataset": str(path), "pixels": total, "tiles": len(tiles),
               "tiles_computed_now": sum(1 for d in done if not d), "wall_s": round(wall, 2),
               "trajectories_per_s": round(pixels / wall, 1) if pixels else None,
               "classes": {str(n): round(float(f), 4) for n, f in zip(ds["class"].values, ds["basin_fraction"].values)}}
    return ds, summary


def _derived(ds: xr.Dataset, registry: ClassRegistry) -> xr.Dataset:
    label = ds["label"].values
    n_class = len(registry.names)
    velocity = [math.nan if f[0] is None else float(f[0]) for f in registry.features]
    period = [math.nan if f[1] is None else float(f[1]) for f in registry.features]
    return xr.Dataset({
        "basin_fraction": ("class", np.array([(label == k).mean() for k in range(n_class)]),
                           {"long_name": "fraction of the slice's pixels in each basin", "units": "1"}),
        "class_mean_velocity": ("class", np.array(velocity),
                                {"long_name": "<v_b> of each class's first attractor", "units": "m/s",
                                 "description": "NaN: not a motion with a mean velocity"}),
        "class_period": ("class", np.array(period), {"long_name": "period", "units": "s",
                                                     "description": "NaN: not periodic"}),
    }, coords={"class": ("class", list(registry.names), {"long_name": "attractor class"})})
