"""Certified attractors: every fixpoint and periodic attractor of a catalogue
refined by Newton's method, with a stability verdict.

The catalogue's entries are sampled: a trajectory's window repeated to
`settle_tol`. Certification solves for the exact object near each sampled
state and decides its stability from the linearisation:

- **fixpoints**: f(y*) = 0 by Newton (`bifurcations.find_equilibria`), stable
  if every eigenvalue of ∂f/∂y has Re λ < 0. One eigenvalue at 0 (|λ| below
  1e-7 of the largest) is allowed: a circle of equilibria, as the two-rod
  barrel's off mode, is stable normal to itself.
- **cycles** (`cycle`, `rolling`, `backforth_*`): single shooting from the
  sampled state and period with the entry's winding p (direction × p), all
  orbits of a batch in one vmapped Newton solve (`cycles.shoot_batch`), then
  the monodromy matrix and its multipliers (`cycles.floquet_batch`); stable
  if every nontrivial |μ| < 1. The flow map is fixed-step RK4 with
  ⌈T/dt⌉ steps (`flow.RungeKutta.flow_map`; dt = 0.01 s by default): on the
  barrel its periods and multipliers differ from Dopri8 at 1e-11 by about
  6e-7 (4e-8 at dt = 0.005), and one compiled function serves every orbit.

Verdicts: ``stable``, ``unstable``, ``not_converged`` (Newton did not meet
its tolerance, or the orbit left the model's domain); ``None`` where
certification does not apply (quasi-periodic, chaotic, unresolved,
diverged).

Mirror twins (one symmetry class, opposite directions) are shot once: the
twin's orbit is the mirror image of its partner's (the mirror is an exact
symmetry of the model), with the same period and multipliers, checked to
pass within two sample spacings of the twin's sampled state; a twin that
fails the check is shot itself.

Afterwards, per catalogue:

- **minimal period**: a converged cycle labelled p:q with g = gcd(p, q) > 1
  (e.g. ``3:9``, ``10:10``) is checked for a shorter period T/d, d | g:
  Φ_{T/d}(y*) = y* + 2π(p/d) e_angle to 1e-6 makes it a (p/d):(q/d) orbit,
  with its period and multipliers recomputed;
- **merging**: entries that refine to the same orbit (same winding and
  direction, periods to `period_tol`, largest multipliers to
  `multiplier_tol`, and the state of one within two sample spacings of the
  other's orbit, modulo the same-motion symmetries) become one, their basins
  added; the entry with the larger basin gives the merged one its kind and
  label;
- **irregular entries** (quasi-periodic, chaotic) of a rolling model are
  probed with one shooting from their state with period 2πR/|⟨v_b⟩| (one
  turn): where that converges to a stable cycle, the entry gets a `note`
  (most likely a slowly settling cycle). They keep their kind.
"""

from __future__ import annotations

import dataclasses
import math
import time

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..bifurcations.equilibria import find_equilibria
from ..cycles.floquet import floquet_batch
from ..cycles.shooting import PeriodicOrbit, ShootingOptions, angle_shift, jax_params, shoot_batch
from ..flow import flow_map, padded_take
from ..errors import ParameterError, check_value
from ..models import AbstractModel, AbstractParams
from .detect import embed
from .group import map_states, same_motion_group
from .kinds import Kind

STABLE, UNSTABLE, NOT_CONVERGED = "stable", "unstable", "not_converged"
#: certified int8 codes of the phase-diagram datasets
CODES = {STABLE: 1, UNSTABLE: 0, NOT_CONVERGED: -1, None: -2}


@dataclasses.dataclass(frozen=True)
class CertifyOptions:
    """`dt`: RK4 step of the certification flow map (s); `newton_tol`,
    `max_newton`: the shooting Newton solve; `period_tol` (relative) and
    `multiplier_tol` (absolute, on the largest nontrivial |μ|): when two
    refined orbits are one; `minimal_tol`: the closing error that makes T/d a
    period; `max_period` (s): longer guesses are not shot (``not_converged``):
    the fixed-step flow's cost grows with T, and a vmapped batch waits for its
    longest member."""

    dt: float = 0.01
    newton_tol: float = 1e-9
    max_newton: int = 12
    period_tol: float = 1e-6
    multiplier_tol: float = 1e-4
    minimal_tol: float = 1e-6
    max_period: float = 60.0

    def __post_init__(self):
        for name in ("dt", "newton_tol", "period_tol", "multiplier_tol", "minimal_tol", "max_period"):
            check_value(name, getattr(self, name))
        if self.max_newton < 1:
            raise ParameterError("max_newton", self.max_newton, "an integer >= 1")

    @property
    def shooting(self) -> ShootingOptions:
        return ShootingOptions(method="rk4", dt=self.dt, newton_tol=self.newton_tol, max_newton=self.max_newton,
                               max_steps=math.ceil(2 * self.max_period / self.dt))


