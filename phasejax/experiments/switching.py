"""The direction-switching experiment: one parameter step at chosen times.

From a state `y0` the system first runs `settle` seconds at the parameters
`before` (so that it sits on its starting attractor, e.g. the stationary
back-and-forth cycle at a = 1.9, ε = 0.017), then each run stays at `before`
for its own `t_switch` more seconds (measured from the end of the settling),
steps to `after`, and runs until it settles. All runs share the trajectory up
to their switch; they differ only in when the step comes. docs/switching.md
has the model's answer at the paper's protocol.

The runs are one batch of schedules (`phasejax.protocols`): each run is
integrated under its schedule up to the latest switch, and from there every
run is at `after` and the attractor search (`phasejax.attractors.mapping`)
takes it on until it settles and names where it went (label, direction,
⟨v_b⟩).

The *phase* of a run is where on the starting cycle it was switched:
(t − t_ref) / T mod 1, with T the starting cycle's period and t_ref the time
of its largest v_b in the first period after the settling (a point every
periodic v_b has once per period, unlike a zero crossing).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..attractors.kinds import Kind
from ..attractors.mapping import MappingOptions, map_initial_conditions
from ..flow import Solver, Status, integrate
from ..errors import ParameterError, check_value
from ..models import AbstractModel, AbstractParams
from ..protocols import integrate_schedule


@dataclasses.dataclass
class SwitchRun:
    t_switch: float
    kind: Kind
    label: str | None
    direction: int
    mean_velocity: float | None
    phase: float | None = None

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclasses.dataclass
class StartingMode:
    """Where the settling went: the attractor the runs start on."""

    kind: Kind
    label: str | None
    period: float | None
    mean_velocity: float | None
    t_ref: float | None  # time (from the start of the settling) of the cycle's largest v_b, the phase origin


@dataclasses.dataclass
class SwitchResult:
    runs: list[SwitchRun]
    start: StartingMode
    settle: float
    before: dict
    after: dict
    trace_t: np.ndarray | None = None  # time since the end of the settling (s)
    trace_v: np.ndarray | None = None  # (n_runs, n_t) v_b of each run (m/s)

    def as_dict(self) -> dict:
        return {"settle": self.settle, "before": self.before, "after": self.after,
                "start": dataclasses.asdict(self.start), "runs": [r.as_dict() for r in self.runs]}


def switching_experiment(model: AbstractModel, params: AbstractParams, y0, before: dict, after: dict, t_switch,
                         *, settle: float = 300.0, with_phase: bool = False, trace: float | None = None,
                         save_dt: float = 0.05, options: MappingOptions = MappingOptions()) -> SwitchResult:
    """Run the switching protocol for every time in `t_switch` (s after the settling).

    `params` are the base parameters, `before` / `after` the values that
    change ({"eps": 0.017} / {"eps": 0.02}). `with_phase` adds each run's
    phase on the starting cycle (which must then be periodic). With the
    fixed-step RK4 engine (the default) the switches fall on its step grid:
    each t_switch is rounded to a multiple of dt from the start (0.01 s), and
    the runs report the rounded times. `trace`: also
    record v_b of every run from the end of the settling to `trace` seconds
    after the latest switch (for the paper's figure; needs `settle` > 0).
    """
    t_switch = np.atleast_1d(np.asarray(t_switch, dtype=float))
    if t_switch.ndim != 1 or not np.all(np.isfinite(t_switch)) or np.any(t_switch < 0):
        raise ParameterError("t_switch", t_switch.tolist(), "finite times >= 0 (s after the settling)")
    check_value("settle", settle, ">=0")
    solver = options.solver
    if not solver.adaptive:  # the schedule runs on the RK4 step grid: report the times it used
        t_switch = np.round(solver.dt * np.round((settle + t_switch) / solver.dt) - settle, 9)
    y0 = np.asarray(y0, dtype=float)
    p_before, p_after = params.replace(**before).validate(), params.replace(**after).validate()

    settled = integrate(model, p_before, y0, settle).final_state if settle > 0 else y0
    start = _starting_mode(model, p_before, settled, settle, with_phase, options)

    t_last = settle + float(t_switch.max())
    schedules = [[(0.0, before), (settle + t, after)] for t in t_switch]
    trace_t = trace_v = None
    if trace is not None and settle > 0:
        t1 = t_last + trace
        res = integrate_schedule(model, params, schedules, y0, t1, window=t1 - settle, save_dt=save_dt,
                                 solver=solver)
        trace_t, trace_v = res.window_t - settle, np.asarray(model.velocity(res.window, p_after))
    if t_last > 0:
        at_last = integrate_schedule(model, params, schedules, y0, t_last, solver=solver)
        states, status = at_last.final_state, at_last.status
    else:  # no settling and every switch at once: the runs start at `after` from y0
        states, status = np.broadcast_to(y0, (len(t_switch), model.dim)), np.zeros(len(t_switch), np.int8)

    mapped = map_initial_conditions(model, p_after, np.asarray(states), options)
    runs = []
    for t, outcome, st in zip(t_switch, mapped.outcomes, status):
        if st != Status.OK:
            runs.append(SwitchRun(float(t), Kind.DIVERGED, None, 0, None))
            continue
        f = outcome.features
        v = float(f.mean_velocity) if outcome.kind.is_attractor and model.rolls else None
        phase = None
        if with_phase and start.period:
            phase = float(np.mod((settle + t - start.t_ref) / start.period, 1.0))
            phase = 0.0 if phase >= 1.0 else phase  # mod can round up to 1.0
        runs.append(SwitchRun(float(t), outcome.kind, outcome.label, int(outcome.direction), v, phase))
    return SwitchResult(runs, start, settle, dict(before), dict(after), trace_t, trace_v)


def _starting_mode(model, p_before, settled, settle, with_phase, options) -> StartingMode:
    """The attractor at `before` that the settled state is on, and its phase origin."""
    outcome = map_initial_conditions(model, p_before, settled[None], options).outcomes[0]
    f = outcome.features
    period = float(f.period) if outcome.p is not None and f.period > 0 else None
    v = float(f.mean_velocity) if model.rolls and outcome.kind.is_attractor else None
    if with_phase and period is None:
        raise ParameterError("y0", settled.tolist(),
                             f"a start that settles on a periodic orbit at the parameters before the switch "
                             f"(it went to {outcome.kind}); the phase needs a period")
    t_ref = None
    if period is not None:
        # one period right after the settling, finely sampled: the time of the largest v_b
        fine = Solver(method="dopri8", rtol=1e-10, atol=1e-10)
        res = integrate(model, p_before, settled, period, window=period, save_dt=min(0.01, period / 200),
                        solver=fine)
        v_b = np.asarray(model.velocity(res.window, p_before))
        j = int(np.argmax(v_b))
        offset = res.window_t[j]
        if 0 < j < len(v_b) - 1:  # parabola through the three samples around the maximum
            a, b, c = v_b[j - 1], v_b[j], v_b[j + 1]
            denom = a - 2 * b + c
            if denom != 0:
                offset += 0.5 * (a - c) / denom * (res.window_t[1] - res.window_t[0])
        t_ref = settle + float(offset)
    return StartingMode(outcome.kind, outcome.label, period, v, t_ref)


__all__ = ["SwitchResult", "SwitchRun", "StartingMode", "switching_experiment"]
