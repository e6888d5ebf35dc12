"""Basin stability along one parameter: the catalogue at each value, its
attractors followed from value to value as tracks.

At each value λ_i of `values` (in the order given) the certified catalogue
(`catalogue.catalogue`) runs on `n_ic` starts drawn with the same `seed` at
every value (common random numbers: the difference between neighbouring
values is less noisy than the fractions themselves), **seeded** with the
states of the attractors found at λ_{i−1} and, for the stable cycles among
them, with their orbits shot by Newton at λ_i from there (`_seed_states`), so
that an attractor whose basin the sample misses stays in the catalogue while
it exists (its basin fraction then reads 0: seeds are not counted,
docs/attractors.md section 1).

**Matching.** Each entry of λ_i is matched to a live track of λ_{i−1}: the
same family — kind, p:q and direction, as `sweeps.classes.AttractorClass`
names it with mirror images kept apart — and then the nearest in features
(⟨v_b⟩, period, amplitude) by

    d(f, g) = max_k |f_k − g_k| / max(floor_k, |f_k|, |g_k|),   floors (1, 1e-9, 1)

(the scale `group._feature_clusters` compares features with), provided
d ≤ `feature_tol`; where d ties (two rests of one family have no features
to tell them apart), the nearer state on the cylinder (angles mod 2π) wins.
Pairs are taken by increasing (d, state distance), each track and entry at
most once. An entry left over opens a new track; a track left over **ends**
(its attractor vanished, or left the family): a later entry of that family
opens a new track, ranked ``#2``, ``#3``, … in its name.

`ClassRegistry` (sweeps/classes.py) is not reused for the matching itself:
it compares with each class's first representative to 2 %, right where the
parameters are the same (a basin map) or where identity is by family alone
(a phase diagram), while a track's features move with λ (the one-rod 1:1
goes from ⟨v_b⟩ = 3.3 to 5.8 m/s between ε = 0.25 and 0.9), so here they
are compared with the track's previous value and the tolerance is per step.

Every entry is tracked, `unresolved` and `diverged` included (one bin each),
so that at every value the tracks' basin fractions add up to 1.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from .._display import text_table, value_text
from ..errors import ParameterError, check_value
from ..models import AbstractModel
from ..sweeps.classes import AttractorClass
from .catalogue import Attractor, Catalogue, catalogue
from .kinds import Kind
from .mapping import MappingOptions

#: features' floors of the relative distance (mean velocity, period, amplitude), as group.py scales them
FEATURE_FLOORS = (1.0, 1e-9, 1.0)
#: the largest relative change of features between neighbouring values that still continues a track
FEATURE_TOL = 0.25


@dataclasses.dataclass
class TrackPoint:
    """A track's entry at one parameter value."""

    value: float
    basin_fraction: float
    basin_fraction_se: float
    count: int
    mean_velocity: float | None
    period: float | None
    amplitude: float | None
    max_multiplier: float | None
    certified: str | None
    seed_only: bool  # reached from the previous value's states only: its basin missed the sample
    state: list[float]  # a state on the attractor (angles in [0, 2π)); empty for unresolved and diverged


@dataclasses.dataclass
class Track:
    """One attractor followed along the parameter: its family (kind, p:q, direction),
    its name (``rolling 1:1 +``; ``#k`` for the k-th track of a family) and a point
    per value from where it appeared to where it ended, consecutive."""

    name: str
    kind: str
    label: str | None
    direction: int
    points: list[TrackPoint]

    @property
    def values(self) -> list[float]:
        return [pt.value for pt in self.points]

    def at(self, value: float) -> TrackPoint | None:
        return next((pt for pt in self.points if pt.value == value), None)

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclasses.dataclass
class BasinStability:
    """The tracks of a sweep of `name` over `values` at `params` (the other fields)."""

    model: str
    params: dict
    name: str
    values: list[float]
    n_ic: int
    seed: int
    tracks: list[Track]
    stats: dict
    catalogues: list[Catalogue] = dataclasses.field(default_factory=list, repr=False)

    def _columns(self) -> list[str]:
        return [self.name] + [t.name for t in self.tracks]

    def _rows(self) -> list[list]:
        rows = []
        for v in self.values:
            cells = []
            for t in self.tracks:
                pt = t.at(v)
                cells.append("" if pt is None else f"{pt.basin_fraction:.3f} ± {pt.basin_fraction_se:.3f}"
                             + ("*" if pt.seed_only else ""))
            rows.append([v] + cells)
        return rows

    def table(self) -> str:
        """One row per value, one column per track: basin fraction ± its standard error
        (* where the attractor was reached from the previous value's states only)."""
        return text_table(self._columns(), self._rows())

    def __repr__(self) -> str:
        where = ", ".join(f"{k} = {value_text(v)}" for k, v in self.params.items() if k in ("a", "eps")
                          and k != self.name)
        return (f"BasinStability({self.model}{' at ' + where if where else ''}, {self.name} over "
                f"{len(self.values)} values, {len(self.tracks)} tracks)\n" + self.table())

    def as_dict(self) -> dict:
        return {"model": self.model, "params": self.params, "param": self.name, "values": self.values,
                "n_ic": self.n_ic, "seed": self.seed, "tracks": [t.as_dict() for t in self.tracks],
                "stats": self.stats}


