"""The border curves of a certified map, traced by continuation: a map and options in, curves out.

`trace_borders(model, base_params, certified_map, options)` reads nothing
but its arguments (no store, no job). For each rolling mode (a p:q label) of
`options.modes`, or every 1:M rolling mode the map holds (``modes="auto"``):

1. **start**: a certified stable entry of a cell that the branches so far do
   not explain (`CertifiedMap.candidates`: largest basin first, or nearest
   `options.start`): a rolling entry where the prediction so far does not hold
   its mode, or a winding back-and-forth drifting entry (the same family where
   v_b changes sign) where it does; its refined state and period shot to a
   periodic orbit (`cycles.shoot`);
2. **branch**: continued in the map's column parameter (ε) over the map's
   range (`cycles.continue_orbit`), special points located;
3. **curves**: every special point of the branch that can end one of its
   stable runs (`predict.may_end_a_run`), and every reversal that bounds a
   stable rolling part, continued in the row parameter (a) over the map's
   range (`cycles.special_point_curves`): fold, period-doubling, torus,
   period-blowup and reversal curves (a branch whose stable parts are known
   already from a back-and-forth start: its reversal curves only); a curve
   through any other point bounds no region;
4. **segments**: the branch's runs of stable rolling points with the curves at
   their ends (`predict.stable_segments`), each labelled with the p:q the map
   gives its cycle (`label_from_map`); a segment whose interval a known region
   of its label already covers (`predict.is_duplicate`) is dropped, except the
   one through the start cell. A row already continued for a label is not
   tried again; at most `options.max_branches` branches are continued, out of
   at most twice as many starts tried.

`predict.predict_n_r(result.segments, result.curves, ...)` turns the result
into n_r over the grid.
"""

from __future__ import annotations

import dataclasses
import numbers
import re
from collections.abc import Mapping

import numpy as np

from ...cycles import ContinuationOptions, ShootingOptions, continue_orbit, shoot, special_point_curves
from ...cycles.curves import CurveOptions, bounds_stability, rolling_margin
from ...errors import ParameterError, check_value
from .certified_map import CertifiedMap
from .predict import StableSegment, is_duplicate, may_end_a_run, predicted_regions, stable_runs, stable_segments

#: a mode's p:q label, as the job schema allows it
LABEL = re.compile(r"^[1-9][0-9]*:[1-9][0-9]*$")
#: the shooting of a job whose solver is adaptive: Dopri8 at 1e-9, 8 Newton iterations
ADAPTIVE_SHOOTING = ShootingOptions(rtol=1e-9, atol=1e-9, max_newton=8)


