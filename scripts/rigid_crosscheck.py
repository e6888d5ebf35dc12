"""Run the reduced model's stable cycles in the 3-D engine (docs/rigid.md, "The modes in MuJoCo").

At a = 1.9 and each ε of `EPS` the attractor catalogue (as `phasejax attractors`
at its defaults: 256 starts, seed 0, every cycle certified by Newton) gives
the one-rod barrel's stable cycles; at ε = 0.25 all of them, elsewhere the
rolling 1:1 and 1:3 (the + twin of each mirror pair). For each cycle:

- from the reduced orbit, sampled over one period: the friction it needs to
  roll without slipping, max |F_t|/N, and the smallest normal force
  (`phasejax.rigid.required_friction`);
- from a state on it kicked by `KICK` (φ' and x' each + 0.05), 300 s in MuJoCo
  (`RigidBarrel`, default options: μ = 2) and in the reduced ODE (tsit5 at
  1e-8, as `phasejax simulate`), ⟨v_b⟩ over the last whole periods of the
  cycle within 100 s, the MuJoCo run's slip, time in the air and at the end
  stops. "persists" means the MuJoCo run's ⟨v_b⟩ is within 0.01 m/s of the
  cycle's and the barrel never left the ground nor a ball its rod's range;
- where the cycle needs more friction than μ = 2, the MuJoCo run again at
  μ = 1.5 × what it needs (not where the normal force reaches 0: the barrel
  then leaves the ground whatever the friction).

Then, in the reduced model only, where the ground stops holding it: from the
states on the 1:1, 1:3 and 0:1 cycles at ε = 0.25, 300 s at each ε of
`SCAN_EPS` (one batch), and over the last 10 s the smallest normal force and
the friction needed, with the trajectory's ⟨v_b⟩ over those 10 s to tell
whether it stayed on its mode.

Writes docs/figures/rigid_crosscheck.json (``--out DIR`` elsewhere). Run from
the repository's root: ``python scripts/rigid_crosscheck.py`` (the time it
took is in the JSON, with the machine's load average). ``--part slow``,
``switch``, ``two_rod``, ``kicks``, ``kicks_eps1.5``, ``kicks_eps1.263``,
``kicks_eps0.76``, ``kicks_eps0.92``, ``kicks_eps1.009``, ``kicks_eps1.122``,
``kicks_eps1.37``, ``small``, ``hop``, ``rod_mass``, ``ball_radius`` run the
paper's other claims, and the rods with mass and the solid balls, instead
(scripts/rigid_crosscheck_more.py), each into
docs/figures/rigid_crosscheck_<part>.json.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from pathlib import Path

import numpy as np

from phasejax import flow
from phasejax.attractors import catalogue
from phasejax.models import get_model
from phasejax.rigid import RigidBarrel, RigidOptions, required_friction

OUT = Path(__file__).resolve().parents[1] / "docs" / "figures"
A = 1.9
EPS = (0.25, 0.5, 0.6, 0.8, 0.9, 0.95)
CUT_LABELS = ("1:1", "1:3")
T1, WINDOW = 300.0, 100.0
KICK = np.array([0.0, 0.05, 0.0, 0.05, 0.0])
SOLVER = flow.Solver(method="tsit5", rtol=1e-8, atol=1e-8)
PERSIST_TOLERANCE = 0.01  # m/s
SCAN_EPS = tuple(np.round(np.arange(0.25, 0.5001, 0.0125), 4).tolist())
SCAN_WINDOW = 10.0


def _periodic_entries(cat, eps):
    for entry in cat.attractors:
        if entry.certified != "stable" or entry.direction < 0 or entry.period is None:
            continue
        if eps == EPS[0] or entry.label in CUT_LABELS:
            yield entry


def _mean_over_periods(window_t, window, period):
    """⟨v_b⟩ (R = 1) over the last whole periods in the window."""
    n = math.floor((window_t[-1] - window_t[0]) / period + 1e-9)
    start = window_t[-1] - n * period
    i = int(np.argmin(np.abs(window_t - start)))
    return float((window[-1, 0] - window[i, 0]) / (window_t[-1] - window_t[i]))


def _rigid_row(model, params, y0, period, friction):
    result = RigidBarrel(model, params, RigidOptions(friction=friction)).run(y0, T1, window=WINDOW, save_dt=1e-3)
    velocity = _mean_over_periods(result.window_t, result.window, period) if result.status == "ok" else None
    return {"friction": friction, "status": result.status, "mean_velocity": velocity,
            "slip_max": result.slip.max, "slip_mean": result.slip.mean, "slip_window_max": result.slip_window.max,
            "airborne_time": result.airborne_time, "end_stop_time": result.end_stop_time,
            "max_penetration": result.max_penetration, "wall_time": result.wall_time,
            "final_state": result.final_state.tolist()}


def crosscheck(out: Path) -> dict:
    model = get_model("barrel1")
    rows, start = [], time.perf_counter()
    for eps in EPS:
        params = model.default_params().replace(a=A, eps=eps)
        began = time.perf_counter()
        cat = catalogue(model, params)
        catalogue_time = time.perf_counter() - began
        for entry in _periodic_entries(cat, eps):
            state = np.array(entry.state, dtype=float)
            orbit = flow.integrate(model, params, state, entry.period, window=entry.period, save_dt=0.002,
                                   solver=SOLVER)
            need, lowest_normal = required_friction(model, params, np.asarray(orbit.window))
            y0 = state + KICK
            reduced = flow.integrate(model, params, y0, T1, window=WINDOW, save_dt=1e-3, solver=SOLVER)
            reduced_velocity = _mean_over_periods(np.asarray(reduced.window_t), np.asarray(reduced.window),
                                                  entry.period)
            runs = [_rigid_row(model, params, y0, entry.period, 2.0)]
            if 2.0 < need < math.inf:  # (inf: the normal force falls to 0 or below, no friction holds it)
                runs.append(_rigid_row(model, params, y0, entry.period, round(1.5 * need, 2)))
            for run in runs:
                run["persists"] = bool(run["mean_velocity"] is not None
                                       and abs(run["mean_velocity"] - entry.mean_velocity) < PERSIST_TOLERANCE
                                       and run["airborne_time"] == 0 and run["end_stop_time"] == 0)
            rows.append({"a": A, "eps": eps, "kind": str(entry.kind), "label": entry.label,
                         "period": entry.period, "cycle_mean_velocity": entry.mean_velocity,
                         "max_multiplier": entry.max_multiplier, "required_friction": need,
                         "min_normal_force": lowest_normal, "state": state.tolist(), "kick": KICK.tolist(),
                         "reduced_mean_velocity": reduced_velocity,
                         "reduced_status": flow.Status(int(reduced.status)).label,
                         "mujoco": runs, "catalogue_time": catalogue_time})
            print(f"eps {eps:g} {entry.label}: cycle {entry.mean_velocity:.5f}, reduced {reduced_velocity:.5f}, "
                  + ", ".join(f"mujoco(mu={r['friction']:g}) {r['mean_velocity']} persists {r['persists']} "
                              f"slip max {r['slip_max']:.2e}" for r in runs)
                  + f"; needs mu {need:.3f}", flush=True)
    scan = ground_scan(model, {r["label"]: r["state"] for r in rows if r["eps"] == EPS[0]})
    result = {"model": "barrel1", "a": A, "eps": list(EPS), "t1": T1, "window": WINDOW,
              "persist_tolerance": PERSIST_TOLERANCE, "options": RigidOptions().as_dict(), "rows": rows,
              "ground_scan": scan, "elapsed": time.perf_counter() - start,
              "load_average_at_end": list(os.getloadavg())}
    out.mkdir(parents=True, exist_ok=True)
    (out / "rigid_crosscheck.json").write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {out / 'rigid_crosscheck.json'} in {result['elapsed']:.0f} s")
    return result


def ground_scan(model, states: dict) -> dict:
    """Smallest normal force and the friction needed over the last `SCAN_WINDOW` s of 300 s from each
    state at each ε of `SCAN_EPS` (the reduced model)."""
    params = model.default_params().replace(a=A, eps=np.asarray(SCAN_EPS))
    out = {"eps": list(SCAN_EPS), "t1": T1, "window": SCAN_WINDOW, "modes": {}}
    for label, state in states.items():
        result = flow.integrate(model, params, np.asarray(state), T1, window=SCAN_WINDOW, save_dt=0.002,
                                solver=SOLVER)
        windows = np.asarray(result.window)
        rows = []
        for eps, window in zip(SCAN_EPS, windows):
            need, lowest = required_friction(model, model.default_params().replace(a=A, eps=eps), window)
            rows.append({"eps": eps, "mean_velocity": float((window[-1, 0] - window[0, 0]) / SCAN_WINDOW),
                         "min_normal_force": lowest, "required_friction": None if math.isinf(need) else need})
        out["modes"][label] = rows
        print(label + ": " + ", ".join(f"eps {r['eps']:g} v {r['mean_velocity']:.3f} N_min {r['min_normal_force']:.2f}"
                                       for r in rows), flush=True)
    return out


PARTS = ("modes", "slow", "switch", "two_rod", "kicks", "kicks_eps1.5", "kicks_eps1.263", "kicks_eps0.76",
         "kicks_eps0.92", "kicks_eps1.009", "kicks_eps1.122", "kicks_eps1.37", "small", "hop", "rod_mass",
         "ball_radius")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT, help="folder for the JSON files")
    parser.add_argument("--part", choices=PARTS, default="modes",
                        help="modes: rigid_crosscheck.json; the others rigid_crosscheck_<part>.json "
                             "(scripts/rigid_crosscheck_more.py)")
    parser.add_argument("--kicks", type=int, default=48,
                        help="kicked starts of the parts kicks and kicks_eps<EPS>, split evenly over the "
                             "attractors they start from")
    args = parser.parse_args()
    if args.part == "modes":
        crosscheck(args.out)
    else:
        from rigid_crosscheck_more import run_part

        run_part(args.part, args.out, n_kicks=args.kicks)