def _features(att: Attractor) -> list:
    return [att.mean_velocity, att.period, att.amplitude]


def feature_distance(f, g) -> float:
    """d(f, g) of the module docstring; a feature None on one side only: infinite."""
    d = 0.0
    for x, y, floor in zip(f, g, FEATURE_FLOORS):
        if x is None or y is None:
            if (x is None) != (y is None):
                return math.inf
            continue
        d = max(d, abs(x - y) / max(floor, abs(x), abs(y)))
    return d


def _family(att: Attractor) -> AttractorClass:
    return AttractorClass.family_of(att, fold_mirror=False)  # the sweeps' one naming of a family


def _point(value: float, att: Attractor) -> TrackPoint:
    return TrackPoint(value, att.basin_fraction, att.basin_fraction_se, att.count, att.mean_velocity, att.period,
                      att.amplitude, att.max_multiplier, att.certified, att.count == 0, list(att.state))


def state_distance(model: AbstractModel, x, y) -> float:
    """The Euclidean distance of two states, each angle's difference taken mod 2π into
    (−π, π]; infinite where a state is missing."""
    if not len(x) or not len(y):
        return math.inf
    diff = np.asarray(x, dtype=float) - np.asarray(y, dtype=float)
    for i in model.angle_indices:
        diff[i] = (diff[i] + math.pi) % (2 * math.pi) - math.pi
    return float(np.linalg.norm(diff))


def match(model: AbstractModel, previous: list[tuple[AttractorClass, list, list]], current: list[Attractor],
          feature_tol: float = FEATURE_TOL) -> list[int | None]:
    """For each entry of `current`, the index into `previous` ((family, features, state)
    of the live tracks) of the track it continues, or None: the rule of the module docstring."""
    pairs = []
    for i, att in enumerate(current):
        fam, feats = _family(att), _features(att)
        for k, (track_family, track_features, track_state) in enumerate(previous):
            if track_family == fam:
                d = feature_distance(feats, track_features)
                if d <= feature_tol:
                    pairs.append((d, state_distance(model, att.state, track_state), i, k))
    out: list[int | None] = [None] * len(current)
    taken = set()
    for _, _, i, k in sorted(pairs):
        if out[i] is None and k not in taken:
            out[i] = k
            taken.add(k)
    return out


def _seed_states(model: AbstractModel, cat: Catalogue, next_params) -> np.ndarray | None:
    """The states to start the next value from: every attractor's, except those Newton
    found unstable (a saddle's state leads nowhere in particular), and for every stable
    cycle also its orbit shot at the next value (`cycles.shooting.shoot_batch`) from its
    state and period here. Near a fold the basin grows thin and the old state may miss it
    (the one-rod 1:1 at ε = 0.9 goes to the 0:1 mode at 0.95), while the shot orbit lies
    on the attractor itself, as long as Newton converges to it."""
    from ..cycles.shooting import shoot_batch

    states = [a.state for a in cat.attractors if a.kind.is_attractor and a.state and a.certified != "unstable"]
    cycles = [a for a in cat.attractors if a.kind.is_periodic and a.certified == "stable" and a.period and a.state]
    if next_params is not None and cycles:
        windings = [(a.p or 0) * (a.direction or 1) for a in cycles]
        shot = shoot_batch(model, next_params, [a.state for a in cycles], [a.period for a in cycles], windings)
        states += [list(o.state) for o in shot if o.converged and np.all(np.isfinite(o.state))]
    return np.asarray(states, dtype=float) if states else None


def _checked(params, name: str, values, n_ic: int, feature_tol: float) -> list[float]:
    if name not in params.field_names():
        raise ParameterError("name", name, f"a parameter of the model: one of {', '.join(params.field_names())}")
    vals = np.asarray(values, dtype=float) if np.ndim(values) else np.asarray([values], dtype=float)
    if vals.ndim != 1 or vals.size < 1:
        raise ParameterError("values", values, "a 1-D sequence of at least one number")
    check_value("values", vals, "any")
    if len(np.unique(vals)) != len(vals):
        raise ParameterError("values", list(vals), "distinct numbers")
    if not isinstance(n_ic, (int, np.integer)) or n_ic < 1:
        raise ParameterError("n_ic", n_ic, "an integer >= 1")
    check_value("feature_tol", feature_tol, ">0", scalar=True)
    return [float(v) for v in vals]


