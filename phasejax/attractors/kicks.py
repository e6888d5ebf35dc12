"""Minimal kicks between attractors: how large a sudden change of state knocks a
trajectory off its attractor, and which attractor it then goes to.

A **kick** is an instantaneous change Δ of some state coordinates C (the
others untouched) applied to a state y of the attractor A: the trajectory
restarts from y + Δ. Its size is measured in the norm of the model's sampling
box (`AbstractModel.sampling_box`, the box the catalogue samples from), each
coordinate divided by the box's width w_i along it,

    ‖Δ‖ = √( Σ_{i ∈ C} (Δ_i / w_i)² ),

so that a kick of size 1 along one coordinate spans the whole box along it
(on the barrel w_φ' = ω = 14.1 rad/s, w_x = R = 1 m at the paper's values).

- The **minimal fatal shock** of A is the smallest ‖Δ‖ over the kicks applied
  at any state of A (any phase of its orbit; a fixpoint has one) after which
  the trajectory settles on another attractor than A, or leaves the model's
  domain (`diverged`). A trajectory still unsettled at the search's budget
  (`unresolved`) is not counted as having left.
- The **kick matrix** row of A: for each other entry B of the catalogue, the
  smallest ‖Δ‖ after which the trajectory settles on B.

**Method.** Kicks Δ = r u ⊙ w along `n_dir` unit directions u of the scaled
space of C (C of one coordinate: u = ±1; two: u at angles 2πk/n_dir; more: the
2|C| signed axes first, then Gaussian directions of seed 0), at `n_phase`
states of A evenly spaced in time over one period of its catalogue orbit
(integrated from the catalogue's state by the search's own engine), with radii
r = max_size · 2^−j, j = 0 … n_radii − 1, all go through one call of the
attractor search (`map_initial_conditions`). For each target every pair
(direction, phase) first reaching it at the smallest radius r is bisected in
r between r/2 and r (one search call per bisection step, all targets and all
attractors of the request together; after each step a pair whose lower end is
no longer below the best upper end is dropped, as it cannot end below it),
`bisections` times: the reported size is
the upper end of the last bracket, a kick verified to reach the target, within
r · 2^−(bisections+1) of a kick along the same ray that did not. It is the
smallest kick *found*: an upper bound of the true minimum over all directions
and phases, exact along the reported ray within that tolerance where the
ray's first crossing into the target's basin lies in the bisected bracket.

**Where a kicked trajectory goes** is decided by the catalogue's own rule
(`group.group_records`): the catalogue's entries' states are integrated in the
same call, first, so each leads the group of outcomes that are the same
attractor as it (same kind, p:q and direction, features within
`feature_tol`, state on its orbit modulo the same-motion maps within
`orbit_tol`). An outcome in no entry's group is an attractor the catalogue
did not list and is named by its kind, p:q and direction; outcomes that are
no attractor (`diverged`, `unresolved`) are the catalogue's entry of that
kind, as the catalogue bins them.
"""

from __future__ import annotations

import dataclasses
import time

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ..errors import ParameterError, check_value
from ..flow import flow_map
from ..models import AbstractModel
from .catalogue import Attractor, Catalogue, catalogue
from .certify import wrapped_state
from .group import group_records
from .kinds import Kind
from .mapping import MappingOptions, map_initial_conditions, orbit_sampler
from .sampling import default_box

FATAL = "fatal"


@dataclasses.dataclass(frozen=True)
class KickOptions:
    """What kicks are tried (module docstring): `coords`, the state coordinates kicked
    (None: every one); `n_dir` directions, `n_phase` states along the orbit, `n_radii`
    radii halving from `max_size` (in the box-scaled norm); `bisections`, the bisection
    steps."""

    coords: tuple[str, ...] | None = None  # a string is read as comma-separated names
    n_dir: int = 16
    n_phase: int = 16
    n_radii: int = 8
    max_size: float = 1.0
    bisections: int = 8

    def __post_init__(self):
        for name in ("n_dir", "n_phase", "n_radii"):
            value = getattr(self, name)
            if not (isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= 1):
                raise ParameterError(name, value, "an integer >= 1")
        if not (isinstance(self.bisections, (int, np.integer)) and self.bisections >= 0):
            raise ParameterError("bisections", self.bisections, "an integer >= 0")
        check_value("max_size", self.max_size, scalar=True)
        if self.coords is not None:
            names = self.coords.split(",") if isinstance(self.coords, str) else self.coords
            object.__setattr__(self, "coords", tuple(names))
            if not self.coords:
                raise ParameterError("coords", self.coords, "at least one state coordinate")

    def kicked(self, model: AbstractModel) -> tuple[int, ...]:
        """The indices of the kicked coordinates; a `ParameterError` naming a coordinate the model lacks."""
        if self.coords is None:
            return tuple(range(model.dim))
        unknown = [c for c in self.coords if c not in model.state_names]
        if unknown:
            raise ParameterError("coords", unknown[0], f"a coordinate of {model.name}: {', '.join(model.state_names)}")
        if len(set(self.coords)) != len(self.coords):
            raise ParameterError("coords", ",".join(self.coords), "distinct state coordinates")
        return tuple(model.state_names.index(c) for c in self.coords)


