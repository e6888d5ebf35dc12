"""The borders of a phase-diagram job: its store and config to the tracer's inputs, its results to variables.

`compute_borders(job, ds, model)` reads the finished dataset into a
`CertifiedMap` (`map_from_dataset`), the job's `borders:` section and solver into
`BordersOptions` (`options_from_job`), and calls `trace.trace_borders`;
`borders_dataset` adds `predict.predict_n_r` and writes the curves, the
prediction and its agreement with the certified n_r as the store's
``border_*`` variables (docs/jobs.md, "Borders").
"""

from __future__ import annotations

import json

import numpy as np
import xarray as xr

from ...attractors.certify import CODES, STABLE
from ...cycles import ShootingOptions
from ..classes import AttractorClass
from .certified_map import CertifiedMap
from .predict import predict_n_r
from .trace import ADAPTIVE_SHOOTING, BordersOptions, trace_borders


def map_from_dataset(ds: xr.Dataset, rows: str, cols: str,
                     logspace: tuple[bool, bool] = (False, False)) -> CertifiedMap:
    """The certified map of a phase-diagram dataset over its parameters `rows` × `cols`: its
    ``attractor_*`` variables and classes, as arrays."""
    def cells(name):
        return ds[name].transpose(rows, cols, ...).values

    return CertifiedMap(rows=rows, cols=cols, row_values=ds[rows].values, col_values=ds[cols].values,
                        attractor_class=cells("attractor_class"),
                        stable=cells("attractor_certified") == CODES[STABLE],
                        direction=cells("attractor_direction"), fraction=cells("attractor_fraction"),
                        period=cells("attractor_period"), state=cells("attractor_state"),
                        classes=tuple(AttractorClass.parse(str(n)) for n in ds["class"].values),
                        logspace=logspace)


def options_from_job(job) -> BordersOptions:
    """The job's `borders:` section as tracer options, shooting as its certification does: the
    job's fixed-step method at its step (RK4 is about 5× faster than Dopri8 at 1e-9 here), or,
    for an adaptive solver, Dopri8 at 1e-9."""
    cfg, solver = job.borders, job.mapping.solver
    shooting = ShootingOptions(method=solver.method, dt=solver.dt, max_newton=8) if solver.fixed_step else \
        ADAPTIVE_SHOOTING
    return BordersOptions(modes=cfg.modes if cfg.modes == "auto" else tuple(cfg.modes), min_cells=cfg.min_cells,
                          start=cfg.start, max_branches=cfg.max_branches, max_steps=cfg.max_steps,
                          curve_steps=cfg.curve_steps, max_period=cfg.max_period, shooting=shooting)


def _job_map(job, ds: xr.Dataset) -> CertifiedMap:
    rows, cols = list(job.grid)  # (a, eps): rows are the second parameter of the curves
    return map_from_dataset(ds, rows, cols, tuple(job.grid[name].logspace is not None for name in (rows, cols)))


def compute_borders(job, ds: xr.Dataset, model, log=print):
    """The border curves, stable segments and branch starts of the job's modes, from its finished cells."""
    base = model.default_params().replace(**job.params)
    result = trace_borders(model, base, _job_map(job, ds), options_from_job(job),
                           log=lambda line: log(f"[{job.name}] {line}"))
    return result.curves, result.segments, result.starts


def borders_dataset(job, ds: xr.Dataset, model, log=print) -> xr.Dataset:
    """The border variables of a finished phase diagram (docs/jobs.md, "Borders")."""
    from ...cycles.curves import CURVE_TYPES

    rows, cols = list(job.grid)
    curves, segments, starts = compute_borders(job, ds, model, log)
    first, second = cols, rows
    logscale = job.grid[cols].logspace is not None
    predicted = predict_n_r(segments, curves, first, second, ds[first].values, ds[second].values, logscale)
    agree = (predicted == ds["n_r"].values).astype(np.int8)
    points = [(c, k) for c, curve in enumerate(curves) for k in range(len(curve.values[first]))]
    out = xr.Dataset({
        "border_a" if second == "a" else f"border_{second}": (
            "border_point", np.array([curves[c].values[second][k] for c, k in points], dtype=float),
            {"long_name": f"border curves: {second}"}),
        "border_eps" if first == "eps" else f"border_{first}": (
            "border_point", np.array([curves[c].values[first][k] for c, k in points], dtype=float),
            {"long_name": f"border curves: {first}"}),
        "border_type": ("border_point", np.array([curves[c].type for c, _ in points], dtype="U16"),
                        {"long_name": "type of the special point the curve continues", "description":
                         ", ".join(CURVE_TYPES)}),
        "border_label": ("border_point", np.array([curves[c].label or "" for c, _ in points], dtype="U16"),
                         {"long_name": "p:q label of the branch the curve comes from"}),
        "border_curve": ("border_point", np.array([c for c, _ in points], dtype=np.int32),
                         {"long_name": "index of the curve the point belongs to"}),
        "border_bounds_stability": ("border_point", np.array([curves[c].bounds_stability for c, _ in points],
                                                             dtype=bool),
                                    {"long_name": "the curve bounds a region of stability of its branch"}),
        "border_n_r": ((rows, cols), predicted, {"long_name": "n_r predicted from the border curves", "units": "1"}),
        "border_agreement": ((rows, cols), agree, {"long_name": "predicted and certified n_r agree",
                                                   "description": "1 agree, 0 differ"}),
    })
    # the curves' provenance, on the variable (the store rewrites the dataset's attributes)
    out["border_curve"].attrs.update(
        starts=json.dumps(starts),
        curves=json.dumps([{"type": c.type, "label": c.label, "stable_label": c.stable_label,
                            "rolling_side": c.origin.rolling_side, "stop_reason": c.stop_reason,
                            "bounds_stability": bool(c.bounds_stability),
                            "origin": c.origin_values or {first: float(c.origin.value)}}
                           for c in curves]),
        segments=json.dumps([{"label": g.label, second: g.at, first: list(g.interval), "curves": list(g.ends)}
                             for g in segments]))
    return out


def agreement_summary(ds: xr.Dataset) -> dict:
    """Agreement of the border prediction with the certified n_r, over cells not near a boundary and over all."""
    agree = ds["border_agreement"].values.astype(bool)
    calm = ~ds["near_boundary"].values
    return {"cells_compared": int(calm.sum()), "agree": int((agree & calm).sum()),
            "fraction": round(float((agree & calm).sum() / max(1, calm.sum())), 4),
            "fraction_all_cells": round(float(agree.mean()), 4)}