def basin_stability(model: AbstractModel, params, name: str, values, *, n_ic: int = 128, seed: int = 0,
                    box=None, options: MappingOptions = MappingOptions(), certify=True,
                    feature_tol: float = FEATURE_TOL, progress=None) -> BasinStability:
    """The attractors of `model` at `params` with field `name` set to each of `values`
    in turn, seeded and matched into tracks (module docstring).

    `box`, `options` and `certify` go to every `catalogue` call (`box` default: the
    model's default box at each value). `progress(done, total)`, if given, is called
    after each value."""
    params = params.validate()
    vals = _checked(params, name, values, n_ic, feature_tol)
    tracks: list[Track] = []
    live: list[tuple[int, AttractorClass, list]] = []  # (index into tracks, family, state) at the previous value
    family_count: dict[AttractorClass, int] = {}
    cats: list[Catalogue] = []
    seeds = None
    walls = []
    points = [params.replace(**{name: v}).validate() for v in vals]
    start = time.perf_counter()
    for step, (v, p) in enumerate(zip(vals, points)):
        cat = catalogue(model, p, n_ic=n_ic, seed=seed, box=box, seeds=seeds, options=options, certify=certify)
        cats.append(cat)
        walls.append(cat.stats["wall_s"])
        # an orbit Newton found unstable that only a seed reached is no attractor: the seed
        # (an orbit shot at this value) sat on the saddle cycle, and the search read it as settled
        entries = [a for a in cat.attractors if not (a.count == 0 and a.certified == "unstable")]
        previous = [(fam, _features_of_point(tracks[k].points[-1]), state) for k, fam, state in live]
        continued = match(model, previous, entries, feature_tol)
        now = []
        for att, k in zip(entries, continued):
            if k is not None:
                tracks[live[k][0]].points.append(_point(v, att))
                now.append((live[k][0], live[k][1], att.state))
                continue
            fam = _family(att)
            rank = family_count[fam] = family_count.get(fam, 0) + 1
            tracks.append(Track(fam.ranked(rank).name, str(att.kind), fam.label, int(att.direction),
                                [_point(v, att)]))
            now.append((len(tracks) - 1, fam, att.state))
        live = now
        if step + 1 < len(vals):
            seeds = _seed_states(model, cat, points[step + 1])
        if progress is not None:
            progress(step + 1, len(vals))
    stats = {"wall_s": round(time.perf_counter() - start, 3), "catalogue_wall_s": walls,
             "n_seeds": [c.stats.get("n_seeds", 0) for c in cats]}
    fixed = {k: v for k, v in params.as_dict().items() if k != name}
    return BasinStability(model.name, fixed, name, vals, n_ic, seed, tracks, stats, cats)


def _features_of_point(pt: TrackPoint) -> list:
    return [pt.mean_velocity, pt.period, pt.amplitude]


@dataclasses.dataclass
class Fold:
    """A fold (saddle-node of cycles) of the branch continued from a track, where
    stability changes: the end of a stable part of the branch."""

    track: str  # the track whose orbit the branch was continued from
    value: float
    tolerance: float
    mean_velocity: float | None
    period: float

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def _on_branch(branch, value: float, period: float, rel: float = 0.02) -> bool:
    """Whether (value, period) lies on `branch`: between two consecutive points, the period
    interpolated linearly in the parameter within `rel` (the points are close in arclength)."""
    for a, b in zip(branch.points, branch.points[1:]):
        lo, hi = sorted((a.value, b.value))
        if lo <= value <= hi:
            t = 0.0 if hi == lo else (value - a.value) / (b.value - a.value)
            if abs(a.period + t * (b.period - a.period) - period) <= rel * period:
                return True
    return False


def track_folds(model: AbstractModel, params, result: BasinStability, *, continuation=None) -> list[Fold]:
    """The folds bounding stable parts of the branches through the tracks' periodic
    orbits, within the swept range: each periodic track (direction 0 or +1: a mirror
    twin's branch is the mirror image) is shot from its first certified stable point
    and continued both ways (`cycles.continue_orbit`), unless that point lies on a
    branch continued already. `continuation`: `cycles.ContinuationOptions`."""
    from ..cycles import ContinuationOptions, continue_orbit
    from ..cycles.shooting import shoot

    options = continuation or ContinuationOptions()
    bounds = (min(result.values), max(result.values))
    branches, folds = [], []
    for track in result.tracks:
        if track.direction < 0 or not Kind(track.kind).is_periodic:
            continue
        pt = next((pt for pt in track.points if pt.certified == "stable" and pt.period), None)
        if pt is None or any(_on_branch(b, pt.value, pt.period) for b in branches):
            continue
        p = params.replace(**{result.name: pt.value}).validate()
        winding = int(track.label.split(":")[0]) * (track.direction or 1) if track.label else 0
        orbit = shoot(model, p, pt.state, pt.period, winding)
        if not orbit.converged:
            continue
        orbit = dataclasses.replace(orbit, label=track.label)
        branch = continue_orbit(model, p, orbit, result.name, bounds, options=options, label=track.label)
        branches.append(branch)
        for sp in branch.special_points:
            if sp.type == "fold" and sp.stable_before != sp.stable_after \
                    and not any(abs(f.value - sp.value) <= 1e-6 * max(1.0, abs(sp.value)) for f in folds):
                folds.append(Fold(track.name, float(sp.value), float(sp.tolerance), sp.mean_velocity,
                                  float(sp.period)))
    return sorted(folds, key=lambda f: f.value)