@dataclasses.dataclass
class Kick:
    """The smallest kick found to one target: its `size` (box-scaled norm; None where no
    kick up to `max_size` reached it), `tolerance` (a kick `size − tolerance` along the
    same ray did not), the `kick` Δ per state coordinate (zero where not kicked), the
    orbit `state` it is applied to, its `phase` (the fraction of the period after the
    catalogue's state) and where the kicked trajectory went (`lands_in`)."""

    size: float | None = None
    tolerance: float | None = None
    kick: list[float] | None = None
    state: list[float] | None = None
    phase: float | None = None
    lands_in: str | None = None

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclasses.dataclass
class KickRow:
    """The kicks out of one attractor (`source`, its index in the catalogue): the
    minimal fatal shock and, per other catalogue entry (by index), the smallest kick into it."""

    source: int
    attractor: Attractor
    name: str
    fatal: Kick
    to: dict[int, Kick]


@dataclasses.dataclass
class KickMatrix:
    """The kicks out of each requested attractor of `catalogue` (`rows`), with the names of
    its entries, the kicked coordinates, the widths that scale the norm, and timings."""

    model: str
    params: dict
    catalogue: Catalogue
    names: list[str]  # a name per catalogue entry (kind, p:q, direction)
    coords: tuple[str, ...]
    kicked: tuple[int, ...]  # their indices in the state
    widths: list[float]  # the box width of each kicked coordinate (the norm's scale)
    rows: list[KickRow]
    stats: dict

    def as_dict(self) -> dict:
        def target(index: int, kick: Kick) -> dict:
            entry = self.catalogue.attractors[index]
            out = {"name": self.names[index], "label": entry.label, "kind": entry.kind,
                   "direction": entry.direction}
            out.update({k: v for k, v in kick.as_dict().items() if k != "lands_in"})
            return out

        return {"model": self.model, "params": self.params, "coords": list(self.coords),
                "widths": self.widths,
                "kicks": [{"attractor": row.attractor.as_dict(), "name": row.name,
                           "minimal_fatal_shock": row.fatal.as_dict(),
                           "to": [target(i, k) for i, k in row.to.items()]} for row in self.rows],
                "stats": self.stats}


def entry_names(entries) -> list[str]:
    """``rolling 1:1 +``, ``cycle 0:1``, ``fixpoint``, ``diverged``: kind, p:q and the
    direction's sign, as basin maps name classes; a name given twice gets ``#2``, ``#3``."""
    names, seen = [], {}
    for a in entries:
        name = _name(a.kind, a.label, a.direction)
        seen[name] = seen.get(name, 0) + 1
        names.append(name if seen[name] == 1 else f"{name} #{seen[name]}")
    return names


def _name(kind, label, direction) -> str:
    parts = [str(kind)]
    if label is not None and kind is not Kind.FIXPOINT:
        parts.append(label)
    if direction:
        parts.append("+" if direction > 0 else "-")
    return " ".join(parts)


def directions(n_dir: int, n_coords: int) -> np.ndarray:
    """`n_dir` unit vectors of R^n_coords (rows): ±1 for one coordinate (at most two),
    angles 2πk/n_dir for two, the signed axes and then Gaussian directions (seed 0) for more."""
    if n_coords == 1:
        return np.array([[1.0], [-1.0]])[:min(n_dir, 2)]
    if n_coords == 2:
        angle = 2 * np.pi * np.arange(n_dir) / n_dir
        units = np.stack([np.cos(angle), np.sin(angle)], axis=1)
        return np.where(np.abs(units) < 1e-12, 0.0, units)  # cos(π/2) is 6e-17: the axes exactly
    axes = np.concatenate([np.eye(n_coords), -np.eye(n_coords)])
    extra = np.random.default_rng(0).normal(size=(max(0, n_dir - len(axes)), n_coords))
    extra /= np.linalg.norm(extra, axis=1, keepdims=True)
    return np.concatenate([axes, extra])[:n_dir]


