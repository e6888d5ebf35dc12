"""The attractor search as one compiled loop: lanes that settle inside it, keep no
window, and take the next initial condition.

A fixed number of *lanes* per host device integrate trajectories side by side
with a fixed-step Runge–Kutta engine (`flow.RungeKutta`: its tableau, its step,
the model's integration coordinates, a structure-of-arrays batch). What a
recorded window was used for is kept in each lane's loop carry instead:

- **Poincaré returns.** The steps of a block (`block` of them) write their
  states into a buffer, with the running extremes of the actuators and the
  velocity since the last upward crossing of the model's section
  (`section_index` through `section_level`), reset at each crossing; after the
  block the crossings are found in the buffer and each is located on the cubic
  Hermite interpolant of its step (the rates at the step's two ends evaluated
  again, at those steps only), so a section point is accurate to O(dt⁴). Every
  row a step writes costs a pass over the lanes; the work after a block is a
  few passes over the buffer and reads at the crossings' steps. The last
  `k_max` returns (state, time, winding angle, and what the actuators and the
  velocity did since the return before) sit in a circular
  ring per lane: a return writes one entry over the oldest, "k returns back"
  is a gather at head − k + 1, and a reduction over the last k returns masks
  the ring's positions by their age.
  A section whose level the model leaves open (None) is at the midpoint of
  the section coordinate's range over the last one to two epochs (below), set
  when a lane starts and moved (the returns restarted) only when it leaves the
  central 80 % of that range.
- **Settling.** After each new return r_m, for every k ≤ k_max, the lane counts
  how many consecutive returns have matched the one k returns earlier,
  |r_i − r_{i−k}| < settle_tol on the cylinder, and keeps the largest such
  difference over each group of k consecutive pairs. It is **periodic** with k
  returns a period when 2k consecutive pairs matched *and* the orbit has stopped
  drifting: the last group's difference e is below `floor` × settle_tol, or the
  ratio ρ = e / e_previous of the last two groups (the return map's contraction
  over one period) puts the distance still to go, e ρ / (1 − ρ), below
  settle_tol. A cycle decaying slowly towards a fixpoint (ρ ≈ 1) has returns
  that repeat to the tolerance period after period while it still moves: it is
  not periodic until it has stopped (docs/attractors.md, "Settling"). The
  smallest such k wins and is reduced to its smallest divisor d whose returns
  repeat to `divisor_tol` (an orbit still settling along a multiplier near −1
  repeats better every second return).
- **Fixpoints.** Time is cut into epochs of `epoch` seconds; a lane whose every
  coordinate (angles unwrapped) varied by less than settle_tol over a whole
  epoch has reached a **fixpoint**.
- **Features.** Between returns a lane keeps the extremes of each actuator
  coordinate and of the velocity, the swings of each actuator deeper than
  `hysteresis` × its range over the last epoch (a zig-zag filter, two per
  cycle), and, with several actuators, the signed crossings of (x_1, x_2)
  through the half-line x_2 = 0 < x_1 (its winding about the origin). Summed
  over the k intervals of a period they give q, the amplitude and whether the
  velocity changes sign.

With an adaptive engine (`StreamSettings.engine` naming an embedded pair,
`flow.EMBEDDED_PAIRS`) each lane steps with the pair at its own step size,
controlled to the engine's rtol and atol, and carries its own time: a
rejected step leaves the lane where it was (its row of the block's buffer
repeats the lane's state, so it makes no crossing and widens no extreme), the
buffer's rows hold each step's size and end time for the Hermite points, and
`min_time`, `epoch` and `max_time` are compared with the lanes' times instead
of step counts. The fixed-step loop is compiled without any of it.

No lane settles before `min_time`. A lane that settles, is stopped (a `Status`
other than ok) or reaches `max_time` writes a fixed-size record and takes the
next initial condition of the queue (an index counter; the parameters travel
with it), so no lane waits for another and memory is lanes × ring plus one
record per initial condition. When the queue is empty and fewer than a
quarter of the lanes are busy, the loop hands its lanes back and the driver
moves the busy ones into a quarter as many lanes (down to `MIN_LANES`; a loop
of fewer than `SHRINK_FROM` lanes keeps its lanes), so the last trajectories
(those that never settle run to `max_time`) do not keep thousands of idle
lanes stepping.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import phasejax._jaxconfig  # noqa: F401  (float64 and the compilation cache, before jax is used)
import jax
import jax.numpy as jnp
import numpy as np

from ..errors import ParameterError, check_value
from ..flow import EMBEDDED_PAIRS, AbstractEngine, RungeKutta, Status, embedded_step, host_devices, rk_step
from ..models import AbstractModel
from .detect import VELOCITY_TOL
#: an orbit whose actuator range is below this fraction of its range J periods earlier is still shrinking
SHRINK = 0.5
#: a periodic orbit drifts over J periods by less than this fraction of its actuators' swing
RELATIVE_DRIFT = 0.05
#: a section level the model leaves open is moved (and the returns restarted) only when it
#: leaves the central 80 % of the section coordinate's recent range
LEVEL_SLACK = 0.4
#: record kinds
UNSETTLED, FIXPOINT, PERIODIC = 0, 1, 2
#: the step-size controller of the embedded pairs: h ← h · clip(SAFETY · ‖e‖^(−1/(q+1)), *STEP_FACTORS),
#: q the embedded solution's order (an I controller; SAFETY keeps most proposed steps accepted)
SAFETY = 0.9
STEP_FACTORS = (0.2, 5.0)
#: a lane whose rejected steps shrink below this (s) is stopped as ``solver_failed``
MIN_STEP = 1e-10


def step_control(engine: AbstractEngine):
    """(the embedded pair, rtol, atol) the search steps with for an adaptive `engine`:
    the pair of the engine's method name (`flow.EMBEDDED_PAIRS`) and its controller's
    tolerances. A `ParameterError` names what the search cannot run."""
    if engine.method not in EMBEDDED_PAIRS:
        raise ParameterError("solver", engine.method, "a fixed-step Runge-Kutta engine, or an adaptive one of "
                             f"the search's embedded pairs ({', '.join(EMBEDDED_PAIRS)})")
    controller = getattr(engine, "controller", None)
    rtol, atol = getattr(controller, "rtol", None), getattr(controller, "atol", None)
    for name, value in (("rtol", rtol), ("atol", atol)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ParameterError(name, value, "a finite number > 0 (the search's step control reads the "
                                              "engine's controller rtol and atol)")
    return EMBEDDED_PAIRS[engine.method], float(rtol), float(atol)


@dataclasses.dataclass(frozen=True)
class StreamSettings:
    """The streaming loop's time budgets and tolerances (from `MappingOptions`), and its
    static shape: the engine's tableau, `k_max`, `lanes` per device, `block` (steps
    between the loop's bookkeeping), `slots` (returns a lane may make within a block).
    Only the shape, the tableau and the model key a compiled loop (`_shape`): the numbers
    are traced (`knobs`).

    `engine`: a fixed-step `RungeKutta` (its tableau at step dt; time is counted in
    steps), or an adaptive engine whose method names an embedded pair
    (`step_control`): every lane then carries its own step and time, the step
    controlled to the engine's controller rtol and atol, starting at the engine's dt
    (at most `max_step`: by default 2 s a block, as the fixed path's blocks), at
    most the engine's `max_steps` steps (accepted or not) a trajectory."""

    engine: AbstractEngine
    min_time: float
    max_time: float
    epoch: float
    settle_tol: float
    k_max: int
    hysteresis: float
    divisor_tol: float = 0.02
    lanes: int = 1024  # per device
    block: int = 32  # steps between the loop's bookkeeping
    slots: int = 4  # section returns a lane may make within one block
    queue_chunk: int = 4096  # initial conditions handed to one compiled call, per device (a fixed shape)
    max_step: float | None = None  # the adaptive path's largest step (s); None: 2 s / block

    def __post_init__(self):
        if self.adaptive:
            step_control(self.engine)
        if self.max_step is not None:
            check_value("max_step", self.max_step)

    @property
    def adaptive(self) -> bool:
        return self.engine.adaptive

    @property
    def tableau(self):
        """The fixed-step engine's tableau, or the adaptive engine's embedded pair."""
        return step_control(self.engine)[0] if self.adaptive else self.engine.tableau

    @property
    def largest_step(self) -> float:
        return 2.0 / self.block if self.max_step is None else self.max_step

    @property
    def dt(self) -> float:
        return self.engine.dt

    def steps(self, seconds: float) -> int:
        return int(math.ceil(seconds / self.dt - 1e-9))

    @property
    def epoch_blocks(self) -> int:
        return max(1, int(round(self.epoch / (self.dt * self.block))))

    def _shape(self, lanes: int) -> "StreamSettings":
        """What keys a compiled loop: the numbers set to fixed placeholders."""
        engine = RungeKutta(tableau=self.engine.tableau) if not self.adaptive else dataclasses.replace(
            self.engine, dt=1.0, max_steps=1, divergence_bound=1.0,
            controller=type(self.engine.controller)(rtol=1.0, atol=1.0))
        return StreamSettings(engine=engine, min_time=0.0, max_time=1.0, epoch=1.0,
                              settle_tol=1.0, k_max=self.k_max, hysteresis=0.5, lanes=lanes, block=self.block,
                              slots=self.slots, queue_chunk=self.queue_chunk)

    def knobs(self) -> dict:
        i32 = lambda v: np.int32(v)  # noqa: E731
        if self.adaptive:
            _, rtol, atol = step_control(self.engine)
            return dict(first_step=np.float64(self.dt), rtol=np.float64(rtol), atol=np.float64(atol),
                        max_step=np.float64(self.largest_step), max_steps=i32(self.engine.max_steps),
                        settle_tol=np.float64(self.settle_tol), hysteresis=np.float64(self.hysteresis),
                        divisor_tol=np.float64(self.divisor_tol),
                        divergence_bound=np.float64(self.engine.divergence_bound),
                        min_time=np.float64(self.min_time), max_time=np.float64(self.max_time),
                        epoch=np.float64(self.epoch))
        return dict(dt=np.float64(self.dt), settle_tol=np.float64(self.settle_tol),
                    hysteresis=np.float64(self.hysteresis), divisor_tol=np.float64(self.divisor_tol),
                    divergence_bound=np.float64(self.engine.divergence_bound),
                    min_steps=i32(self.steps(self.min_time)), max_steps=i32(self.steps(self.max_time)),
                    epoch_blocks=i32(self.epoch_blocks))


@dataclasses.dataclass
class Records:
    """One fixed-size record per initial condition (numpy arrays, first axis the batch)."""

    kind: np.ndarray  # UNSETTLED, FIXPOINT or PERIODIC
    status: np.ndarray  # flow.Status code of the integration
    k_returns: np.ndarray
    p: np.ndarray  # winding per period
    q: np.ndarray  # actuator cycles per period
    v_changes_sign: np.ndarray
    period: np.ndarray
    amplitude: np.ndarray
    return_error: np.ndarray  # the best (over k) difference of returns one period apart, last group
    return_error_early: np.ndarray  # the same k's group before it
    window_velocity: np.ndarray  # mean velocity over the last one to two epochs (unsettled lanes)
    time: np.ndarray  # integration time used (s)
    state: np.ndarray  # (n, dim): the last section return (periodic), else the last state

    def __len__(self) -> int:
        return len(self.kind)


_RECORD_FLOATS = ("period", "amplitude", "return_error", "return_error_early", "window_velocity", "time")
_RECORD_INTS = ("kind", "status", "k_returns", "p", "q", "v_changes_sign")
#: the integer fields' types in `Records` (the loop writes int32): a million records are 15 MB
#: of them instead of 48 MB at int64
_RECORD_INT_TYPES = {"kind": np.int8, "status": np.int8, "v_changes_sign": bool}


def _wrap(delta):
    """An angle difference in [−π, π)."""
    return delta - 2 * math.pi * jnp.floor(delta / (2 * math.pi) + 0.5)


def _first(mask):
    """The index of the first True along axis 0, 0 where there is none (as `jnp.argmax`):
    a min over an iota, which XLA's CPU backend vectorises, where an argmax is a
    variadic reduce that costs several times more."""
    n = mask.shape[0]
    iota = jnp.arange(n, dtype=jnp.int32).reshape((n,) + (1,) * (mask.ndim - 1))
    first = jnp.min(jnp.where(mask, iota, n), axis=0)
    return jnp.where(first == n, 0, first)


def _argmin(x):
    """`jnp.argmin` along axis 0 for values without NaN, as `_first`."""
    return _first(x == jnp.min(x, axis=0)[None])


def _argmax(x):
    """`jnp.argmax` along axis 0 for values without NaN, as `_first`."""
    return _first(x == jnp.max(x, axis=0)[None])


def _cumsum(x):
    """Running sums along axis 0 by a log-depth scan (XLA's CPU cumsum is a reduce-window,
    quadratic in the length)."""
    return jax.lax.associative_scan(jnp.add, x, axis=0)


def _hermite(y0, y1, f0, f1, h, theta):
    t2, t3 = theta * theta, theta * theta * theta
    return ((2 * t3 - 3 * t2 + 1) * y0 + (t3 - 2 * t2 + theta) * h * f0
            + (-2 * t3 + 3 * t2) * y1 + (t3 - t2) * h * f1)


def _hermite_slope(y0, y1, f0, f1, h, theta):
    t2 = theta * theta
    return ((6 * t2 - 6 * theta) * y0 + (3 * t2 - 4 * theta + 1) * h * f0
            + (-6 * t2 + 6 * theta) * y1 + (3 * t2 - 2 * theta) * h * f1)


class _Layout:
    """Where the lane carry's pieces come from in the model (hook values read once)."""

    def __init__(self, model: AbstractModel, settings: StreamSettings):
        self.model = model
        self.s = settings
        self.dim = model.dim
        self.angles = tuple(model.angle_indices)
        self.winding = model.winding_index
        self.actuators = tuple(model.actuator_indices)
        self.section = model.section_index
        self.rolls = model.rolls
        self.K = len(self.actuators)
        self.L = settings.k_max  # the periods k = 1 … k_max tried
        self.adaptive = settings.adaptive
        # an adaptive lane's time and next step travel with the steps, and each row of the
        # block's buffer says when it ended and what step it took (0: rejected)
        self.hot = _HOT + (("t", "h") if self.adaptive else ())
        self.buffer = _BUFFER + (("buf_t", "buf_h") if self.adaptive else ())
        self.ring = settings.k_max + 1  # returns kept: r_m back to r_{m − k_max}
        divides = np.zeros((self.L, self.L), dtype=bool)
        for k in range(1, self.L + 1):
            for d in range(1, k + 1):
                divides[k - 1, d - 1] = k % d == 0
        self.divides = divides


def _fresh_lanes(layout: _Layout, n: int, params_like, dtype):
    """A carry of n idle lanes."""
    dim, K, L, Lr = layout.dim, layout.K, layout.L, layout.ring
    z = lambda *shape: jnp.zeros(shape + (n,), dtype=dtype)  # noqa: E731
    zi = lambda *shape: jnp.zeros(shape + (n,), dtype=jnp.int32)  # noqa: E731
    u_dim = int(jax.eval_shape(layout.model.to_integration, jax.ShapeDtypeStruct((dim, 1), dtype)).shape[0])
    return dict(
        u=z(u_dim), steps=zi(), traj=zi() - 1, status=jnp.zeros((n,), jnp.int8),
        params=jax.tree_util.tree_map(lambda leaf: jnp.zeros((n,), dtype=dtype), params_like),
        level=z(), level_set=jnp.zeros((n,), bool), count=zi(), head=zi(),
        ring_y=z(Lr, dim), ring_t=z(Lr), ring_w=z(Lr), ring_amin=z(Lr, K), ring_amax=z(Lr, K), ring_vmin=z(Lr),
        ring_vmax=z(Lr), ring_swing=zi(Lr, K), ring_wind=zi(Lr),
        amin=z(K), amax=z(K), vmin=z(), vmax=z(), swing=zi(K), wind=zi(),
        zdir=z(K), zext=z(K), zlow=z(K), zhigh=z(K), delta=z(K),
        emin=z(dim), emax=z(dim), prev_range=z(K), prev_sec=z(2), prev_seen=jnp.zeros((n,), bool),
        ep_start=z(dim), ep_start_t=z(), prev_start=z(dim), prev_start_t=z(),
        confirm=jnp.zeros((n,), bool), confirm_k=zi(), confirm_strict=zi(), confirm_at=zi(), confirm_from=zi(),
        ep_dmax=z(L), ep_cnt=zi(L), ep_late=z(L) + jnp.inf, ep_early=z(L) + jnp.inf,
        run=zi(L), run_div=zi(L), gcnt=zi(L), gmax=z(L), gprev=z(L) + jnp.inf, gprev2=z(L) + jnp.inf,
        **_buffers(layout, n, u_dim, dtype),
        **(dict(t=z(), h=z(), epochs=zi()) if layout.adaptive else {}),
    )


def _buffers(layout: _Layout, n: int, u_dim: int, dtype) -> dict:
    rows = lambda count, dt=dtype: tuple(jnp.zeros((layout.s.block, n), dt) for _ in range(count))  # noqa: E731
    K = layout.K
    out = dict(buf_u=rows(u_dim), buf_swing=rows(K, jnp.int32), buf_amin=rows(K), buf_amax=rows(K),
               buf_vmin=rows(1), buf_vmax=rows(1))
    if layout.adaptive:
        out.update(buf_t=rows(1), buf_h=rows(1))
    return out


def _counted_periods(k, k_max: int):
    """Periods over which q is counted: two where the ring holds them. A swing confirmed
    within a step of a section return falls on either side of it, so one period's count
    can be off by one (an odd count: 2q ± 1); over two it rounds to q."""
    return jnp.where(2 * k <= k_max, 2, 1).astype(jnp.int32)


#: the lane carry's entries that a step changes: (n,) arrays, and tuples of (n,) rows in the step
_HOT = ("status", "steps")
_HOT_ROWS = ("u", "swing", "zdir", "zext", "zlow", "zhigh", "amin", "amax", "vmin", "vmax")
#: what `crossings` reads off a block for `add_return`: the block's returns, not carried to the next
_SLOTS = ("slot_y", "slot_t", "slot_w", "slot_amin", "slot_amax", "slot_vmin", "slot_vmax", "slot_swing", "slot_wind",
          "n_slot", "overflow")
#: what a step writes to its row of the block's buffer (tuples of (block, n) arrays, carried
#: from block to block: every row is written again, so they are never cleared)
_BUFFER = ("buf_u", "buf_swing", "buf_amin", "buf_amax", "buf_vmin", "buf_vmax")
#: what forgetting a lane's returns resets, and to what (a fresh lane's values)
_COUNTERS = {"count": 0, "run": 0, "run_div": 0, "gcnt": 0, "ep_cnt": 0, "gmax": 0.0, "ep_dmax": 0.0,
             "ep_late": math.inf, "ep_early": math.inf, "gprev": math.inf, "gprev2": math.inf}


def _records_buffer(layout: _Layout, n: int, dtype):
    out = {name: jnp.zeros((n,), jnp.int32) for name in _RECORD_INTS}
    out.update({name: jnp.zeros((n,), dtype) for name in _RECORD_FLOATS})
    out["state"] = jnp.zeros((layout.dim, n), dtype)
    out["traj"] = jnp.zeros((n,), jnp.int32) - 1
    return out


def _kernel(layout: _Layout, carry, queue_y, queue_params, queue_index, n_queue, out, stop_below, knobs):
    """Run lanes until the queue is taken and (with an empty queue) fewer than `stop_below`
    lanes are busy. queue_y (dim, Q), queue_params leaves (Q,), queue_index (Q,) the
    initial conditions' indices in the whole batch; `out` a record buffer that finished
    trajectories are appended to; `knobs` the traced numbers of `StreamSettings.knobs`
    (one compiled loop serves every tolerance and time budget). Returns (carry, out,
    written, taken)."""
    model, s = layout.model, layout.s
    dim, K, L, R = layout.dim, layout.K, layout.L, s.slots
    tol = knobs["settle_tol"]
    if layout.adaptive:
        pair = s.tableau
        rtol, atol, max_step = knobs["rtol"], knobs["atol"], knobs["max_step"]
        epoch_time = knobs["epoch"]
    else:
        dt = knobs["dt"].astype(queue_y.dtype)
        min_steps, max_steps, epoch_steps = knobs["min_steps"], knobs["max_steps"], knobs["epoch_blocks"] * s.block
    unbounded = [i for i in range(len(carry["u"])) if i not in layout.angles]
    bound = knobs["divergence_bound"]
    ks = jnp.arange(1, L + 1, dtype=jnp.int32)[:, None]  # (L, 1)

    def rates(u_rows, params):
        return model.integration_rates(u_rows, params)

    def velocity(y_rows, params):
        if not layout.rolls:
            return jnp.zeros_like(y_rows[0])
        return model.velocity(jnp.stack(y_rows, axis=-1), params)

    # -- one step of every lane ------------------------------------------------

    def stopped_by(new, params):
        """(outside the model's domain, non-finite): the lanes a step to `new` stops, the
        second where a non-angle coordinate is beyond the divergence bound, or NaN."""
        off = model.outside_domain_rows(new, params)
        largest = functools.reduce(jnp.maximum, [jnp.abs(new[k]) for k in unbounded])
        bad = ~(largest <= bound)
        return off, bad

    def fixed_advance(h, params, alive):
        """A step of dt of every live lane: (the hot entries it changes, which lanes moved)."""
        u = h["u"]
        new = rk_step(lambda v: rates(v, params), u, dt, s.engine.tableau, rows=True)
        off, bad = stopped_by(new, params)
        status = jnp.where(alive & off, jnp.int8(Status.OUTSIDE_DOMAIN),
                           jnp.where(alive & bad, jnp.int8(Status.NON_FINITE), h["status"]))
        moving = alive & (status == Status.OK)
        u1 = tuple(jnp.where(moving, a, b) for a, b in zip(new, u))
        return dict(status=status, steps=h["steps"] + moving, u=u1), moving

    def adaptive_advance(h, params, alive):
        """A step of the embedded pair, each lane at its own h: accepted where the error
        estimate's scaled RMS norm ‖e‖ = (mean_i (e_i / (atol + rtol max(|y_i|, |y'_i|)))²)^½
        is at most 1 (NaN is not), which moves the lane and its time by h; a rejected step
        leaves both. Either way the next h is h · clip(SAFETY ‖e‖^(−1/(q+1)), *STEP_FACTORS),
        at most `max_step`. `steps` counts a lane's tries: at `max_steps` it stops as
        ``max_steps``, and one whose rejected steps shrink below MIN_STEP as ``solver_failed``."""
        u, hs, k1 = h["u"], h["h"], (h["k1"] if pair.fsal else None)
        new, error, k_new = embedded_step(lambda v: rates(v, params), u, hs, pair, k1=k1)
        scaled = [e / (atol + rtol * jnp.maximum(jnp.abs(a), jnp.abs(b))) for e, a, b in zip(error, u, new)]
        norm = jnp.sqrt(functools.reduce(jnp.add, [r * r for r in scaled]) / len(scaled))
        accept = norm <= 1.0
        off, bad = stopped_by(new, params)
        status = jnp.where(alive & accept & off, jnp.int8(Status.OUTSIDE_DOMAIN),
                           jnp.where(alive & accept & bad, jnp.int8(Status.NON_FINITE), h["status"]))
        moving = alive & accept & (status == Status.OK)
        factor = jnp.clip(SAFETY * norm ** (-1.0 / (pair.embedded_order + 1)), *STEP_FACTORS)
        h_next = jnp.minimum(hs * jnp.where(jnp.isnan(norm), STEP_FACTORS[0], factor), max_step)
        tries = h["steps"] + alive
        going = alive & (status == Status.OK)
        status = jnp.where(going & (tries >= knobs["max_steps"]), jnp.int8(Status.MAX_STEPS),
                           jnp.where(going & ~accept & (h_next < MIN_STEP), jnp.int8(Status.SOLVER_FAILED), status))
        u1 = tuple(jnp.where(moving, a, b) for a, b in zip(new, u))
        out = dict(status=status, steps=tries, u=u1, t=h["t"] + jnp.where(moving, hs, 0.0),
                   h=jnp.where(alive, h_next, hs))
        if pair.fsal:  # the last stage is f at the new state: the next step's first
            out["k1"] = tuple(jnp.where(moving, a, b) for a, b in zip(k_new, k1))
        return out, moving

    def step(i, h, cold):
        """One step of every lane, as lean as the plain engine's: the Runge–Kutta step,
        the status checks and the zig-zag filter (a state machine: it runs step by
        step), and the state and the swing count written to row i of the block's
        buffer. Everything else a return needs is read from the buffer once a block
        (`crossings`): every row a step writes costs a pass over the lanes. `h` holds
        the hot entries as tuples of (n,) rows (a structure of arrays: XLA fuses rows far
        better than stacked arrays); `cold` the rest, unchanged within a block."""
        u, params = h["u"], cold["params"]
        alive = (h["status"] == Status.OK) & (cold["traj"] >= 0)
        out, moving = (adaptive_advance if layout.adaptive else fixed_advance)(h, params, alive)
        u1 = out["u"]
        zdir, zext, zlow, zhigh, swing = [], [], [], [], []
        for a in range(K):
            x, d, e, lo, hi, delta = (u1[layout.actuators[a]], h["zdir"][a], h["zext"][a], h["zlow"][a],
                                      h["zhigh"][a], cold["delta"][a])
            active = moving & (delta > 0)
            unknown = active & (d == 0)
            lo = jnp.where(unknown, jnp.minimum(lo, x), lo)
            hi = jnp.where(unknown, jnp.maximum(hi, x), hi)
            up = unknown & (x >= lo + delta)
            down = unknown & ~up & (x <= hi - delta)
            known = active & (d != 0)
            further = known & (d * (x - e) > 0)
            flip = known & ~further & (d * (e - x) > delta)
            swing.append(h["swing"][a] + flip)
            zext.append(jnp.where(further | flip | up | down, x, e))
            zdir.append(jnp.where(up, 1.0, jnp.where(down, -1.0, jnp.where(flip, -d, d))))
            zlow.append(lo)
            zhigh.append(hi)
        out.update(swing=tuple(swing), zdir=tuple(zdir), zext=tuple(zext), zlow=tuple(zlow), zhigh=tuple(zhigh))
        # the extremes of the actuators and the velocity over the interval since the last
        # return, running: a crossing's step closes one interval (its value is written to the
        # buffer, where `crossings` reads it at the crossings' steps) and opens the next
        level = cold["level"]
        crossed = cold["level_set"] & (u[layout.section] - level < 0) & (u1[layout.section] - level >= 0)
        xs = tuple(u1[a] for a in layout.actuators)
        v = (velocity(u1[:dim], params),)
        written = {"buf_u": u1, "buf_swing": swing}
        if layout.adaptive:  # when the row ends, and the step it took (0: none, the row repeats the last)
            written.update(buf_t=(out["t"],), buf_h=(jnp.where(moving, h["h"], 0.0),))
        for name, pick, rows in (("amin", jnp.minimum, xs), ("amax", jnp.maximum, xs),
                                 ("vmin", jnp.minimum, v), ("vmax", jnp.maximum, v)):
            closed = tuple(pick(run, x) for run, x in zip(h[name], rows))
            out[name] = tuple(jnp.where(crossed, x, value) for x, value in zip(rows, closed))
            written["buf_" + name] = closed
        for name, rows in written.items():
            out[name] = tuple(jax.lax.dynamic_update_index_in_dim(b, r, i, axis=0) for b, r in zip(h[name], rows))
        return out

    def crossings(c, u_start, steps_start):
        """The block's section returns, read from its buffer of states: the first `slots`
        upward crossings of each lane, each located on the cubic Hermite interpolant of
        its step (the rates at both ends evaluated again, at those steps only; an adaptive
        lane's step and its end time are in the buffer, and a rejected step's row repeats
        the state before it, so it crosses nothing and widens no extreme), with the
        extremes of the actuators and the velocity over the interval it closes (as the
        step wrote them at the crossing), the swing count and the winding. Fills the
        slot entries that `add_return` reads."""
        sec, level, params = layout.section, c["level"], c["params"]
        us = c["buf_u"]  # tuple of (B, n)
        ys = us[:dim]
        before = lambda rows, first: jnp.concatenate([first[None], rows[:-1]], axis=0)  # noqa: E731
        s1 = ys[sec] - level[None]
        s0 = before(ys[sec], u_start[sec]) - level[None]
        crossed = c["level_set"][None] & (s0 < 0) & (s1 >= 0)  # (B, n); a stopped lane's state stays put
        count = _cumsum(crossed.astype(jnp.int32))
        n_cross = count[-1]

        if K >= 2:  # crossings of (x_1, x_2) through the half-line x_2 = 0 < x_1, signed
            a1, b1 = ys[layout.actuators[0]], ys[layout.actuators[1]]
            a0, b0 = before(a1, u_start[layout.actuators[0]]), before(b1, u_start[layout.actuators[1]])
            frac = b0 / jnp.where(b0 != b1, b0 - b1, 1.0)
            through = ((b0 < 0) != (b1 < 0)) & (a0 + frac * (a1 - a0) > 0)
            wind_run = c["wind"][None] + _cumsum(jnp.where(through, jnp.where(b1 >= 0, 1, -1), 0).astype(jnp.int32))
        else:
            wind_run = jnp.broadcast_to(c["wind"][None], crossed.shape)
        at = lambda rows, idx: jnp.take_along_axis(rows, idx[None], axis=0)[0]  # noqa: E731
        slots = {name: [] for name in ("slot_y", "slot_t", "slot_w", "slot_amin", "slot_amax", "slot_vmin",
                                       "slot_vmax", "slot_swing", "slot_wind")}
        for r in range(R):
            idx = _first(count > r)  # the (r+1)-th crossing's step (0 if none)
            prev = jnp.maximum(idx - 1, 0)
            first = idx == 0
            u0 = tuple(jnp.where(first, u_start[k], at(us[k], prev)) for k in range(len(us)))
            u1 = tuple(at(us[k], idx) for k in range(len(us)))
            f0, f1 = rates(u0, params), rates(u1, params)
            if layout.adaptive:  # the crossing's own step, and when it ended
                step_h = at(c["buf_h"][0], idx)
                t_end = at(c["buf_t"][0], idx)
            else:
                step_h = dt
            a0, a1 = u0[sec] - level, u1[sec] - level
            theta = jnp.clip(a0 / jnp.where(a0 != a1, a0 - a1, 1.0), 0.0, 1.0)
            for _ in range(2):
                value = _hermite(u0[sec], u1[sec], f0[sec], f1[sec], step_h, theta) - level
                slope = _hermite_slope(u0[sec], u1[sec], f0[sec], f1[sec], step_h, theta)
                theta = jnp.clip(theta - value / jnp.where(slope == 0, 1.0, slope), 0.0, 1.0)
            y_cross = [_hermite(u0[k], u1[k], f0[k], f1[k], step_h, theta) for k in range(dim)]
            t_cross = t_end - (1.0 - theta) * step_h if layout.adaptive else (steps_start + idx + theta) * dt
            slots["slot_y"].append(jnp.stack(y_cross))
            slots["slot_t"].append(t_cross)
            slots["slot_w"].append(y_cross[layout.winding] if layout.winding is not None else t_cross)
            # the extremes of the interval this return closes, as the step wrote them
            for name in ("amin", "amax"):
                slots["slot_" + name].append(jnp.stack([at(rows, idx) for rows in c["buf_" + name]]) if K
                                             else jnp.zeros((0, idx.shape[0]), c["u"].dtype))
            slots["slot_swing"].append(jnp.stack([at(rows, idx) for rows in c["buf_swing"]]) if K
                                       else jnp.zeros((0, idx.shape[0]), jnp.int32))
            slots["slot_vmin"].append(at(c["buf_vmin"][0], idx))
            slots["slot_vmax"].append(at(c["buf_vmax"][0], idx))
            slots["slot_wind"].append(at(wind_run, idx))
        c = dict(c, **{name: jnp.stack(values) for name, values in slots.items()})
        c["n_slot"] = n_cross
        c["overflow"] = n_cross > R
        c["wind"] = wind_run[-1]
        c["emin"] = jnp.minimum(c["emin"], jnp.stack([jnp.min(rows, axis=0) for rows in ys]))
        c["emax"] = jnp.maximum(c["emax"], jnp.stack([jnp.max(rows, axis=0) for rows in ys]))
        return c

    # -- bookkeeping between blocks ----------------------------------------------

    positions = jnp.arange(layout.ring, dtype=jnp.int32)[:, None]  # (Lr, 1)

    def newest(ring, j, head):
        """The ring's entries j (J, n) returns back (1: the newest), per lane: the ring is
        circular, its newest entry at `head`."""
        index = jnp.broadcast_to(jnp.mod(head[None] - (j - 1), layout.ring), jnp.broadcast_shapes(j.shape, head.shape))
        extra = ring.ndim - 2
        return jnp.take_along_axis(ring, index.reshape(index.shape[:1] + (1,) * extra + index.shape[1:]), axis=0)

    def ages(head):
        """(Lr, n): how many returns back each position of the ring is (1: the newest).
        Reductions over a set of ages need no reordering: they mask positions."""
        return jnp.mod(head[None] - positions, layout.ring) + 1

    def distance(a, b):
        """max over coordinates of |a − b| on the cylinder; a, b (..., dim, n)."""
        parts = []
        for i in range(dim):
            d = a[..., i, :] - b[..., i, :]
            parts.append(jnp.abs(_wrap(d)) if i in layout.angles else jnp.abs(d))
        return functools.reduce(jnp.maximum, parts)

    def add_return(c, r):
        valid = (r < c["n_slot"]) & ~c["overflow"]
        count = c["count"]
        y_new = c["slot_y"][r]
        head = c["head"]
        # |r_new − r_{new−k}| for k = 1 … L: the distances at each position, then read in k order
        d = distance(c["ring_y"], y_new[None])  # (Lr, n)
        d = jnp.take_along_axis(d, jnp.mod(head[None] - (ks - 1), layout.ring), axis=0)  # (L, n)
        have = ks <= count[None]
        match = have & (d < tol)
        run = jnp.where(valid[None], jnp.where(match, c["run"] + 1, 0), c["run"])
        near = have & (d < knobs["divisor_tol"])
        run_div = jnp.where(valid[None], jnp.where(near, c["run_div"] + 1, 0), c["run_div"])
        counted = valid[None] & have
        gmax = jnp.where(counted, jnp.maximum(c["gmax"], d), c["gmax"])
        gcnt = c["gcnt"] + counted
        full = gcnt >= ks
        c = dict(c, run=run, run_div=run_div)
        c["ep_dmax"] = jnp.where(counted, jnp.maximum(c["ep_dmax"], d), c["ep_dmax"])
        c["ep_cnt"] = c["ep_cnt"] + counted
        c["gprev2"] = jnp.where(full, c["gprev"], c["gprev2"])
        c["gprev"] = jnp.where(full, gmax, c["gprev"])
        c["gmax"] = jnp.where(full, 0.0, gmax)
        c["gcnt"] = jnp.where(full, 0, gcnt)
        # the new return overwrites the oldest entry: one element per lane is written (a
        # shift register would rewrite the whole ring at every return)
        new_head = jnp.mod(head + 1, layout.ring)
        target = jnp.where(valid, new_head, layout.ring)  # beyond the ring: dropped
        lane = jnp.arange(head.shape[0])
        for name in ("y", "t", "w", "amin", "amax", "vmin", "vmax", "swing", "wind"):
            ring, slot = c["ring_" + name], c["slot_" + name][r]
            if ring.ndim == 2:
                c["ring_" + name] = ring.at[target, lane].set(slot, mode="drop")
            else:
                c["ring_" + name] = ring.at[target, :, lane].set(slot.T, mode="drop")
        c["head"] = jnp.where(valid, new_head, head)
        c["count"] = count + valid.astype(jnp.int32)
        return c

    def reset_returns(c, where):
        """Forget the returns of the lanes `where` (their ring is left as it is: nothing
        reads an entry older than `count`). A pass over the per-k counters, made only in
        a block where some lane needs it (the common case is none)."""
        # only the counters pass through the conditional: what it is handed is copied
        counters = {name: c[name] for name in _COUNTERS}
        counters = jax.lax.cond(jnp.any(where), lambda k: _forget(k, where), lambda k: dict(k), counters)
        return {**c, **counters}

    def _forget(counters, where):
        return {name: jnp.where(where, jnp.asarray(_COUNTERS[name], value.dtype), value)
                for name, value in counters.items()}

    def block_end(state):
        c, out, written, taken = state
        c = dict(c)
        c["u"] = jnp.stack(tuple(model.renormalise(c["u"])))
        busy = (c["traj"] >= 0)
        alive = busy & (c["status"] == Status.OK)
        # as many passes as the busiest lane made returns (most blocks: one or two of `slots`)
        c = jax.lax.fori_loop(0, jnp.minimum(jnp.max(c["n_slot"]), R), lambda r, c: add_return(c, r), c)
        c = reset_returns(c, c["overflow"])
        for name in _SLOTS:  # the block's returns are in the ring now: the next block finds its own
            del c[name]
        steps = c["steps"]
        y = c["u"][:dim]

        # periodic: the smallest settled k, reduced to a divisor. Besides 2k consecutive
        # matching pairs, the newest return must match the one J periods back, J periods
        # spanning an epoch (at least 2, as far as the ring reaches): a cycle still drifting
        # by δ a period (a slow decay) is J δ off, while round-off and interpolation jitter
        # stay what they are.
        head = c["head"]
        one = jnp.ones((1, 1), jnp.int32)  # "1 return back": the newest
        t_last = newest(c["ring_t"], one, head)  # (1, n)
        t_k = t_last - newest(c["ring_t"], ks + 1, head)  # (L, n) k returns' time
        periods = jnp.ceil((epoch_time if layout.adaptive else epoch_steps * dt) / jnp.where(t_k > 0, t_k, 1.0))
        back = (jnp.clip(periods, 2, jnp.maximum(L // ks, 1)) * ks + 1).astype(jnp.int32)  # (L, n)
        last = newest(c["ring_y"], one, head)  # (1, dim, n)
        drift = distance(newest(c["ring_y"], back, head), last)
        settled_k = (c["run"] >= 2 * ks) & (c["count"][None] >= back) & (drift < tol) & (t_k > 0)
        any_k = jnp.any(settled_k, axis=0)
        k = _first(settled_k) + 1  # (n,)
        strict = k
        divisors = jnp.asarray(layout.divides)[k - 1].T  # (L, n): d | k
        reduced = divisors & (c["run_div"] >= k[None])
        k = jnp.where(jnp.any(reduced, axis=0), _first(reduced) + 1, k)
        t_lane = c["t"] if layout.adaptive else steps * dt  # the lanes' time
        old_enough = t_lane >= knobs["min_time"] if layout.adaptive else steps >= min_steps
        # A settled lane first confirms its orbit for one more period with the zig-zag
        # filter's depth set from that period's own ranges (before, it was set from the
        # last epoch's, which a transient can have widened): q is counted then.
        ck, cs = c["confirm_k"], c["confirm_strict"]
        still = jnp.take_along_axis(c["run"], jnp.maximum(cs - 1, 0)[None], axis=0)[0] >= 2 * cs
        lost = c["confirm"] & ((c["count"] < c["confirm_from"]) | ~still)  # returns reset, or no longer repeating
        confirmed = alive & c["confirm"] & ~lost & (c["count"] >= c["confirm_at"])
        age = ages(head)  # (Lr, n)

        def ranges_over(first, last):
            """(K, n): each actuator's range over the intervals first … last back (newest = 1)."""
            inside = ((age >= first[None]) & (age <= jnp.minimum(last, L)[None]))[:, None]
            return (jnp.max(jnp.where(inside, c["ring_amax"], -jnp.inf), axis=0)
                    - jnp.min(jnp.where(inside, c["ring_amin"], jnp.inf), axis=0))

        period_ranges = ranges_over(jnp.ones_like(k), k)  # over the last period
        # a spiral into a fixpoint repeats its shrinking returns to the tolerance too: it is
        # not periodic while its swing is under SHRINK of what it was J periods earlier
        k_back = jnp.take_along_axis(back, (strict - 1)[None], axis=0)[0] - 1
        earlier = ranges_over(k_back - strict + 1, k_back)
        swing = jnp.max(period_ranges, axis=0)
        shrinking = swing < SHRINK * jnp.max(earlier, axis=0)
        # ... and its drift over J periods is small beside its swing too (a spiral's is not:
        # its returns close in on the centre as fast as its swing shrinks)
        small_drift = jnp.take_along_axis(drift, (strict - 1)[None], axis=0)[0] < RELATIVE_DRIFT * swing
        begin = alive & any_k & old_enough & ~c["confirm"] & ~lost & ~shrinking & small_drift
        c["delta"] = jnp.where(begin[None], knobs["hysteresis"] * period_ranges, c["delta"])
        c["confirm_k"] = jnp.where(begin, k, ck)
        c["confirm_strict"] = jnp.where(begin, strict, cs)
        c["confirm_at"] = jnp.where(begin, c["count"] + _counted_periods(k, L) * k + 1, c["confirm_at"])
        c["confirm_from"] = jnp.where(begin, c["count"], c["confirm_from"])
        c["confirm"] = (c["confirm"] & ~lost) | begin
        periodic = confirmed
        k = jnp.where(confirmed, ck, k)

        # fixpoint at an epoch's end: every coordinate still within settle_tol over it
        if layout.adaptive:  # the first block end after each multiple of the epoch
            epoch_end = alive & (t_lane >= (c["epochs"] + 1) * epoch_time)
            c["epochs"] = c["epochs"] + epoch_end
        else:
            epoch_end = alive & (steps > 0) & (jnp.mod(steps, epoch_steps) == 0)
        extent = jnp.max(c["emax"] - c["emin"], axis=0)
        fixpoint = epoch_end & (extent < tol) & old_enough & ~periodic

        spent = t_lane >= knobs["max_time"] if layout.adaptive else steps >= max_steps
        out_of_time = alive & spent & ~periodic & ~fixpoint
        stopped = busy & (c["status"] != Status.OK)
        done = periodic | fixpoint | out_of_time | stopped

        # the record of a lane that is done
        last = last[0]  # (dim, n)
        t_now, t_then = t_last[0], newest(c["ring_t"], k[None] + 1, head)[0]
        w_now, w_then = newest(c["ring_w"], one, head)[0], newest(c["ring_w"], k[None] + 1, head)[0]
        within = age <= k[None]  # (Lr, n): the k intervals of the last period (k ≤ L)
        amin = jnp.min(jnp.where(within[:, None], c["ring_amin"], jnp.inf), axis=0)
        amax = jnp.max(jnp.where(within[:, None], c["ring_amax"], -jnp.inf), axis=0)
        vmin = jnp.min(jnp.where(within, c["ring_vmin"], jnp.inf), axis=0)
        vmax = jnp.max(jnp.where(within, c["ring_vmax"], -jnp.inf), axis=0)
        n_p = _counted_periods(k, L)
        back = (n_p * k + 1)[None]
        swings = newest(c["ring_swing"], one, head)[0] - newest(c["ring_swing"], back, head)[0]  # (K, n)
        winds = (newest(c["ring_wind"], one, head)[0] - newest(c["ring_wind"], back, head)[0]) // n_p
        ranges = amax - amin  # (K, n)
        p = jnp.round((w_now - w_then) / (2 * math.pi)).astype(jnp.int32) if layout.winding is not None \
            else jnp.zeros_like(k)
        widest = _argmax(ranges)
        swing_q = jnp.round(jnp.take_along_axis(swings, widest[None], axis=0)[0] / (2 * n_p)).astype(jnp.int32)
        q = jnp.where(p != 0, jnp.abs(winds), swing_q) if K >= 2 else swing_q
        changes = (vmax > VELOCITY_TOL) & (vmin < -VELOCITY_TOL) if layout.rolls else jnp.zeros_like(periodic)
        # settled: the period's last two groups of return pairs; unsettled: the best k's two
        # last epochs (a torus recurs about as badly in both, a slow cycle better in the later)
        both = jnp.isfinite(c["ep_early"])
        best = jnp.where(jnp.any(both, axis=0), _argmin(jnp.where(both, c["ep_late"], jnp.inf)), _argmin(c["ep_late"]))
        err = jnp.where(periodic, jnp.take_along_axis(c["gprev"], (k - 1)[None], axis=0)[0],
                        jnp.take_along_axis(c["ep_late"], best[None], axis=0)[0])
        err_early = jnp.where(periodic, jnp.take_along_axis(c["gprev2"], (k - 1)[None], axis=0)[0],
                              jnp.take_along_axis(c["ep_early"], best[None], axis=0)[0])
        t_then_mean = jnp.where(c["prev_start_t"] < c["ep_start_t"], c["prev_start_t"], c["ep_start_t"])
        start_state = jnp.where(c["prev_start_t"] < c["ep_start_t"], c["prev_start"], c["ep_start"])
        elapsed = t_lane - t_then_mean
        if layout.rolls:
            wvel = model.mean_velocity(start_state.T, y.T, jnp.where(elapsed > 0, elapsed, 1.0), c["params"])
        else:
            wvel = jnp.zeros_like(elapsed)
        record = dict(
            kind=jnp.where(periodic, PERIODIC, jnp.where(fixpoint, FIXPOINT, UNSETTLED)).astype(jnp.int32),
            status=c["status"].astype(jnp.int32), k_returns=jnp.where(periodic, k, 0), p=jnp.where(periodic, p, 0),
            q=jnp.where(periodic, q, 0), v_changes_sign=(periodic & changes).astype(jnp.int32),
            period=jnp.where(periodic, t_now - t_then, 0.0),
            amplitude=jnp.where(periodic, 0.5 * jnp.max(ranges, axis=0),
                                jnp.where(fixpoint, 0.0, 0.5 * jnp.max(c["prev_range"], axis=0))),
            return_error=jnp.where(fixpoint, 0.0, err), return_error_early=jnp.where(fixpoint, 0.0, err_early),
            window_velocity=wvel, time=t_lane, state=jnp.where(periodic[None], last, y), traj=c["traj"],
        )
        position = written + _cumsum(done.astype(jnp.int32)) - 1
        target = jnp.where(done, position, out["traj"].shape[0])  # beyond the buffer: dropped
        out = {name: (value.at[..., target].set(record[name], mode="drop")) for name, value in out.items()}
        written = written + jnp.sum(done, dtype=jnp.int32)

        # an epoch's end: ranges for the zig-zag filter and the section level, the next epoch
        ranges_epoch = jnp.stack([c["emax"][i] - c["emin"][i] for i in layout.actuators])
        c["prev_range"] = jnp.where(epoch_end[None], ranges_epoch, c["prev_range"])
        c["delta"] = jnp.where(c["confirm"][None], c["delta"], knobs["hysteresis"] * jnp.where(
            c["prev_seen"][None] | epoch_end[None], c["prev_range"],
            jnp.stack([c["emax"][i] - c["emin"][i] for i in layout.actuators])))
        sec = layout.section
        lo = jnp.where(c["prev_seen"], jnp.minimum(c["prev_sec"][0], c["emin"][sec]), c["emin"][sec])
        hi = jnp.where(c["prev_seen"], jnp.maximum(c["prev_sec"][1], c["emax"][sec]), c["emax"][sec])
        fixed = model.section_level(c["params"])
        if fixed is None:
            mid = 0.5 * (lo + hi)
            moved = jnp.abs(mid - c["level"]) > LEVEL_SLACK * (hi - lo)
            relevel = alive & (~c["level_set"] | moved)
            c["level"] = jnp.where(relevel, mid, c["level"])
            # a lane whose level is set for the first time has made no return yet (a return
            # needs the level): its counters are a fresh lane's already
            c = reset_returns(c, relevel & c["level_set"])
            c["level_set"] = c["level_set"] | relevel
        else:
            c["level"] = jnp.broadcast_to(jnp.asarray(fixed, dtype=c["level"].dtype), c["level"].shape)
            c["level_set"] = jnp.ones_like(c["level_set"])
        c["prev_sec"] = jnp.where(epoch_end[None], jnp.stack([c["emin"][sec], c["emax"][sec]]), c["prev_sec"])
        c["ep_early"] = jnp.where(epoch_end[None], c["ep_late"], c["ep_early"])
        c["ep_late"] = jnp.where(epoch_end[None], jnp.where(c["ep_cnt"] > 0, c["ep_dmax"], jnp.inf), c["ep_late"])
        c["ep_dmax"] = jnp.where(epoch_end[None], 0.0, c["ep_dmax"])
        c["ep_cnt"] = jnp.where(epoch_end[None], 0, c["ep_cnt"])
        c["prev_seen"] = c["prev_seen"] | epoch_end
        c["prev_start"] = jnp.where(epoch_end[None], c["ep_start"], c["prev_start"])
        c["prev_start_t"] = jnp.where(epoch_end, c["ep_start_t"], c["prev_start_t"])
        c["ep_start"] = jnp.where(epoch_end[None], y, c["ep_start"])
        c["ep_start_t"] = jnp.where(epoch_end, t_lane, c["ep_start_t"])
        c["emin"] = jnp.where(epoch_end[None], y, c["emin"])
        c["emax"] = jnp.where(epoch_end[None], y, c["emax"])

        # refill: a lane that is done (or idle) takes the next initial condition
        want = done | ~busy
        order = _cumsum(want.astype(jnp.int32)) - 1
        source = taken + order
        take = want & (source < n_queue)
        source = jnp.where(take, source, 0)
        y0 = queue_y[:, source]
        fresh = _fresh_lanes(layout, y0.shape[1], c["params"], y0.dtype)
        u0 = model.to_integration(y0)
        lane_params = jax.tree_util.tree_map(lambda q, old: jnp.where(take, q[source], old), queue_params,
                                             c["params"])
        fresh.update(u=u0, traj=queue_index[source], params=lane_params,
                     emin=y0, emax=y0, ep_start=y0, prev_start=y0)
        xs0 = jnp.stack([y0[i] for i in layout.actuators])
        v0 = velocity(tuple(y0), lane_params)
        fresh.update(amin=xs0, amax=xs0, vmin=v0, vmax=v0, zext=xs0, zlow=xs0, zhigh=xs0)
        if layout.adaptive:
            fresh["h"] = jnp.full_like(fresh["h"], jnp.minimum(knobs["first_step"], max_step))
        if fixed is not None:
            fresh["level"] = jnp.broadcast_to(jnp.asarray(fixed, dtype=y0.dtype), (y0.shape[1],))
            fresh["level_set"] = jnp.ones((y0.shape[1],), bool)
        # the rings stay: a fresh lane's count is 0, and nothing reads an entry older than it
        fresh = {name: value for name, value in fresh.items() if not name.startswith("ring_")
                 and name not in layout.buffer}
        c.update(jax.tree_util.tree_map(
            lambda f, o: jnp.where(take.reshape((1,) * (o.ndim - 1) + (-1,)), f, o), fresh,
            {name: c[name] for name in fresh}))
        idle = want & ~take
        c["traj"] = jnp.where(idle, -1, c["traj"])
        return c, out, written, taken + jnp.sum(take, dtype=jnp.int32)

    def cond(state):
        c, _, _, taken = state
        busy = jnp.sum(c["traj"] >= 0)
        return (taken < n_queue) | (busy >= jnp.maximum(stop_below, 1))

    def body(state):
        c, out, written, taken = state
        # Only what a step changes travels through the steps' loop: the rings and the
        # per-k counters would be copied at every step.
        n = c["traj"].shape[0]
        cold = {name: value for name, value in c.items() if name not in layout.hot + _HOT_ROWS + layout.buffer}
        hot = {name: c[name] for name in layout.hot + layout.buffer}
        hot.update({name: tuple(c[name].reshape(-1, n)) for name in _HOT_ROWS})
        if layout.adaptive and s.tableau.fsal:
            # the rates at the block's first state (renormalised, or a lane's new start): one
            # evaluation a block, after which each accepted step hands its last stage on
            hot["k1"] = rates(hot["u"], c["params"])
        hot = jax.lax.fori_loop(0, s.block, lambda i, h: step(i, h, cold), hot)
        hot.pop("k1", None)
        buffers = {name: hot.pop(name) for name in layout.buffer}
        for name in _HOT_ROWS:  # back to the carry's arrays (K = 0: an empty tuple, an empty array)
            hot[name] = jnp.stack(hot[name]).reshape(c[name].shape) if hot[name] else c[name]
        after = crossings({**cold, **hot, **buffers}, c["u"], c["steps"])
        return block_end((after, out, written, taken))

    zero = jnp.zeros((), jnp.int32)
    state = jax.lax.while_loop(cond, body, (carry, out, zero, zero))
    return state


# -- the driver: queue chunks, record buffers, shrinking lanes --------------------

MIN_LANES = 64  # below this, idle lanes cost less than compiling a smaller loop
#: a loop of fewer lanes keeps them to the end: the tail in a quarter as many saved less than
#: compiling that loop costs (quick.yaml's 128 lanes: 59.5 s with an empty compilation cache
#: against 67.9 s moving into 64, and 35.7 against 37.2 s warm; docs/performance.md)
SHRINK_FROM = 256
GENERATIONS = 8  # trajectories a lane runs one after the other, at least (where the batch allows)


def _mesh(n_devices: int):
    """The host devices the sharded loop splits its lanes over."""
    return jax.sharding.Mesh(np.array(host_devices()[:n_devices]), ("batch",))


def _lanes_last(tree):
    """Each leaf's partition: its last axis (the lanes) split over the mesh's devices."""
    return jax.tree_util.tree_map(lambda leaf: jax.sharding.PartitionSpec(*([None] * (np.ndim(leaf) - 1)), "batch"),
                                  tree)


@functools.lru_cache(maxsize=16)
def _compiled(model: AbstractModel, settings: StreamSettings, n_devices: int):
    layout = _Layout(model, settings)
    kernel = functools.partial(_kernel, layout)
    if n_devices == 1:
        def one(carry, qy, qp, qi, nq, out, stop, knobs):
            c, o, w, t = kernel(carry, qy, qp, qi, nq[0], out, stop, knobs)
            return c, o, w[None], t[None]
        return jax.jit(one, donate_argnums=(0, 5))

    mesh = _mesh(n_devices)

    def run(carry, qy, qp, qi, nq, out, stop, knobs):
        def local(carry, qy, qp, qi, nq, out, stop, knobs):
            c, o, w, t = kernel(carry, qy, qp, qi, nq[0], out, stop, knobs)
            return c, o, w[None], t[None]

        batch, scalar = jax.sharding.PartitionSpec("batch"), jax.sharding.PartitionSpec()
        specs = (_lanes_last(carry), _lanes_last(qy), _lanes_last(qp), batch, batch, _lanes_last(out), scalar,
                 jax.tree_util.tree_map(lambda _: scalar, knobs))
        mapped = jax.shard_map(local, mesh=mesh, in_specs=specs,
                               out_specs=(_lanes_last(carry), _lanes_last(out), batch, batch), check_vma=False)
        return mapped(carry, qy, qp, qi, nq, out, stop, knobs)

    return jax.jit(run, donate_argnums=(0, 5))


def _on_devices(tree, n_devices: int):
    """`tree` (leaves with the lanes last) laid out over the host devices as the sharded loop
    returns its carry. The loop is called with the carry it returned and, after a refill or
    a shrink, with one built in numpy: jit compiles those two input layouts apart, so every
    call is given the loop's own."""
    if n_devices == 1:
        return tree
    mesh = _mesh(n_devices)
    return jax.tree_util.tree_map(lambda leaf, spec: jax.device_put(leaf, jax.sharding.NamedSharding(mesh, spec)),
                                  tree, _lanes_last(tree))


def _stacked(per_device: list, axis=-1):
    return jax.tree_util.tree_map(lambda *leaves: np.concatenate(leaves, axis=axis), *per_device)


def _split_lanes(tree, n_devices: int):
    return [jax.tree_util.tree_map(lambda leaf: np.array_split(leaf, n_devices, axis=-1)[d], tree)
            for d in range(n_devices)]


def stream_search(model: AbstractModel, params, y0: np.ndarray, settings: StreamSettings,
                  progress=None) -> Records:
    """Records of the states y0 (n, dim) under `params` (one point, or leaves
    broadcastable to (n,)). `progress(done, n)`, if given, after every compiled call."""
    y0 = np.asarray(y0, dtype=float)
    n = len(y0)
    dtype = np.float64
    flat = params.broadcast((n,), dtype)
    devices = host_devices()
    n_dev = max(1, min(len(devices), n // MIN_LANES))
    per_device = -(-n // n_dev)
    # lanes enough for GENERATIONS trajectories each: with fewer, the last generation's
    # stragglers keep most lanes idle (a vmapped loop's wait, in small)
    lanes = min(settings.lanes, max(MIN_LANES, 1 << max(0, (-(-per_device // GENERATIONS) - 1).bit_length())))
    chunk = min(settings.queue_chunk, max(MIN_LANES, 1 << max(0, (per_device - 1).bit_length())))
    knobs = settings.knobs()
    layout = _Layout(model, settings)
    result = {name: np.zeros(n, _RECORD_INT_TYPES.get(name, np.int32)) for name in _RECORD_INTS}
    result.update({name: np.zeros(n, dtype) for name in _RECORD_FLOATS})
    result["state"] = np.zeros((n, model.dim), dtype)
    seen = np.zeros(n, dtype=bool)

    def fresh_carry(lanes_per_device):
        one = jax.device_get(_fresh_lanes(layout, lanes_per_device, flat, dtype))
        return _stacked([one] * n_dev)

    def buffer(lanes_per_device):
        one = jax.device_get(_records_buffer(layout, chunk + lanes_per_device, dtype))
        return _stacked([one] * n_dev)

    def collect(out, written):
        parts = _split_lanes(out, n_dev)
        for d in range(n_dev):
            m = int(written[d])
            traj = parts[d]["traj"][:m]
            for name in _RECORD_INTS + _RECORD_FLOATS:
                result[name][traj] = parts[d][name][:m]
            result["state"][traj] = parts[d]["state"][:, :m].T
            seen[traj] = True

    def queue(start):
        """The next chunk of initial conditions, split over the devices (each padded to `chunk`)."""
        qy, qp, qi, nq = [], [], [], []
        stop = min(n, start + chunk * n_dev)
        shares = np.array_split(np.arange(start, stop), n_dev)
        for share in shares:
            take = np.concatenate([share, np.zeros(chunk - len(share), dtype=int)]).astype(int) if len(share) \
                else np.zeros(chunk, dtype=int)
            qy.append(y0[take].T)
            qp.append(jax.tree_util.tree_map(lambda leaf: np.asarray(leaf)[take], flat))
            qi.append(take.astype(np.int32))
            nq.append(len(share))
        return (np.concatenate(qy, axis=1), _stacked(qp), np.concatenate(qi), np.asarray(nq, np.int32)), stop

    run = _compiled(model, settings._shape(lanes), n_dev)
    carry = _on_devices(fresh_carry(lanes), n_dev)
    start = 0
    empty = None
    while start < n:
        q, start = queue(start)
        empty = q
        carry, out, written, _ = run(carry, *q, buffer(lanes), np.int32(lanes + 1), knobs)
        collect(jax.device_get(out), jax.device_get(written))
        if progress is not None:
            progress(int(seen.sum()), n)
    # drain: no more initial conditions; shrink the lanes as they empty
    no_queue = (empty[0], empty[1], empty[2], np.zeros(n_dev, np.int32))
    while True:
        stop_below = lanes // 4 if lanes >= SHRINK_FROM else 0
        carry, out, written, _ = run(carry, *no_queue, buffer(lanes), np.int32(stop_below), knobs)
        collect(jax.device_get(out), jax.device_get(written))
        if progress is not None:
            progress(int(seen.sum()), n)
        carry = jax.tree_util.tree_map(np.asarray, jax.device_get(carry))
        busy = np.nonzero(carry["traj"] >= 0)[0]
        if not busy.size:
            break
        lanes = max(MIN_LANES, lanes // 4)
        # the busy lanes spread over the devices, the rest idle
        position = (np.arange(busy.size) % n_dev) * lanes + np.arange(busy.size) // n_dev
        small = fresh_carry(lanes)

        def place(f, old):
            f = np.array(f)
            f[..., position] = old[..., busy]
            return f

        carry = _on_devices(jax.tree_util.tree_map(place, small, carry), n_dev)
        run = _compiled(model, settings._shape(lanes), n_dev)
    if not seen.all():
        raise RuntimeError(f"stream_search: {int((~seen).sum())} of {n} initial conditions got no record")
    return Records(**result)
