"""The streaming search with fixed RK4 steps against its embedded pair (Dopri5, a step per
lane), side by side in one process.

For each model the same initial conditions run through `stream.stream_search` with
each engine, the runs interleaved (A, B, A, B, ...: the machine's speed drifts) after
one compiling run each; cost is process CPU time (both host devices' threads), and
printed are trajectories per CPU-second from the median of `--repeats` runs. Agreement
with the fixed-step search, trajectory by trajectory: the same record kind and status,
the same p:q where both settled periodic, and there the largest difference of the
period and of the orbit's mean velocity (relative), and how often the number of section
returns a period, k, is the same (the section's level is the midpoint of a lane's recent
range, which can put two or three returns in one period of a 1:3 orbit, with either
engine). For the pendulum also the rotation's period against its certified value.

    python scripts/stream_engines.py [--models pendulum,barrel1] [--n 2048] [--repeats 3] [--tols 1e-6,1e-8]
        [--block 32] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import statistics
import time

import numpy as np

from phasejax.attractors import MappingOptions, stream
from phasejax.attractors.detect import orbit_mean_velocity
from phasejax.attractors.sampling import default_box, sample_box
from phasejax.flow import RungeKutta, Solver
from phasejax.models import get_model
from phasejax.models.loading import load_model

ROOT = pathlib.Path(__file__).resolve().parents[1]
#: the pendulum's rotation, certified by Newton on the flow map (docs/performance.md, "pyBasin's pendulum")
ROTATION_PERIOD = 1.257644
#: name: (model, parameters, RK4's step, the search's window, the pair's tolerances rtol = atol)
MODELS = {
    "pendulum": (lambda: load_model(str(ROOT / "examples/torqued_pendulum.py") + ":TorquedPendulum"), {}, 0.05,
                 40.0, (1e-4, 1e-6)),
    "barrel1": (lambda: get_model("barrel1"), {"a": 1.9, "eps": 0.25}, 0.01, 50.0, (1e-6, 1e-8)),
}


def agreement(model, params, fixed, other) -> dict:
    """How `other`'s records agree with the fixed-step search's `fixed`."""
    same_kind = (fixed.kind == other.kind) & (fixed.status == other.status)
    periodic = (fixed.kind == stream.PERIODIC) & (other.kind == stream.PERIODIC)
    same_mode = periodic & (fixed.p == other.p) & (fixed.q == other.q)
    both = max(1, periodic.sum())
    out = {"same_kind_and_status": round(float(same_kind.mean()), 4),
           "same_p_q_where_both_periodic": round(float(same_mode.sum() / both), 4),
           "same_k_where_both_periodic": round(float((periodic & (fixed.k_returns == other.k_returns)).sum() / both),
                                               4)}
    rows = np.nonzero(same_mode)[0]
    if rows.size:
        out["period_max_difference_s"] = float(np.max(np.abs(fixed.period[rows] - other.period[rows])))
        if model.rolls:
            take = params.broadcast((len(fixed.kind),)).take(rows)
            v = [orbit_mean_velocity(model, take, r.state[rows], r.p[rows], r.period[rows]) for r in (fixed, other)]
            scale = np.maximum(np.abs(v[0]), 1e-12)
            out["mean_velocity_max_relative_difference"] = float(np.max(np.abs(v[0] - v[1]) / scale))
    return out


def summary(records) -> dict:
    kinds = {name: int(np.sum(records.kind == code)) for name, code in
             (("unsettled", stream.UNSETTLED), ("fixpoint", stream.FIXPOINT), ("periodic", stream.PERIODIC))}
    return {"kinds": kinds, "not_ok": int(np.sum(records.status != 0)),
            "mean_time_s": round(float(records.time.mean()), 1)}


def measure(name: str, n: int, repeats: int, max_time: float, tols=None, block: int | None = None) -> dict:
    make, fixed_params, dt, window, default_tols = MODELS[name]
    tols = default_tols if tols is None else tols
    model = make()
    params = model.default_params().replace(**fixed_params) if fixed_params else model.default_params()
    y0 = sample_box(model, default_box(model, params), n, 5)
    engines = {"rk4": RungeKutta(dt=dt)}
    engines.update({f"dopri5 {tol:g}": Solver("dopri5", rtol=tol, atol=tol, dt=dt) for tol in tols})
    settings = {key: MappingOptions(t_transient=10.0, window=window, max_time=max_time, solver=engine).stream()
                for key, engine in engines.items()}
    if block is not None:  # the pair's blocks: `block` steps of at most 2 s / block
        settings.update({key: dataclasses.replace(s, block=block) for key, s in settings.items() if key != "rk4"})
    records = {key: stream.stream_search(model, params, y0, s) for key, s in settings.items()}  # compiles
    times = {key: [] for key in settings}
    for _ in range(repeats):
        for key, s in settings.items():
            start = time.process_time()
            stream.stream_search(model, params, y0, s)
            times[key].append(time.process_time() - start)
    out = {"model": name, "params": fixed_params, "n": n, "max_time": max_time, "window": window, "engines": {}}
    for key, engine in engines.items():
        cpu = statistics.median(times[key])
        described = {"dt": dt, "block": settings[key].block} if key == "rk4" else {
            "rtol": engine.controller.rtol, "atol": engine.controller.atol, "first_step": dt,
            "max_step": settings[key].largest_step, "block": settings[key].block}
        out["engines"][key] = dict(described, cpu_s=round(cpu, 2), trajectories_per_cpu_s=round(n / cpu, 1),
                                   speed_over_rk4=round(statistics.median(times["rk4"]) / cpu, 3),
                                   **summary(records[key]))
        if key != "rk4":
            out["engines"][key]["agreement_with_rk4"] = agreement(model, params, records["rk4"], records[key])
    if name == "pendulum":
        for key, r in records.items():
            rot = (r.kind == stream.PERIODIC) & (r.p != 0)
            out["engines"][key]["rotation_period_max_error_s"] = float(np.max(np.abs(r.period[rot] - ROTATION_PERIOD)))
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", default="pendulum,barrel1")
    parser.add_argument("--n", type=int, default=2048)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--max-time", type=float, default=400.0)
    parser.add_argument("--tols", default=None, help="the pair's rtol = atol, comma-separated (default: per model)")
    parser.add_argument("--block", type=int, default=None,
                        help="the pair's steps a block (default: the search's, mapping.ADAPTIVE_BLOCK)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    tols = None if args.tols is None else [float(t) for t in args.tols.split(",")]
    results = [measure(name, args.n, args.repeats, args.max_time, tols, args.block) for name in args.models.split(",")]
    if args.json:
        print(json.dumps(results, indent=1))
        return
    print("| model | engine | trajectories / CPU-s | × RK4 | fixpoint / periodic / unsettled | same kind | "
          "same p:q | same k | period Δ max (s) | ⟨v⟩ Δ max (rel) | rotation period error (s) |")
    print("| --- | --- | ---: | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for r in results:
        for key, e in r["engines"].items():
            k = e["kinds"]
            what = f"RK4 dt = {e['dt']}" if key == "rk4" else f"Dopri5 rtol = atol = {e['rtol']:g}"
            a = e.get("agreement_with_rk4")
            cells = ["-"] * 5 if a is None else [
                f"{a['same_kind_and_status']:.4f}", f"{a['same_p_q_where_both_periodic']:.4f}",
                f"{a['same_k_where_both_periodic']:.4f}", f"{a.get('period_max_difference_s', float('nan')):.1e}",
                f"{a.get('mean_velocity_max_relative_difference', float('nan')):.1e}"]
            rotation = e.get("rotation_period_max_error_s")
            cells.append("-" if rotation is None else f"{rotation:.1e}")
            print(f"| {r['model']} | {what} | {e['trajectories_per_cpu_s']:.0f} | {e['speed_over_rk4']:.2f} | "
                  f"{k['fixpoint']} / {k['periodic']} / {k['unsettled']} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
