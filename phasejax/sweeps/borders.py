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
segment*) is an interval [ε_lo, ε_hi] at the start's row a_0, bounded by the
special points at its ends (or a range bound, or a branch end). Row by row
away from a_0, each end is followed along the curve continued from its
special point, taking the curve's crossing of the row nearest the previous
row's value (in log ε for a log-spaced axis); the region ends at the first
row the curve does not reach, or where the interval closes (a cusp). An end
whose point could not be continued (a branch point) is held at its ε. The
predicted n_r of a cell is the number of mode labels with a stable segment
whose interval holds it (the segments of one label, found from different
start cells, are one family: their regions are joined, not added); a segment
with no curve at either end is known at its own row only.
`border_agreement` compares the prediction with the certified n_r. The rule
knows only the curves of a segment's own ends: where a region's border
changes from one curve to another away from a_0 (a fold curve meeting a
torus curve at a codimension-2 point), or a curve stops inside the box,
cells beyond are mispredicted; docs/jobs.md lists the disagreeing cells.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import xarray as xr

from ..attractors.certify import CODES, STABLE
from ..attractors.kinds import Kind
from .classes import AttractorClass


@dataclasses.dataclass
class StableSegment:
    """A run of stable points of one branch, at the branch's second-parameter value `at`: its
    first-parameter interval there, and what bounds it at each end (a curve index, or None: a
    range bound or a special point whose curve could not be continued, held at its value)."""

    label: str
    at: float
    interval: tuple[float, float]
    ends: tuple[int | None, int | None]
    points: tuple[int, int] = (0, -1)  # first and last index of the run in its branch's points

    @property
    def key(self) -> tuple:
        return (round(self.at, 9), round(self.interval[0], 6), round(self.interval[1], 6))


def _transform(value, logscale: bool):
    return np.log(value) if logscale else np.asarray(value, dtype=float)


def _row_crossings(curve_first: np.ndarray, curve_second: np.ndarray, level: float) -> np.ndarray:
    """First-parameter values where the polyline passes the second-parameter `level` (interpolated)."""
    out = []
    for k in range(len(curve_second) - 1):
        lo, hi = curve_second[k], curve_second[k + 1]
        if lo != hi and min(lo, hi) <= level <= max(lo, hi):
            w = (level - lo) / (hi - lo)
            out.append(curve_first[k] + w * (curve_first[k + 1] - curve_first[k]))
    return np.asarray(out)


def segment_intervals(seg: StableSegment, curves: list, first: str, second: str, levels: np.ndarray,
                      logscale: bool, bounds: tuple[float, float]) -> np.ndarray:
    """The segment's stable interval (lo, hi) of the first parameter at each second-parameter level
    (NaN where the region does not reach): each end followed from level to level along its curve,
    outwards from the segment's own level, taking the crossing nearest the previous one."""
    out = np.full((len(levels), 2), np.nan)
    start = int(np.argmin(np.abs(levels - seg.at)))
    followed = [end is not None and len(curves[end].values[first]) >= 2 for end in seg.ends]
    if not any(followed):  # nothing to follow: the segment is known at its own row only
        out[start] = seg.interval
        return out
    for direction in (1, -1):
        previous = [float(_transform(v, logscale)) for v in seg.interval]
        for i in range(start, len(levels) if direction > 0 else -1, direction):
            now = []
            for side, end in enumerate(seg.ends):
                if end is None or len(curves[end].values[first]) < 2:
                    now.append(previous[side])  # held: a range bound, or a curve that could not be continued
                    continue
                crossings = _row_crossings(_transform(np.asarray(curves[end].values[first]), logscale),
                                           np.asarray(curves[end].values[second], dtype=float), float(levels[i]))
                if not crossings.size:
                    now = None
                    break
                now.append(float(crossings[np.argmin(np.abs(crossings - previous[side]))]))
            if now is None or now[0] >= now[1]:
                break  # the curve ends short of this level, or the region closes (a cusp)
            out[i] = now
            previous = now
    inverse = np.exp if logscale else (lambda v: v)
    return np.where(np.isfinite(out), inverse(np.nan_to_num(out)), np.nan)


