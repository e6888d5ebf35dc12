"""Borders of the n_r regions, computed by continuation, and the cells' agreement with them.

For each rolling mode (a p:q label) the job names, or every rolling mode the
certified map holds (``modes: auto``):

1. **start**: the cell where the mode's class is certified stable with the
   largest basin (or the cell nearest `start`), its stored refined state and
   period shot to a periodic orbit (`cycles.shoot`);
2. **branch**: continued in the grid's column parameter (ε) over the grid's
   range (`cycles.continue_orbit`), special points located;
3. **curves**: every special point of the branch continued in the row
   parameter (a) over the grid's range (`cycles.special_point_curves`):
   fold, period-doubling, torus, branch-point and period-blowup curves.

**Prediction.** Each maximal run of stable points of a branch (a *stable
segment*) is bounded, at the start's row, by the special points at its two
ends; in the plane, its region of stability is bounded by the curves
continued from them. A cell is predicted inside the region when the straight
path, in (log ε, a), from the segment's middle point to the cell crosses
those curves an even number of times. The predicted n_r of a cell is the
number of stable segments (of different orbits: segments bounded by the same
special points are one) whose region holds it; `border_agreement` compares it
with the certified n_r. The rule assumes each region is bounded by the
curves of its own ends alone: where a region's border changes type away from
the start's row (a fold curve meeting a torus curve at a codimension-2 point),
or a curve stops inside the box, cells behind it can be mispredicted, and
docs/jobs.md lists such cells.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import xarray as xr

from ..attractors.certify import CODES, STABLE

BORDER_TYPES = ("fold", "period_doubling", "torus", "branch_point", "period_blowup")


@dataclasses.dataclass
class StableSegment:
    """A run of stable points of one branch: its middle point and the curves through its ends."""

    label: str
    reference: tuple[float, float]  # (first, second) parameter values
    curves: list[int]  # indices into the job's curve list
    ends: tuple  # identifies the segment: the special points at its ends


def _log(value: float, logscale: bool) -> float:
    return math.log(value) if logscale else value


def _segments_cross(p, q, r, s) -> bool:
    """Whether the segments pq and rs cross (proper intersection)."""
    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    d1, d2 = orient(r, s, p), orient(r, s, q)
    d3, d4 = orient(p, q, r), orient(p, q, s)
    return (d1 * d2 < 0) and (d3 * d4 < 0)


def crossings(start, end, polyline: np.ndarray) -> int:
    """How often the straight path start → end crosses the polyline (points (n, 2))."""
    count = 0
    for k in range(len(polyline) - 1):
        if _segments_cross(start, end, polyline[k], polyline[k + 1]):
            count += 1
    return count


def predict_n_r(segments: list[StableSegment], curves: list, first: str, second: str, first_axis, second_axis,
                logscale: bool) -> np.ndarray:
    """Predicted n_r over the grid (second_axis rows × first_axis columns)."""
    polylines = [np.column_stack([[_log(v, logscale) for v in c.values[first]], c.values[second]])
                 if len(c.values[first]) > 1 else None for c in curves]
    out = np.zeros((len(second_axis), len(first_axis)), dtype=np.int16)
    for seg in segments:
        ref = (_log(seg.reference[0], logscale), seg.reference[1])
        for i, b in enumerate(second_axis):
            for j, v in enumerate(first_axis):
                cell = (_log(float(v), logscale), float(b))
                n = sum(crossings(ref, cell, polylines[c]) for c in seg.curves if polylines[c] is not None)
                out[i, j] += (n % 2 == 0)
    return out


def _start_cell(ds: xr.Dataset, label: str, start: dict | None):
    """(i, j, slot) of the certified stable rolling `label` entry to start from, or None."""
    names = list(ds["class"].values)
    wanted = [k for k, n in enumerate(names) if n == f"rolling {label}" or n.startswith(f"rolling {label} #")]
    if not wanted:
        return None
    cls, verdict = ds["attractor_class"].values, ds["attractor_certified"].values
    ok = np.isin(cls, wanted) & (verdict == CODES[STABLE]) & (ds["attractor_direction"].values > 0)
    if not ok.any():
        return None
    hits = np.argwhere(ok)
    if start:
        dims = ds["n_r"].dims
        distance = sum(((ds[d].values[hits[:, k]] - start[d]) / np.ptp(ds[d].values)) ** 2
                       for k, d in enumerate(dims) if d in start)
        i, j, s = hits[int(np.argmin(distance))]
    else:
        fraction = ds["attractor_fraction"].values[ok]
        i, j, s = hits[int(np.argmax(fraction))]
    return int(i), int(j), int(s)


def _stable_segments(branch, curves: list, offset: int, label: str, second_value: float) -> list[StableSegment]:
    points = branch.points
    stable = [p.stable for p in points]
    out = []
    k = 0
    while k < len(points):
        if not stable[k]:
            k += 1
            continue
        end = k
        while end + 1 < len(points) and stable[end + 1]:
            end += 1
        edges = []
        for edge, beyond in ((k, k - 1), (end, end + 1)):
            if not 0 <= beyond < len(points):
                continue
            lo, hi = sorted((points[edge].value, points[beyond].value))
            for c, curve in enumerate(curves):
                if lo - 1e-9 <= curve.origin.value <= hi + 1e-9 and curve.bounds_stability:
                    edges.append(offset + c)
        mid = points[(k + end) // 2]
        ends = tuple(sorted(round(curves[c - offset].origin.value, 6) for c in edges))
        out.append(StableSegment(label, (float(mid.value), second_value), sorted(set(edges)), ends))
        k = end + 1
    return out


def compute_borders(job, ds: xr.Dataset, model, log=print):
    """The border curves and stable segments of the job's modes, from its finished cells."""
    from ..cycles import ContinuationOptions, ShootingOptions, continue_orbit, shoot, special_point_curves

    rows, cols = list(job.grid)  # (a, eps): rows are the second parameter of the curves
    first, second = cols, rows
    cfg = job.borders
    first_range = (float(ds[first].min()), float(ds[first].max()))
    second_range = (float(ds[second].min()), float(ds[second].max()))
    modes = cfg.modes
    if modes == "auto":
        names = [str(n) for n in ds["class"].values]
        modes = sorted({n.split(" ")[1] for n in names if n.startswith("rolling ")},
                       key=lambda lab: tuple(int(x) for x in lab.split(":")))
    base = model.default_params().replace(**job.params)
    shooting = ShootingOptions(rtol=cfg.tolerance, atol=cfg.tolerance, max_newton=8)
    curves, segments, starts = [], [], []
    for label in modes:
        where = _start_cell(ds, label, cfg.start)
        if where is None:
            log(f"[{job.name}] borders: no certified stable rolling {label} in the map: not continued")
            continue
        i, j, s = where
        params = base.replace(**{rows: float(ds[rows].values[i]), cols: float(ds[cols].values[j])}).validate()
        state = ds["attractor_state"].values[i, j, s]
        period = float(ds["attractor_period"].values[i, j, s])
        p, _ = (int(x) for x in label.split(":"))
        orbit = shoot(model, params, state, period, p, options=shooting)
        if not orbit.converged:
            log(f"[{job.name}] borders: rolling {label} at the start cell did not converge: not continued")
            continue
        branch = continue_orbit(model, params, orbit, first, first_range, label=label,
                                options=ContinuationOptions(shooting=shooting, max_period=cfg.max_period,
                                                            max_steps=cfg.max_steps))
        found = special_point_curves(model, params, branch, second, second_range, first_range)
        log(f"[{job.name}] borders: rolling {label} from {rows} = {params_value(params, rows):.4g}, "
            f"{cols} = {params_value(params, cols):.4g}: branch {len(branch.points)} points ({branch.stop_reason}), "
            f"{len(found)} curves")
        new = _stable_segments(branch, found, len(curves), label, params_value(params, second))
        known = {seg.ends for seg in segments if seg.ends}
        segments += [seg for seg in new if not seg.ends or seg.ends not in known]
        curves += found
        starts.append({"label": label, rows: params_value(params, rows), cols: params_value(params, cols)})
    return curves, segments, starts


def params_value(params, name: str) -> float:
    return float(getattr(params, name))


def borders_dataset(job, ds: xr.Dataset, model, log=print) -> xr.Dataset:
    """The border variables of a finished phase diagram (see the module docstring)."""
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
                         ", ".join(BORDER_TYPES)}),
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
        curves=json.dumps([{"type": c.type, "label": c.label, "stop_reason": c.stop_reason,
                            "bounds_stability": bool(c.bounds_stability), "origin": {first: float(c.origin.value)}}
                           for c in curves]),
        segments=json.dumps([{"label": g.label, "reference": list(g.reference), "curves": g.curves}
                             for g in segments]))
    return out


def agreement_summary(ds: xr.Dataset) -> dict:
    """Agreement of the border prediction with the certified n_r, over cells not near a boundary and over all."""
    agree = ds["border_agreement"].values.astype(bool)
    calm = ~ds["near_boundary"].values
    return {"cells_compared": int(calm.sum()), "agree": int((agree & calm).sum()),
            "fraction": round(float((agree & calm).sum() / max(1, calm.sum())), 4),
            "fraction_all_cells": round(float(agree.mean()), 4)}