@eqx.filter_jit
def _orbit_states(model, engine, state, period, fractions, params):
    return flow_map(model, params, state, period, fractions=fractions, engine=engine)


def orbit_phases(model: AbstractModel, params, entry: Attractor, n_phase: int, mapping: MappingOptions):
    """(phases, states): `n_phase` states of the entry's orbit at the fractions k/n_phase of
    its period after its catalogue state, by the search's engine; a fixpoint's one state."""
    state = np.asarray(entry.state, dtype=float)
    if entry.kind is Kind.FIXPOINT or not entry.period:
        return np.zeros(1), state[None]
    fractions = np.arange(n_phase) / n_phase
    ys = _orbit_states(model, mapping.solver, jnp.asarray(state), jnp.asarray(entry.period),
                       jnp.asarray(fractions), params.broadcast(()))
    return fractions, np.asarray(ys)


class _Judge:
    """Where kicked states go, by the catalogue's rule (module docstring): each search call
    integrates the catalogue entries' states first and groups everything together."""

    def __init__(self, model, params, cat: Catalogue, mapping: MappingOptions):
        self.model, self.params, self.mapping = model, params, mapping
        self.entries = cat.attractors
        self.names = entry_names(cat.attractors)
        self.seeded = [i for i, a in enumerate(cat.attractors) if a.kind.is_attractor and a.state]
        self.unlisted: list[str] = []  # destinations the catalogue did not list, codes len(entries) + k
        self.trajectories = 0
        self.calls = 0

    def name(self, code: int) -> str:
        n = len(self.entries)
        return self.names[code] if code < n else f"{self.unlisted[code - n]} (not in the catalogue)"

    def undecided(self, codes: np.ndarray) -> np.ndarray:
        """Where a trajectory did not settle within the budget: it has not shown where it goes."""
        bad = [i for i, a in enumerate(self.entries) if a.kind is Kind.UNRESOLVED]
        bad += [len(self.entries) + k for k, name in enumerate(self.unlisted) if name == str(Kind.UNRESOLVED)]
        return np.isin(codes, bad)

    def __call__(self, states: np.ndarray) -> np.ndarray:
        """The destination code of each state (n, dim): a catalogue index, or an unlisted one.
        A state outside the model's domain (a ball past its rod's end) has left it: `diverged`,
        not integrated (the search checks the domain after each step, and a ball started just
        past the end can be pulled back onto the rod within the first one)."""
        codes = np.zeros(len(states), dtype=int)
        off = np.asarray(self.model.outside_domain(jnp.asarray(states.T), self.params), dtype=bool) \
            if len(states) else np.zeros(0, dtype=bool)
        if off.any():
            codes[off] = self._code(Kind.DIVERGED)
        codes[~off] = self._integrated(states[~off])
        return codes

    def _integrated(self, states: np.ndarray) -> np.ndarray:
        if len(states) == 0:
            return np.zeros(0, dtype=int)
        seeds = np.array([self.entries[i].state for i in self.seeded], dtype=float).reshape(-1, self.model.dim)
        y0 = np.concatenate([seeds, states])
        mapped = map_initial_conditions(self.model, self.params, y0, self.mapping)
        self.trajectories += len(y0)
        self.calls += 1
        batch = self.params.broadcast((len(y0),))
        rows = np.arange(len(y0))
        [(clusters, reps)] = group_records(self.model, mapped, [rows], orbit_sampler(self.model, batch, mapped,
                                                                                     self.mapping),
                                           self.mapping.grouping)
        codes = np.empty(len(y0), dtype=int)
        for members, rep in zip(clusters, reps):
            led = members[members < len(seeds)]
            codes[members] = self.seeded[int(led.min())] if led.size else self._code(rep.kind, rep.label,
                                                                                     rep.direction)
        return codes[len(seeds):]

    def _code(self, kind: Kind, label=None, direction: int = 0) -> int:
        if not kind.is_attractor:  # the catalogue bins these by kind alone
            for i, a in enumerate(self.entries):
                if a.kind is kind:
                    return i
        name = _name(kind, label, direction)
        if name not in self.unlisted:
            self.unlisted.append(name)
        return len(self.entries) + self.unlisted.index(name)