def predicted_regions(segments: list[StableSegment], curves: list, first: str, second: str, first_axis,
                      second_axis, logscale: bool) -> dict[str, np.ndarray]:
    """Mode label → (rows, cols) True where the curves predict that mode stable and rolling: the
    cells its segments' intervals, followed to the cell's row, hold, less the cells beyond its
    reversal curves. Segments of one label are one family met from different start cells, so
    their regions are joined."""
    first_axis, second_axis = np.asarray(first_axis, dtype=float), np.asarray(second_axis, dtype=float)
    bounds = (float(first_axis.min()), float(first_axis.max()))
    covered: dict[str, np.ndarray] = {}
    for seg in segments:
        intervals = segment_intervals(seg, curves, first, second, second_axis, logscale, bounds)
        lo, hi = intervals[:, :1], intervals[:, 1:]
        inside = (first_axis[None, :] >= lo) & (first_axis[None, :] <= hi)
        covered[seg.label] = covered.get(seg.label, np.zeros_like(inside)) | inside
    for curve in curves:  # a rolling mode's region ends where its cycle starts to change the sign of v_b
        if curve.type == "reversal" and curve.bounds_stability and curve.stable_label in covered \
                and curve.origin.rolling_side is not None and len(curve.values[first]) >= 2:
            covered[curve.stable_label] &= ~reversing_side(curve, first_axis, second_axis, logscale)
    return covered


def predict_n_r(segments: list[StableSegment], curves: list, first: str, second: str, first_axis, second_axis,
                logscale: bool) -> np.ndarray:
    """Predicted n_r over the grid (second_axis rows × first_axis columns): the number of mode
    labels whose predicted region (`predicted_regions`) holds the cell; two stable cycles of one
    label at one point are counted once."""
    out = np.zeros((len(second_axis), len(first_axis)), dtype=np.int16)
    for inside in predicted_regions(segments, curves, first, second, first_axis, second_axis, logscale).values():
        out += inside.astype(np.int16)
    return out


def _candidates(ds: xr.Dataset, labels: list[str], start: dict | None) -> list[tuple]:
    """Entries to start branches from: (i, j, slot, label, rolls) of the certified stable entries
    (direction +1) of `labels` that wind, rolling or back-and-forth drifting (rolls False: the
    same cycles where v_b changes sign, whose branch meets the rolling region at a reversal),
    largest basin first (or nearest `start` first)."""
    classes = _classes(ds)
    label_of = {k: c.label for k, c in enumerate(classes)
                if c.kind in (Kind.ROLLING, Kind.BACKFORTH_DRIFTING) and c.rank == 1 and not c.direction
                and c.label in labels}
    cls, verdict = ds["attractor_class"].values, ds["attractor_certified"].values
    ok = np.isin(cls, list(label_of)) & (verdict == CODES[STABLE]) & (ds["attractor_direction"].values > 0)
    hits = np.argwhere(ok)
    if start:
        dims = ds["n_r"].dims
        key = sum(((ds[d].values[hits[:, k]] - start[d]) / np.ptp(ds[d].values)) ** 2
                  for k, d in enumerate(dims) if d in start)
    else:
        key = -ds["attractor_fraction"].values[ok]
    order = hits[np.argsort(key, kind="stable")]
    return [(int(i), int(j), int(s_), label_of[int(cls[i, j, s_])], classes[int(cls[i, j, s_])].kind is Kind.ROLLING)
            for i, j, s_ in order]


def _classes(ds: xr.Dataset) -> list:
    """The dataset's classes as records (`sweeps.classes.AttractorClass`), in its order."""
    return [AttractorClass.parse(str(n)) for n in ds["class"].values]


def _duplicate(seg: "StableSegment", segments: list, curves: list, first: str, second: str, levels, logscale,
               bounds, overlap: float = 0.5) -> bool:
    """Whether `seg` is a segment already known: one of the same label whose region, followed to
    seg's row, covers more than `overlap` of seg's interval (in the axis's own scale). Two
    stable cycles of one family side by side at one parameter point would be missed this way;
    on the barrel the branches found from different cells are the same families met again.
    Another label's region is no evidence: the 1:3 of the n_r = 2 island lies inside the 1:1's."""
    row = np.asarray([seg.at])
    lo, hi = _transform(np.asarray(seg.interval), logscale)
    for other in segments:
        if other.label != seg.label:
            continue
        there = segment_intervals(other, curves, first, second, row, logscale, bounds)[0]
        if not np.all(np.isfinite(there)):
            continue
        o_lo, o_hi = _transform(there, logscale)
        common = min(hi, o_hi) - max(lo, o_lo)
        if common > overlap * max(hi - lo, 1e-12):
            return True
    return False