@dataclasses.dataclass(frozen=True)
class BordersOptions:
    """What `trace_borders` continues and how far. `modes`: ``"auto"`` (the 1:M rolling modes
    certified stable in at least `min_cells` cells) or p:q labels; `start`: parameter name →
    value, try the start cells nearest it first (None: largest basin first); `max_branches`:
    branches continued at most (out of at most twice as many starts tried); `max_steps`,
    `curve_steps`: points per direction of a branch and of a border curve at most;
    `max_period`: branches stop at this period (s); `shooting`: the flow map and Newton solve of
    every orbit (`cycles.ShootingOptions`)."""

    modes: tuple[str, ...] | str = "auto"
    min_cells: int = 3
    start: Mapping[str, float] | None = None
    max_branches: int = 4
    max_steps: int = 300
    curve_steps: int = 60
    max_period: float = 20.0
    shooting: ShootingOptions = ADAPTIVE_SHOOTING

    def __post_init__(self):
        put = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731  (a frozen record)
        put("modes", _modes(self.modes))
        for name in ("min_cells", "max_branches", "max_steps", "curve_steps"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
                raise ParameterError(name, value, "an integer >= 1")
            put(name, int(value))
        if isinstance(self.max_period, bool):
            raise ParameterError("max_period", self.max_period, "one real number, finite and > 0")
        check_value("max_period", self.max_period, ">0", scalar=True)
        put("max_period", float(self.max_period))
        if self.start is not None:
            if not isinstance(self.start, Mapping) or not all(isinstance(k, str) for k in self.start):
                raise ParameterError("start", self.start, "None or a mapping of parameter names to numbers")
            for name, value in self.start.items():
                if isinstance(value, bool):
                    raise ParameterError(f"start[{name!r}]", value, "one real number, finite")
                check_value(f"start[{name!r}]", value, "any", scalar=True)
            put("start", {name: float(value) for name, value in self.start.items()})
        if not isinstance(self.shooting, ShootingOptions):
            raise ParameterError("shooting", self.shooting, "a cycles.ShootingOptions")


def _modes(modes) -> tuple[str, ...] | str:
    allowed = "'auto' or a list of p:q labels such as ['1:1', '1:3']"
    if isinstance(modes, str):
        if modes != "auto":
            raise ParameterError("modes", modes, allowed)
        return modes
    try:
        labels = tuple(modes)
    except TypeError:
        raise ParameterError("modes", modes, allowed) from None
    bad = [m for m in labels if not (isinstance(m, str) and LABEL.match(m))]
    if bad:
        raise ParameterError("modes", modes, f"{allowed} ({bad[0]!r} is not one)")
    return labels


@dataclasses.dataclass(frozen=True)
class BordersResult:
    """What `trace_borders` found: the border `curves` (`cycles.SpecialCurve`, in the order the
    segments' `ends` index them), the stable `segments` (`predict.StableSegment`), and the
    `starts` of the branches continued (label and the start cell's two parameter values)."""

    curves: list
    segments: list[StableSegment]
    starts: list[dict]


def trace_borders(model, base_params, certified_map: CertifiedMap, options: BordersOptions = BordersOptions(),
                  log=print) -> BordersResult:
    """The border curves and stable segments of `options.modes` over `certified_map`
    (module docstring); `base_params` are the model's parameters but the map's two, `log` gets
    one line per start tried."""
    cmap = certified_map
    rows, cols = cmap.rows, cmap.cols  # rows are the second parameter of the curves
    first, second = cols, rows
    first_axis, levels = cmap.col_values, cmap.row_values
    first_range = (float(first_axis.min()), float(first_axis.max()))
    second_range = (float(levels.min()), float(levels.max()))
    shooting = options.shooting
    curve_options = CurveOptions(shooting=shooting, max_steps=options.curve_steps)
    labels = options.modes if options.modes != "auto" else cmap.auto_modes(options.min_cells)
    logscale = cmap.logspace[1]
    curves, segments, starts, tried = [], [], [], 0
    regions, regions_of = {}, None
    rows_tried = set()  # (row, label): a branch in ε at that row already met every cycle of the family there
    for i, j, s_, label, rolls in cmap.candidates(labels, options.start):
        if len(starts) >= options.max_branches or tried >= 2 * options.max_branches:
            break
        if regions_of != (len(segments), len(curves)):  # recomputed only when a branch has added something
            regions = predicted_regions(segments, curves, first, second, first_axis, levels, logscale)
            regions_of = (len(segments), len(curves))
        predicted = bool(regions[label][i, j]) if label in regions else False
        if predicted == rolls or (i, label) in rows_tried:
            continue  # the cell is explained by the branches so far: its mode predicted where it rolls, only there
        tried += 1
        rows_tried.add((i, label))
        params = base_params.replace(**{rows: float(levels[i]), cols: float(first_axis[j])}).validate()
        orbit = shoot(model, params, cmap.state[i, j, s_], float(cmap.period[i, j, s_]), int(label.split(":")[0]),
                      options=shooting)
        kind = "rolling" if rolls else "backforth_drifting"
        where = f"{kind} {label} at {rows} = {_value(params, rows):.4g}, {cols} = {_value(params, cols):.4g}"
        if not orbit.converged:
            log(f"borders: {where} did not converge: not continued")
            continue
        branch = continue_orbit(model, params, orbit, first, first_range, label=label,
                                options=ContinuationOptions(shooting=shooting, max_period=options.max_period,
                                                            max_steps=options.max_steps))
        at = _value(params, second)
        margin = rolling_margin(model, params, branch, shooting)  # curve_options.shooting is `shooting`
        new = stable_segments(branch, [], 0, label, at, first_range, margin[0])
        types = None
        here = float(first_axis[j])

        def is_known(seg, found=()):  # the segment through an unexplained rolling start is new by construction
            holds_start = rolls and seg.label == label and seg.interval[0] <= here <= seg.interval[1]
            return not holds_start and is_duplicate(seg, segments, curves + list(found), first, second, levels,
                                                    logscale, first_range)

        if all(is_known(seg) for seg in new):
            if rolls:
                log(f"borders: {where}: its branch's stable parts are known already")
                continue
            types = ("reversal",)  # a back-and-forth start: what it adds is where the cycle stops rolling
        runs = stable_runs(branch, margin[0])

        def bounds_a_segment(point):  # a curve through any other point bounds nothing the prediction uses
            return (point.type == "reversal" and bounds_stability(point)) or may_end_a_run(point, branch, runs)

        found = special_point_curves(model, params, branch, second, second_range, first_range,
                                     options=curve_options, margin=margin, keep=bounds_a_segment,
                                     **({"types": types} if types else {}))
        found = [reversal_labelled(c, cmap, i) for c in found]
        new = [label_from_map(seg, branch, cmap, i, k)
               for k, seg in enumerate(stable_segments(branch, found, len(curves), label, at, first_range,
                                                       margin[0]))]
        new = [seg for seg in new if not is_known(seg, found)]
        log(f"borders: {where}: branch of {len(branch.points)} points ({branch.stop_reason}), "
            f"{len(found)} curves, {len(new)} new stable segments")
        segments += new
        curves += found
        starts.append({"label": label, rows: _value(params, rows), cols: _value(params, cols)})
    return BordersResult(curves, segments, starts)


def _value(params, name: str) -> float:
    return float(getattr(params, name))


def reversal_labelled(curve, certified_map: CertifiedMap, row: int):
    """A reversal curve with `stable_label` the p:q the certified map gives the rolling cycle
    next to its origin in map row `row` (one column into the rolling side, the period within
    2 %); other curves unchanged."""
    if curve.type != "reversal" or not curve.bounds_stability or curve.origin.rolling_side is None:
        return curve
    axis = certified_map.col_values
    j = int(np.searchsorted(axis, curve.origin.value))
    j = min(j, axis.size - 1) if curve.origin.rolling_side > 0 else max(j - 1, 0)
    label = certified_map.label_at(row, j, curve.origin.period)
    return curve if label is None else dataclasses.replace(curve, stable_label=label)


def label_from_map(seg: StableSegment, branch, certified_map: CertifiedMap, row: int, k: int) -> StableSegment:
    """`seg` with the p:q label the certified map gives its cycle: in map row `row`, the stable
    rolling entry of a cell inside the segment whose period is the branch's there (to 2 %), the
    branch's period interpolated linearly between its points at the cell's value (the branch's
    steps are coarser than the grid where the period changes fast). Cells are tried from the
    segment's middle outwards. One branch can hold several modes (on the barrel the 1:1 and 1:3
    lie on one branch): the start's label is right only for the segment it started in. Without
    a match the segment keeps the start's label with a ``/k`` suffix (a family of its own).
    `branch` needs ``points``, each with ``value`` and ``period``."""
    axis = certified_map.col_values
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
            label = certified_map.label_at(row, int(j), period)
            if label is not None:
                return dataclasses.replace(seg, label=label)
    return dataclasses.replace(seg, label=f"{seg.label}/{k}")