@dataclasses.dataclass
class Certificate:
    """Newton's word on one catalogue entry.

    `period`, `state`: the refined orbit (a point on it) or equilibrium;
    `winding`, `q`: its (possibly reduced) p:q; `max_multiplier`: the largest
    nontrivial |μ| (cycles); `leading_real`: the largest Re λ (fixpoints);
    `trivial_error`: |μ_trivial − 1|."""

    verdict: str
    state: np.ndarray | None = None
    period: float | None = None
    winding: int | None = None
    q: int | None = None
    max_multiplier: float | None = None
    leading_real: float | None = None
    trivial_error: float | None = None
    multipliers: np.ndarray | None = None
    orbit: PeriodicOrbit | None = None
    samples: np.ndarray | None = None  # states along one period of the orbit as shot (the merge test's)


@dataclasses.dataclass
class _Job:
    cell: int
    entry: int
    state: np.ndarray
    period: float = 0.0
    winding: int = 0
    q: int = 0


def _fixpoint_certificates(model, params, jobs: list[_Job]) -> list[Certificate]:
    """`params` leaves hold one parameter point per job."""
    out = []
    equilibria = find_equilibria(model, params, np.stack([j.state for j in jobs]))
    inside = _inside(model, params, np.stack([eq.state for eq in equilibria])[:, None, :])
    for job, eq, ok in zip(jobs, equilibria, inside):
        lam = eq.eigenvalues
        if not (eq.converged and np.all(np.isfinite(lam))) or not ok:
            out.append(Certificate(NOT_CONVERGED, state=eq.state))
            continue
        scale = max(1.0, float(np.max(np.abs(lam))))
        neutral = np.abs(lam) < 1e-7 * scale
        rest = lam[~neutral]
        stable = neutral.sum() <= 1 and bool(np.all(rest.real < -1e-10 * scale))
        leading = float(np.max(rest.real)) if rest.size else 0.0
        out.append(Certificate(STABLE if stable else UNSTABLE, state=eq.state, leading_real=leading,
                               multipliers=lam, q=0, winding=0))
    return out