def _end_curve(curves: list, offset: int, edge, beyond) -> int | None:
    """The curve continued from the special point between branch points `edge` (stable) and
    `beyond` (unstable; None at a branch end, where a period-blowup curve may start)."""
    best, best_score = None, np.inf
    for c, curve in enumerate(curves):
        X = getattr(curve.origin, "X", None)
        if X is None:
            continue
        if beyond is None:
            score = np.linalg.norm(X - edge.X) if curve.type == "period_blowup" else np.inf
            ok = score < 1e-9
        else:
            gap = np.linalg.norm(beyond.X - edge.X)
            score = np.linalg.norm(X - edge.X) + np.linalg.norm(X - beyond.X)
            ok = score <= 1.5 * gap + 1e-9
        if ok and score < best_score:
            best, best_score = offset + c, score
    return best


def _stable_segments(branch, curves: list, offset: int, label: str, at: float, bounds,
                     margin=None) -> list[StableSegment]:
    """The maximal runs of stable points of `branch` that roll (rolling margin > 0, where
    `margin` is given: `cycles.curves.rolling_margin`), each with the curves through its two
    ends."""
    points = branch.points
    stable = [bool(p.stable) and (margin is None or not np.isfinite(margin[k]) or margin[k] > 0)
              for k, p in enumerate(points)]
    out, k = [], 0
    while k < len(points):
        if not stable[k]:
            k += 1
            continue
        end = k
        while end + 1 < len(points) and stable[end + 1]:
            end += 1
        pieces = []
        for edge, beyond in ((k, k - 1), (end, end + 1)):
            inside = 0 <= beyond < len(points)
            curve = _end_curve(curves, offset, points[edge], points[beyond] if inside else None)
            value = curves[curve - offset].origin.value if curve is not None else points[edge].value
            pieces.append((float(value), curve))
        (lo, c_lo), (hi, c_hi) = sorted(pieces, key=lambda piece: piece[0])
        if hi > lo:
            out.append((StableSegment(label, at, (lo, hi), (c_lo, c_hi), (k, end)), pieces[0][1], pieces[1][1]))
        k = end + 1
    return _stability_passed_on(out, curves, offset)


def _stability_passed_on(runs: list[tuple], curves: list, offset: int, gap: int = 2) -> list[StableSegment]:
    """The segments of `runs` ((segment, curve at its first point, curve at its last point), in
    branch order), those that meet the next run at a branch point with at most `gap` unstable
    points between them made known at their own row only: stability passes there to the
    bifurcating branch, which is not continued, so that end bounds nothing."""
    def is_branch_point(c):
        return c is not None and 0 <= c - offset < len(curves) and curves[c - offset].type == "branch_point"

    passed = set()
    for k in range(len(runs) - 1):
        (one, _, last), (two, first, _) = runs[k], runs[k + 1]
        if two.points[0] - one.points[1] - 1 <= gap and (is_branch_point(last) or is_branch_point(first)):
            passed.update((k, k + 1))
    return [dataclasses.replace(seg, ends=(None, None)) if k in passed else seg
            for k, (seg, _, _) in enumerate(runs)]