def landings(model: AbstractModel, params, cat: Catalogue, states, mapping: MappingOptions = MappingOptions()):
    """Where each of `states` (n, dim) goes, by the rule the kicks use: the name of a
    catalogue entry (`entry_names`), or of an attractor the catalogue did not list."""
    judge = _Judge(model, params.validate(), cat, mapping)
    return [judge.name(int(code)) for code in judge(np.asarray(states, dtype=float).reshape(-1, model.dim))]


@dataclasses.dataclass
class _Bracket:
    """One (source, target, direction, phase) ray being bisected: `lo` did not reach the
    target, `hi` did (`landed`: where the kick of size `hi` went)."""

    row: int
    target: int | str
    direction: int
    phase: int
    lo: float
    hi: float
    landed: int


def select(cat: Catalogue, mode: str | None = None) -> list[int]:
    """The catalogue entries to kick: those of p:q label or kind `mode`, or (None) every
    certified stable one (every fixpoint and periodic orbit, if not certified). Only
    fixpoints and periodic orbits can be kicked; a `ParameterError` naming what there is."""
    kickable = [i for i, a in enumerate(cat.attractors) if a.kind.is_settled and a.state]
    if mode is None:
        chosen = [i for i in kickable if not cat.certified or cat.attractors[i].certified == "stable"]
        if not chosen:
            raise ParameterError("mode", mode, "the p:q label or kind of a fixpoint or periodic orbit to kick: the "
                                 "catalogue has no certified stable one here")
        return chosen
    chosen = [i for i in kickable if mode in (cat.attractors[i].label, str(cat.attractors[i].kind))]
    if not chosen:
        found = sorted({a.label for a in (cat.attractors[i] for i in kickable) if a.label}
                       | {str(cat.attractors[i].kind) for i in kickable})
        raise ParameterError("mode", mode, "a p:q label or kind of a fixpoint or periodic orbit of the catalogue: "
                             + (", ".join(found) if found else "it has none here"))
    return chosen


