"""The n_r a set of border curves predicts over a grid: numpy only, no JAX, no dataset.

Each maximal run of stable points of a branch (a *stable segment*) is an
interval [ε_lo, ε_hi] of the first parameter at the branch's row a_0 (the
second parameter), bounded by the special points at its ends (or a range
bound, or a branch end). Row by row away from a_0, each end is followed along
the curve continued from its special point, taking the curve's crossing of
the row nearest the previous row's value (in log ε for a log-spaced axis);
the region ends at the first row the curve does not reach, or where the
interval closes (a cusp). An end whose point could not be continued (a branch
point) is held at its ε. A reversal curve then takes out of its mode's region
every cell on the side where the cycle changes the sign of v_b. The predicted
n_r of a cell is the number of mode labels with a region holding it (the
segments of one label, found from different start cells, are one family:
their regions are joined, not added); a segment with no curve at either end is
known at its own row only.

The rule knows only the curves of a segment's own ends: where a region's
border changes from one curve to another away from a_0 (a fold curve meeting
a torus curve at a codimension-2 point), or a curve stops inside the box,
cells beyond are mispredicted (docs/jobs.md lists the disagreeing cells).

**What a curve must have.** The functions here read these attributes only, so
a `cycles.SpecialCurve` or any record with them (a ``types.SimpleNamespace``
built in a notebook or a test) will do:

- ``type``: ``"fold"``, ``"period_doubling"``, ``"torus"``, ``"branch_point"``,
  ``"period_blowup"`` or ``"reversal"``;
- ``values``: parameter name → 1-D array, the curve's points in both parameters;
- ``params``: (first, second), the names of ``values``' two parameters (reversal curves);
- ``origin``: the special point the curve was continued from, with ``value``
  (its first-parameter value), ``X`` (its extended vector (u, λ), or None) and
  ``rolling_side`` (±1, the direction of the first parameter in which a
  reversal's orbit rolls, or None);
- ``bounds_stability``: whether the curve bounds a region of stability of its branch;
- ``stable_label``: the p:q of the mode a reversal curve bounds (or None);
- ``origin_values``: parameter name → value of the origin (reversal curves).

A curve that is only followed (`segment_intervals`) needs ``type`` and
``values`` alone. A *branch* (`stable_segments`) needs ``points``, each with
``stable``, ``value`` and ``X``.
"""

from __future__ import annotations

import dataclasses

import numpy as np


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


def is_duplicate(seg: StableSegment, segments: list, curves: list, first: str, second: str, levels, logscale,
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


def _end_score(X, kind: str, edge, beyond) -> float | None:
    """How near a special point (its vector X, its type `kind`) lies to the end of a stable run
    between branch points `edge` (stable) and `beyond` (unstable; None at a branch end, where
    only a period-blowup point at the edge itself counts); None where it is not between them."""
    if X is None:
        return None
    if beyond is None:
        score = np.linalg.norm(X - edge.X) if kind == "period_blowup" else np.inf
        return score if score < 1e-9 else None
    score = np.linalg.norm(X - edge.X) + np.linalg.norm(X - beyond.X)
    return score if score <= 1.5 * np.linalg.norm(beyond.X - edge.X) + 1e-9 else None


def _end_curve(curves: list, offset: int, edge, beyond) -> int | None:
    """The curve continued from the special point between branch points `edge` (stable) and
    `beyond` (unstable; None at a branch end, where a period-blowup curve may start)."""
    best, best_score = None, np.inf
    for c, curve in enumerate(curves):
        score = _end_score(getattr(curve.origin, "X", None), curve.type, edge, beyond)
        if score is not None and score < best_score:
            best, best_score = offset + c, score
    return best


def stable_runs(branch, margin=None) -> list[tuple[int, int]]:
    """The maximal runs of stable points of `branch` that roll (rolling margin > 0, where
    `margin` is given: `cycles.curves.rolling_margin`), as (first, last) point indices."""
    points = branch.points
    stable = [bool(p.stable) and (margin is None or not np.isfinite(margin[k]) or margin[k] > 0)
              for k, p in enumerate(points)]
    runs, k = [], 0
    while k < len(points):
        if not stable[k]:
            k += 1
            continue
        end = k
        while end + 1 < len(points) and stable[end + 1]:
            end += 1
        runs.append((k, end))
        k = end + 1
    return runs


def _run_ends(points, run) -> tuple[tuple, tuple]:
    """The (edge, beyond) branch points at the first and the last end of `run` (first, last
    index): edge the run's stable point, beyond its unstable neighbour (None at a branch end)."""
    k, end = run
    return tuple((points[edge], points[beyond] if 0 <= beyond < len(points) else None)
                 for edge, beyond in ((k, k - 1), (end, end + 1)))


def may_end_a_run(point, branch, runs) -> bool:
    """Whether the special point `point` (with ``X`` and ``type``) is one that `stable_segments`
    could take as an end of one of `runs` (`stable_runs`): the curves of the others bound no
    stable segment of the branch, so a border needs no curve through them."""
    X = getattr(point, "X", None)
    return any(_end_score(X, point.type, edge, beyond) is not None
               for run in runs for edge, beyond in _run_ends(branch.points, run))


def stable_segments(branch, curves: list, offset: int, label: str, at: float, bounds,
                    margin=None) -> list[StableSegment]:
    """The maximal runs of stable points of `branch` that roll (`stable_runs`), each with the
    curves through its two ends: `curves` are the branch's curves, numbered from `offset` in the
    list they join."""
    out = []
    for run in stable_runs(branch, margin):
        pieces = []
        for edge, beyond in _run_ends(branch.points, run):
            curve = _end_curve(curves, offset, edge, beyond)
            value = curves[curve - offset].origin.value if curve is not None else edge.value
            pieces.append((float(value), curve))
        (lo, c_lo), (hi, c_hi) = sorted(pieces, key=lambda piece: piece[0])
        if hi > lo:
            out.append((StableSegment(label, at, (lo, hi), (c_lo, c_hi), run), pieces[0][1], pieces[1][1]))
    return stability_passed_on(out, curves, offset)


def stability_passed_on(runs: list[tuple], curves: list, offset: int, gap: int = 2) -> list[StableSegment]:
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