def compute_borders(job, ds: xr.Dataset, model, log=print):
    """The border curves and stable segments of the job's modes, from its finished cells."""
    from ..cycles import ContinuationOptions, ShootingOptions, continue_orbit, shoot, special_point_curves
    from ..cycles.curves import CurveOptions, rolling_margin

    rows, cols = list(job.grid)  # (a, eps): rows are the second parameter of the curves
    first, second = cols, rows
    cfg = job.borders
    first_range = (float(ds[first].min()), float(ds[first].max()))
    second_range = (float(ds[second].min()), float(ds[second].max()))
    base = model.default_params().replace(**job.params)
    solver = job.mapping.solver
    # the job's fixed-step method at its step, as the certification: RK4 is about 5× faster than Dopri8 at 1e-9 here
    shooting = ShootingOptions(method=solver.method, dt=solver.dt, max_newton=8) if solver.fixed_step else \
        ShootingOptions(rtol=1e-9, atol=1e-9, max_newton=8)
    curve_options = CurveOptions(shooting=shooting, max_steps=cfg.curve_steps)
    labels = cfg.modes if cfg.modes != "auto" else _auto_modes(ds, cfg.min_cells)
    logscale = job.grid[cols].logspace is not None
    levels = ds[second].values
    curves, segments, starts, tried = [], [], [], 0
    regions, known = {}, None
    rows_tried = set()  # (row, label): a branch in ε at that row already met every cycle of the family there
    for i, j, s_, label, rolls in _candidates(ds, labels, cfg.start):
        if len(starts) >= cfg.max_branches or tried >= 2 * cfg.max_branches:
            break
        if known != (len(segments), len(curves)):  # recomputed only when a branch has added something
            regions = predicted_regions(segments, curves, first, second, ds[first].values, levels, logscale)
            known = (len(segments), len(curves))
        predicted = bool(regions[label][i, j]) if label in regions else False
        if predicted == rolls or (i, label) in rows_tried:
            continue  # the cell is explained by the branches so far: its mode predicted where it rolls, only there
        tried += 1
        rows_tried.add((i, label))
        params = base.replace(**{rows: float(ds[rows].values[i]), cols: float(ds[cols].values[j])}).validate()
        state = ds["attractor_state"].values[i, j, s_]
        period = float(ds["attractor_period"].values[i, j, s_])
        orbit = shoot(model, params, state, period, int(label.split(":")[0]), options=shooting)
        kind = "rolling" if rolls else "backforth_drifting"
        where = (f"{kind} {label} at {rows} = {params_value(params, rows):.4g}, "
                 f"{cols} = {params_value(params, cols):.4g}")
        if not orbit.converged:
            log(f"[{job.name}] borders: {where} did not converge: not continued")
            continue
        branch = continue_orbit(model, params, orbit, first, first_range, label=label,
                                options=ContinuationOptions(shooting=shooting, max_period=cfg.max_period,
                                                            max_steps=cfg.max_steps))
        at = params_value(params, second)
        margin = rolling_margin(model, params, branch, shooting)  # curve_options.shooting is `shooting`
        new = [seg for seg in _stable_segments(branch, [], 0, label, at, first_range, margin[0])]
        types = None
        here = float(ds[first].values[j])

        def known(seg, found=()):  # the segment through an unexplained rolling start is new by construction
            holds_start = rolls and seg.label == label and seg.interval[0] <= here <= seg.interval[1]
            return not holds_start and _duplicate(seg, segments, curves + list(found), first, second, levels,
                                                  logscale, first_range)

        if all(known(seg) for seg in new):
            if rolls:
                log(f"[{job.name}] borders: {where}: its branch's stable parts are known already")
                continue
            types = ("reversal",)  # a back-and-forth start: what it adds is where the cycle stops rolling
        found = special_point_curves(model, params, branch, second, second_range, first_range,
                                     options=curve_options, margin=margin, **({"types": types} if types else {}))
        found = [_reversal_labelled(c, ds, first, second, i) for c in found]
        new = [_label_from_map(seg, branch, ds, first, i, k)
               for k, seg in enumerate(_stable_segments(branch, found, len(curves), label, at, first_range,
                                                        margin[0]))]
        new = [seg for seg in new if not known(seg, found)]
        log(f"[{job.name}] borders: {where}: branch of {len(branch.points)} points ({branch.stop_reason}), "
            f"{len(found)} curves, {len(new)} new stable segments")
        segments += new
        curves += found
        starts.append({"label": label, rows: params_value(params, rows), cols: params_value(params, cols)})
    return curves, segments, starts


def _reversal_labelled(curve, ds: xr.Dataset, first: str, second: str, row: int):
    """A reversal curve with `stable_label` the p:q the certified map gives the rolling cycle
    next to its origin (one column into the rolling side, the period within 2 %); other
    curves unchanged."""
    if curve.type != "reversal" or not curve.bounds_stability or curve.origin.rolling_side is None:
        return curve
    axis = ds[first].values
    j = int(np.searchsorted(axis, curve.origin.value))
    j = min(j, axis.size - 1) if curve.origin.rolling_side > 0 else max(j - 1, 0)
    label = _map_label(ds, row, j, curve.origin.period)
    return curve if label is None else dataclasses.replace(curve, stable_label=label)


def _map_label(ds: xr.Dataset, row: int, col: int, period: float, tol: float = 0.02) -> str | None:
    """The p:q of the cell's certified stable rolling entry whose period is `period` (to `tol`
    relative), or None."""
    classes = _classes(ds)
    for s_, c in enumerate(ds["attractor_class"].values[row, col]):
        if c >= 0 and classes[c].kind is Kind.ROLLING \
                and ds["attractor_certified"].values[row, col, s_] == CODES[STABLE] \
                and abs(float(ds["attractor_period"].values[row, col, s_]) - period) <= tol * period:
            return classes[c].label
    return None