def minimal_kicks(model: AbstractModel, params, cat: Catalogue | None = None, *, mode: str | None = None,
                  options: KickOptions = KickOptions(), mapping: MappingOptions = MappingOptions(),
                  n_ic: int = 256, seed: int = 0, progress=None) -> KickMatrix:
    """The minimal fatal shock and the kick matrix (module docstring) of the entries
    `select(cat, mode)` of the catalogue `cat` at `params` (computed with `n_ic`, `seed`
    and `mapping` when not given). `progress(stage, done, total)`, if given, is called with
    ``"grid"`` and ``"bisection"`` (search calls done of those planned)."""
    params = params.validate()
    kicked = options.kicked(model)
    if cat is None:
        cat = catalogue(model, params, n_ic=n_ic, seed=seed, options=mapping)
    sources = select(cat, mode)
    start = time.perf_counter()
    box = default_box(model, params)
    widths = np.array([box[model.state_names[i]][1] - box[model.state_names[i]][0] for i in kicked], dtype=float)
    if not np.all(widths > 0):
        bad = int(np.argmin(widths))
        raise ParameterError("coords", model.state_names[kicked[bad]],
                             "a coordinate whose sampling box has a width > 0 (the norm divides by it)")
    units = directions(options.n_dir, len(kicked))
    radii = options.max_size * 0.5 ** np.arange(options.n_radii)[::-1]  # increasing
    judge = _Judge(model, params, cat, mapping)
    targets = [i for i, a in enumerate(cat.attractors) if a.kind.is_attractor or a.kind is Kind.DIVERGED]

    def kick_vector(u_row: np.ndarray, size: float) -> np.ndarray:
        delta = np.zeros(model.dim)
        delta[list(kicked)] = size * u_row * widths
        return delta

    # the grid: every source × direction × phase × radius in one search call
    phases, orbits, grids = [], [], []
    for s in sources:
        fractions, states = orbit_phases(model, params, cat.attractors[s], options.n_phase, mapping)
        phases.append(fractions)
        orbits.append(states)
        steps = radii[None, None, :, None] * units[:, None, None, :] * widths  # (dir, 1, radius, coords)
        grid = np.broadcast_to(states[None, :, None, :], (len(units), len(states), len(radii), model.dim)).copy()
        grid[..., list(kicked)] += steps
        grids.append(grid)
    planned = 1 + options.bisections
    if progress is not None:
        progress("grid", 0, planned)
    codes = judge(np.concatenate([g.reshape(-1, model.dim) for g in grids]))
    if progress is not None:
        progress("grid", 1, planned)
    brackets: list[_Bracket] = []
    offset = 0
    for row, (s, grid) in enumerate(zip(sources, grids)):
        size = grid.shape[0] * grid.shape[1] * grid.shape[2]
        landed = codes[offset:offset + size].reshape(grid.shape[:3])
        offset += size
        left = (landed != s) & ~judge.undecided(landed)
        for target in [FATAL] + [t for t in targets if t != s]:
            hit = left if target == FATAL else landed == target
            brackets += _first_brackets(row, target, hit, landed, radii)
    for step in range(options.bisections):
        mids = np.array([0.5 * (b.lo + b.hi) for b in brackets])
        kicked_states = np.array([orbits[b.row][b.phase] + kick_vector(units[b.direction], m)
                                  for b, m in zip(brackets, mids)]).reshape(-1, model.dim)
        landed = judge(kicked_states)
        for b, m, code in zip(brackets, mids, landed):
            reached = (code != sources[b.row] and not judge.undecided(np.array([code]))[0]) if b.target == FATAL \
                else code == b.target
            if reached:
                b.hi, b.landed = m, int(code)
            else:
                b.lo = m
        brackets = _pruned(brackets)
        if progress is not None:
            progress("bisection", 2 + step, planned)

    def best(row: int, target) -> Kick:
        mine = [b for b in brackets if b.row == row and b.target == target]
        if not mine:
            return Kick()
        b = min(mine, key=lambda b: b.hi)
        return Kick(size=float(b.hi), tolerance=float(b.hi - b.lo),
                    kick=[float(v) for v in kick_vector(units[b.direction], b.hi)],
                    state=wrapped_state(model, orbits[row][b.phase]), phase=float(phases[row][b.phase]),
                    lands_in=judge.name(b.landed))

    rows = [KickRow(s, cat.attractors[s], judge.names[s], best(row, FATAL),
                    {t: best(row, t) for t in targets if t != s}) for row, s in enumerate(sources)]
    stats = {"wall_s": round(time.perf_counter() - start, 3), "catalogue_wall_s": cat.stats.get("wall_s"),
             "trajectories": judge.trajectories, "search_calls": judge.calls,
             "grid_trajectories": int(sum(g.shape[0] * g.shape[1] * g.shape[2] for g in grids)),
             "directions": len(units), "radii": [float(r) for r in radii], "bisections": options.bisections}
    return KickMatrix(model.name, params.as_dict(), cat, judge.names, tuple(model.state_names[i] for i in kicked),
                      kicked, [float(w) for w in widths], rows, stats)


def _pruned(brackets: list[_Bracket]) -> list[_Bracket]:
    """The brackets that can still give their target's smallest kick: a bracket whose `lo`
    is at or above the best `hi` of its (source, target) can only end above it."""
    best: dict[tuple, float] = {}
    for b in brackets:
        best[b.row, b.target] = min(best.get((b.row, b.target), np.inf), b.hi)
    return [b for b in brackets if b.lo < best[b.row, b.target]]


def _first_brackets(row: int, target, hit: np.ndarray, landed: np.ndarray, radii: np.ndarray) -> list[_Bracket]:
    """Brackets for the (direction, phase) pairs whose first radius reaching the target
    (`hit`, shape (dir, phase, radius)) is the smallest of all, r: only they can give the
    smallest kick found, since bisection keeps each pair within its bracket (r/2, r]
    and the others' start above r."""
    reaches = hit.any(axis=2)
    if not reaches.any():
        return []
    first = np.where(reaches, np.argmax(hit, axis=2), len(radii))
    j = int(first.min())
    pairs = np.argwhere(first == j)
    lo = radii[j - 1] if j > 0 else 0.0
    return [_Bracket(row, target, int(d), int(k), float(lo), float(radii[j]), int(landed[d, k, j]))
            for d, k in pairs]