def _inside(model, params, states: np.ndarray) -> np.ndarray:
    """Whether every state states[k, j] (finite) lies in the model's domain at
    parameter point k (`params` leaves of shape (K,)), one batched call."""
    K, n = states.shape[:2]
    if K * n == 0:
        return np.ones(K, dtype=bool)  # no states: none outside
    # one compiled call on a padded batch: evaluated eagerly on K·n rows, every new K·n
    # compiled each of the domain test's operations again (a few shapes now; no wall-time
    # gain was measurable)
    take = padded_take(K * n)
    point = jax_params(params.broadcast((K,)).take(take // n))  # row r is a state of cell r // n
    rows = np.nan_to_num(states.reshape(K * n, -1))[take]
    outside = np.asarray(_outside_rows(model, jnp.asarray(rows), point))[:K * n].reshape(K, n)
    return np.all(np.isfinite(states), axis=(1, 2)) & ~outside.any(axis=1)


@eqx.filter_jit
def _outside_rows(model, states, params):
    """`model.outside_domain` at states (m, dim), params leaves (m,)."""
    return model.outside_domain(states.T, params)


@eqx.filter_jit
def _samples_batch(model, opts: ShootingOptions, states, periods, params, n: int):
    """n states evenly spaced over one period of each orbit, (batch, n, dim)."""
    fractions = jnp.arange(n) / n
    return jax.vmap(lambda y, T, p: flow_map(model, p, y, T, fractions=fractions, **opts.flow))(states, periods,
                                                                                                 params)


def _orbit_samples(model, orbits: list[PeriodicOrbit], opts: ShootingOptions, n: int = 64,
                   batch: int = 16) -> list[np.ndarray]:
    out = []
    for start in range(0, len(orbits), batch):
        group = orbits[start:start + batch]
        take = group + [group[-1]] * (batch - len(group))
        ys = np.asarray(_samples_batch(model, opts, jnp.asarray(np.stack([o.state for o in take])),
                                       jnp.asarray([o.period for o in take]),
                                       AbstractParams.stack(o.params for o in take), n))
        out += list(ys[:len(group)])
    return out


def _cycle_certificates(model, params, jobs: list[_Job], opts: CertifyOptions) -> list[Certificate]:
    if not jobs:
        return []
    sh = opts.shooting
    cells = np.array([j.cell for j in jobs])
    periods = np.array([j.period for j in jobs])
    short = np.nonzero(periods <= opts.max_period)[0]
    shot = shoot_batch(model, params.take(cells[short]), np.stack([jobs[k].state for k in short]),
                       periods[short], np.array([jobs[k].winding for k in short]), options=sh) if short.size else []
    orbits = [PeriodicOrbit(j.state, j.period, j.winding, j.state[None], False, math.inf, 0) for j in jobs]
    for k, o in zip(short, shot):
        orbits[k] = o
    converged = [k for k, o in enumerate(orbits) if o.converged]
    samples = _orbit_samples(model, [orbits[k] for k in converged], sh)
    # no orbit converged (a tile of cells whose cycles all failed Newton): nothing to check
    inside = _inside(model, params.take(cells[converged]), np.asarray(samples).reshape(
        len(converged), -1, model.dim)) if converged else []
    good = [k for k, ok in zip(converged, inside) if ok]
    out = [Certificate(NOT_CONVERGED, state=o.state, period=o.period, winding=o.winding, q=j.q)
           for o, j in zip(orbits, jobs)]
    sampled = dict(zip(converged, samples))
    for k, fl in zip(good, floquet_batch(model, [orbits[k] for k in good], sh)):
        out[k] = Certificate(STABLE if fl.stable else UNSTABLE, state=orbits[k].state, period=orbits[k].period,
                             winding=orbits[k].winding, q=jobs[k].q, max_multiplier=fl.max_multiplier,
                             trivial_error=fl.trivial_error, multipliers=fl.multipliers, orbit=orbits[k],
                             samples=sampled[k])
    return out


def _mirrored(model, cert: Certificate, twin_state: np.ndarray, mirrors) -> Certificate | None:
    """The certificate of a mirror twin from its partner's: the mirror image of the refined orbit,
    same period and multipliers, opposite winding; None when no mirror map takes the orbit to
    the twin's sampled state (then the twin is shot itself)."""
    if cert.orbit is None or cert.samples is None:
        return None
    target = np.asarray(twin_state)
    for mirror in mirrors:
        images = map_states(mirror, cert.samples)
        if _passes_near(model, images, target, slack=0.05):
            state = np.asarray(mirror(jnp.asarray(cert.state)))
            orbit = dataclasses.replace(cert.orbit, state=state, segments=state[None], winding=-cert.orbit.winding)
            return dataclasses.replace(cert, state=state, winding=-cert.winding, orbit=orbit, samples=images)
    return None


def _divisors_descending(g: int) -> list[int]:
    return [d for d in range(g, 1, -1) if g % d == 0]


@eqx.filter_jit
def _flow_batch(model, opts: ShootingOptions, states, periods, params):
    return jax.vmap(lambda y, T, p: flow_map(model, p, y, T, **opts.flow))(states, periods, params)


def _reduce_periods(model, certs: list[Certificate], opts: CertifyOptions) -> None:
    """Replace each converged p:q cycle whose orbit closes after T/d (d | gcd(p, q)) by that shorter orbit."""
    sh = opts.shooting
    candidates = []
    for k, c in enumerate(certs):
        if c.orbit is None or not c.q:
            continue
        g = math.gcd(abs(c.winding), c.q)
        for d in _divisors_descending(g):
            candidates.append((k, d))
    if not candidates:
        return
    batch = 16
    closes: dict[int, int] = {}
    for start in range(0, len(candidates), batch):
        group = candidates[start:start + batch]
        take = group + [group[-1]] * (batch - len(group))
        orbs = [certs[k].orbit for k, _ in take]
        ends = np.asarray(_flow_batch(model, sh, jnp.asarray(np.stack([o.state for o in orbs])),
                                      jnp.asarray([o.period / d for (_, d), o in zip(take, orbs)]),
                                      AbstractParams.stack(o.params for o in orbs)))
        for row, (k, d) in enumerate(group):
            o = certs[k].orbit
            shift = np.asarray(angle_shift(model, 0)) if o.winding == 0 else \
                np.asarray(angle_shift(model, 1)) * (o.winding / d)
            error = np.max(np.abs(ends[row] - o.state - shift)) / (1.0 + np.max(np.abs(o.state)))
            if error < opts.minimal_tol and k not in closes:
                closes[k] = d  # divisors come largest first: the shortest period wins
    if not closes:
        return
    reduced = []
    for k, d in closes.items():
        o = certs[k].orbit
        reduced.append(dataclasses.replace(o, period=o.period / d, winding=o.winding // d, segments=o.state[None]))
    for (k, d), o, fl in zip(closes.items(), reduced, floquet_batch(model, reduced, sh)):
        # the full orbit's samples cover the shorter one (d times over)
        certs[k] = Certificate(STABLE if fl.stable else UNSTABLE, state=o.state, period=o.period,
                               winding=o.winding, q=certs[k].q // d, max_multiplier=fl.max_multiplier,
                               trivial_error=fl.trivial_error, multipliers=fl.multipliers, orbit=o,
                               samples=certs[k].samples)


SEED_ONLY = "reached from the seed states only: its basin missed the sample"


def wrapped_state(model: AbstractModel, state) -> list[float]:
    """`state` as a list of floats, each angle coordinate wrapped into [0, 2π)."""
    state = np.array(state, dtype=float)
    for i in model.angle_indices:
        state[i] = np.mod(state[i], 2 * math.pi)
    return [float(v) for v in state]


def certified_catalogue(model: AbstractModel, cat, certs: dict, notes: dict, options, wall: float):
    """`cat` (a `Catalogue`) with each entry's certificate applied (above): refined
    period, state and p:q where Newton converged, verdict and multipliers; then
    the entries that refined to one orbit merged (basins added; the larger
    basin names the merged entry), classes renumbered in order of appearance."""
    atts = [dataclasses.replace(a) for a in cat.attractors]
    for k, a in enumerate(atts):
        c = certs.get(k)
        a.note = "; ".join(filter(None, [a.note, notes.get(k)])) or None
        if c is None:
            continue
        a.certified, a.max_multiplier, a.trivial_multiplier_error = c.verdict, c.max_multiplier, c.trivial_error
        a.leading_eigenvalue = c.leading_real
        if c.verdict == NOT_CONVERGED or c.state is None:
            continue
        a.state = wrapped_state(model, c.state)
        if c.orbit is not None:
            a.multipliers = [[float(z.real), float(z.imag)] for z in c.multipliers]
            a.period = c.period
            a.mean_velocity = c.orbit.mean_velocity(model)
            if c.q and (abs(c.winding), c.q) != (a.p, a.q):
                a.p, a.q = abs(c.winding), c.q
                a.label = f"{a.p}:{a.q}"
    # merge: the entry with the larger basin absorbs the other
    maps = same_motion_group(model)
    into = list(range(len(atts)))
    order = sorted(range(len(atts)), key=lambda k: -atts[k].count)
    def samples(k):
        return None if certs.get(k) is None else certs[k].samples

    for x, i in enumerate(order):
        if into[i] != i or samples(i) is None:
            continue
        for j in order[x + 1:]:
            if into[j] == j and samples(j) is not None and atts[i].direction == atts[j].direction \
                    and same_orbit(model, certs[j], certs[i], samples(i), maps, options):
                into[j] = i
    keep = [k for k in range(len(atts)) if into[k] == k]
    n = cat.n_ic
    for k in keep:
        a = atts[k]
        a.count = sum(atts[j].count for j in range(len(atts)) if into[j] == k)
        a.basin_fraction = a.count / n
        a.basin_fraction_se = math.sqrt(a.basin_fraction * (1 - a.basin_fraction) / n)
        if a.count and a.note == SEED_ONLY:  # merged with an entry the sample did reach
            a.note = None
    new_index = {k: i for i, k in enumerate(keep)}
    labels = np.array([new_index[into[k]] for k in cat.labels], dtype=int) if len(cat.labels) else cat.labels
    merged = [atts[k] for k in keep]
    class_ids: dict[int, int] = {}
    for a in merged:
        a.symmetry_class = class_ids.setdefault(a.symmetry_class, len(class_ids))
    stats = dict(cat.stats, certify_wall_s=round(wall, 3), merged_entries=len(atts) - len(keep))
    return dataclasses.replace(cat, attractors=merged, labels=labels, stats=stats, certified=True,
                               n_r_sampled=cat.n_r)


def certify_cells(model: AbstractModel, cell_params: list, catalogues: list, *,
                  options: CertifyOptions = CertifyOptions()) -> list:
    """Certify the catalogues of many cells together (cell c at `cell_params[c]`);
    returns new catalogues, entries merged and certified. One batched solve
    serves every fixpoint, one every cycle, of all the cells."""
    start = time.perf_counter()
    if not catalogues:
        return []
    params = AbstractParams.stack(cell_params)
    fix_jobs, cycle_jobs, probe_jobs, twins = [], [], [], []
    mirrors = model.mirror_maps()
    for c, cat in enumerate(catalogues):
        first_of: dict[tuple, int] = {}
        for k, a in enumerate(cat.attractors):
            if a.kind is Kind.FIXPOINT and a.state:
                fix_jobs.append(_Job(c, k, np.asarray(a.state)))
            elif a.kind.is_periodic and a.period and a.state:
                winding = (a.p or 0) * (a.direction if a.direction else 1)
                job = _Job(c, k, np.asarray(a.state), a.period, winding, a.q or 0)
                key = (a.symmetry_class, a.kind, a.label)
                first = first_of.get(key)
                if mirrors and a.direction and first is not None and cat.attractors[first].direction == -a.direction:
                    twins.append((job, first))  # the mirror image of an entry being shot: derived from it
                    first_of[key] = -1
                    continue
                first_of.setdefault(key, k)
                cycle_jobs.append(job)
            elif a.kind.is_irregular and model.rolls and a.state and a.mean_velocity and a.direction:
                state = np.asarray(a.state)
                turn = np.array(state)
                turn[list(model.angle_indices)] += 2 * math.pi
                per_turn = abs(float(model.mean_velocity(state, turn, 1.0, params.take(c))))
                period = per_turn / abs(a.mean_velocity)
                if math.isfinite(period) and 0 < period <= options.max_period:
                    probe_jobs.append(_Job(c, k, state, period, a.direction, 0))
    certs: dict[tuple[int, int], Certificate] = {}
    for job, cert in zip(fix_jobs, _fixpoint_certificates(model, params.take([j.cell for j in fix_jobs]),
                                                           fix_jobs) if fix_jobs else []):
        certs[(job.cell, job.entry)] = cert
    cycle_certs = _cycle_certificates(model, params, cycle_jobs + probe_jobs, options)
    main = cycle_certs[:len(cycle_jobs)]
    _reduce_periods(model, main, options)
    for job, cert in zip(cycle_jobs, main):
        certs[(job.cell, job.entry)] = cert
    again = []
    for job, first in twins:
        cert = _mirrored(model, certs[(job.cell, first)], job.state, mirrors)
        if cert is None:
            again.append(job)
        else:
            certs[(job.cell, job.entry)] = cert
    shot = _cycle_certificates(model, params, again, options)
    _reduce_periods(model, shot, options)
    for job, cert in zip(again, shot):
        certs[(job.cell, job.entry)] = cert
    notes = {}
    for job, cert in zip(probe_jobs, cycle_certs[len(cycle_jobs):]):
        if cert.verdict == STABLE:
            notes[(job.cell, job.entry)] = (f"Newton found a stable periodic orbit next to it (period "
                                            f"{cert.period:.4f} "
                                            f"s, winding {cert.winding}, max |mu| {cert.max_multiplier:.3f}): "
                                            "most likely a slowly settling cycle")
    wall = time.perf_counter() - start
    return [certified_catalogue(model, cat, {k: certs.get((c, k)) for k in range(len(cat.attractors))},
                                {k: notes.get((c, k)) for k in range(len(cat.attractors))}, options,
                                wall / len(catalogues))
            for c, cat in enumerate(catalogues)]


def same_orbit(model, a: Certificate, b: Certificate, b_samples: np.ndarray, maps, opts: CertifyOptions) -> bool:
    """Whether the refined cycles a and b are one orbit (modulo the same-motion maps `maps`)."""
    if a.period is None or b.period is None or a.winding != b.winding:
        return False
    if abs(a.period - b.period) > opts.period_tol * max(a.period, b.period):
        return False
    if a.max_multiplier is None or b.max_multiplier is None or \
            abs(a.max_multiplier - b.max_multiplier) > opts.multiplier_tol * max(1.0, a.max_multiplier):
        return False
    return any(_passes_near(model, b_samples, np.asarray(g(jnp.asarray(a.state)))) for g in maps)


def _passes_near(model, samples: np.ndarray, state: np.ndarray, slack: float = 0.0) -> bool:
    """Whether the orbit sampled by `samples` passes within two sample spacings (plus `slack`) of
    `state`, on the cylinder (angles as cos, sin; max-norm)."""
    z = embed(model, samples)
    spacing = float(np.max(np.abs(np.diff(z, axis=0)))) if len(z) > 1 else 0.0
    point = embed(model, state[None])[0]
    return float(np.min(np.max(np.abs(z - point), axis=1))) <= 2.0 * spacing + slack