def reversing_side(curve, first_axis, second_axis, logscale: bool) -> np.ndarray:
    """(rows, cols) True for the cells on the side of a reversal curve where its cycle changes
    the sign of v_b: the side of the nearest piece of the polyline (pieces beyond the ends
    extended along them), compared with the side the orbit rolls on at the curve's origin."""
    first, second = curve.params
    x = _transform(np.asarray(curve.values[first], dtype=float), logscale)
    y = np.asarray(curve.values[second], dtype=float)
    fx, fy = _transform(np.asarray(first_axis, dtype=float), logscale), np.asarray(second_axis, dtype=float)
    sx, sy = max(np.ptp(fx), 1e-12), max(np.ptp(fy), 1e-12)  # the box's own scale on both axes
    P = np.stack([x / sx, y / sy], axis=1)
    P = P[np.all(np.isfinite(P), axis=1)]
    if len(P) < 2:
        return np.zeros((fy.size, fx.size), dtype=bool)
    start, d = P[:-1], np.diff(P, axis=0)
    length2 = np.maximum((d ** 2).sum(axis=1), 1e-300)

    def side(q):  # q (n, 2): the sign of the cross product with the nearest piece
        w = np.clip((((q[:, None, :] - start[None]) * d[None]).sum(-1)) / length2, 0.0, 1.0)
        near = start[None] + w[..., None] * d[None]
        k = np.argmin(((q[:, None, :] - near) ** 2).sum(-1), axis=1)
        rel = q - start[k]
        return np.sign(d[k, 0] * rel[:, 1] - d[k, 1] * rel[:, 0])

    o = np.array([[float(_transform(curve.origin.value, logscale)) / sx,
                   curve.origin_values[second] / sy]])
    rolling = side(o + np.array([[0.01 * curve.origin.rolling_side, 0.0]]))[0]
    X, Y = np.meshgrid(fx / sx, fy / sy)
    cells = side(np.stack([X.ravel(), Y.ravel()], axis=1)).reshape(fy.size, fx.size)
    return cells == -rolling


def _label_from_map(seg: StableSegment, branch, ds: xr.Dataset, first: str, row: int, k: int) -> StableSegment:
    """`seg` with the p:q label the certified map gives its cycle: at the segment's row, the
    stable rolling entry of a cell inside the segment whose period is the branch's there (to
    2 %), the branch's period interpolated linearly between its points at the cell's value
    (the branch's steps are coarser than the grid where the period changes fast). Cells are
    tried from the segment's middle outwards. One branch can hold several modes (on the barrel
    the 1:1 and 1:3 lie on one branch): the start's label is right only for the segment it
    started in. Without a match the segment keeps the start's label with a ``/k`` suffix (a
    family of its own)."""
    axis = ds[first].values
    lo, hi = seg.interval
    inside = np.nonzero((axis >= lo) & (axis <= hi))[0]
    # the segment's own points: another stable run of the branch can overlap it in ε
    run = branch.points[seg.points[0]:seg.points[1] + 1]
    if inside.size and run:
        values = np.array([p.value for p in run], dtype=float)
        periods = np.array([p.period for p in run], dtype=float)
        order = np.argsort(values, kind="stable")
        middle = len(inside) // 2
        for j in sorted(inside, key=lambda col: abs(int(col) - int(inside[middle]))):
            period = float(np.interp(axis[j], values[order], periods[order]))
            label = _map_label(ds, row, int(j), period)
            if label is not None:
                return dataclasses.replace(seg, label=label)
    return dataclasses.replace(seg, label=f"{seg.label}/{k}")


def _auto_modes(ds: xr.Dataset, min_cells: int) -> list[str]:
    """The 1:M rolling modes certified stable in at least `min_cells` cells."""
    stable = ds["attractor_certified"].values == CODES[STABLE]
    cls = ds["attractor_class"].values
    out = []
    for k, c in enumerate(_classes(ds)):
        if c.kind is not Kind.ROLLING or c.p != 1 or c.rank != 1 or c.direction:
            continue
        if int(((cls == k) & stable).any(axis=-1).sum()) >= min_cells:
            out.append(c.label)
    return sorted(set(out), key=lambda lab: int(lab.split(":")[1]))


def params_value(params, name: str) -> float:
    return float(getattr(params, name))


def borders_dataset(job, ds: xr.Dataset, model, log=print) -> xr.Dataset:
    """The border variables of a finished phase diagram (see the module docstring)."""
    from ..cycles.curves import CURVE_TYPES  # the curves are computed by then: jax is imported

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
