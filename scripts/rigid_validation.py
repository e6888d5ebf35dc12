"""How far the MuJoCo barrel is from the reduced ODE, by MuJoCo setting (docs/rigid.md, "Validation").

From the rolling start (0, 4, 0, 0, 0) of the one-rod barrel at a = 1.9,
ε = 0.25, 20 s in the reduced ODE (tsit5 at 1e-10) and in MuJoCo with the
default `RigidOptions` and with one setting changed at a time; for each, the
largest difference in each coordinate over the 20 s (sampled every 0.01 s),
the slip, the contact's depth and the wall time of the MuJoCo run.

Run from the repository's root: ``python scripts/rigid_validation.py`` (about
30 s on 2 shared cores); ``--json`` prints the rows as JSON.

``--speed`` instead times one 300 s trajectory from the same start both ways,
as `phasejax rigid` and `phasejax simulate` integrate it (window 100 s sampled
every 0.05 s; simulate: tsit5 at 1e-8), in one process, alternating, `--repeat`
times: MuJoCo's `RigidBarrel.run`, and `phasejax.integrate` (its first call
includes tracing and compiling, or loading them from the compilation cache).
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from phasejax import flow
from phasejax.models import get_model
from phasejax.rigid import RigidBarrel, RigidOptions

Y0, T1 = [0.0, 4.0, 0.0, 0.0, 0.0], 20.0
VARIANTS = {
    "default (RK4, dt 1 ms, timeconst 2 ms, elliptic cone)": {},
    "noslip_iterations = 10": {"noslip_iterations": 10},
    "timestep 0.5 ms (timeconst 1 ms)": {"timestep": 5e-4},
    "cone pyramidal": {"cone": "pyramidal"},
    "impedance (0.9, 0.95, 0.001), MuJoCo's default": {"impedance": (0.9, 0.95, 0.001)},
    "timeconst 20 ms, MuJoCo's default": {"timeconst": 0.02},
    "integrator implicitfast": {"integrator": "implicitfast"},
    "integrator Euler": {"integrator": "Euler"},
}


def rows() -> list[dict]:
    model = get_model("barrel1")
    params = model.default_params()
    reference = flow.integrate(model, params, np.asarray(Y0), T1, window=T1, save_dt=0.01,
                               solver=flow.Solver(method="tsit5", rtol=1e-10, atol=1e-10))
    out = []
    for name, change in VARIANTS.items():
        result = RigidBarrel(model, params, RigidOptions(**change)).run(Y0, T1, save_dt=0.01)
        difference = np.max(np.abs(result.window - np.asarray(reference.window)), axis=0)
        out.append({"variant": name, "options": change, "max_difference": dict(zip(model.state_names,
                                                                                     difference.tolist())),
                    "slip_max": result.slip.max, "slip_mean": result.slip.mean,
                    "max_penetration": result.max_penetration, "wall_time": result.wall_time})
    return out


def speed(repeat: int) -> None:
    import os
    import time

    model = get_model("barrel1")
    params = model.default_params()
    solver = flow.Solver(method="tsit5", rtol=1e-8, atol=1e-8)
    for i in range(repeat):
        start = time.perf_counter()
        rigid = RigidBarrel(model, params).run(Y0, 300.0, window=100.0, save_dt=0.05)
        rigid_time = time.perf_counter() - start
        start = time.perf_counter()
        reduced = flow.integrate(model, params, np.asarray(Y0), 300.0, window=100.0, save_dt=0.05, solver=solver)
        reduced_time = time.perf_counter() - start
        print(f"run {i + 1}: MuJoCo {rigid_time:.2f} s ({rigid.steps} steps, {1e6 * rigid.wall_time / rigid.steps:.1f} "
              f"us/step; <v_b> {rigid.mean_velocity(1.0):.5f}), phasejax.integrate {reduced_time:.2f} s "
              f"(<v_b> {float(model.mean_velocity(reduced.window[0], reduced.window[-1], 100.0, params)):.5f}); "
              f"load average {os.getloadavg()[0]:.2f}", flush=True)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")
    parser.add_argument("--speed", action="store_true", help="time one 300 s trajectory both ways instead")
    parser.add_argument("--repeat", type=int, default=3, help="with --speed: how many times")
    args = parser.parse_args()
    if args.speed:
        speed(args.repeat)
        raise SystemExit(0)
    table = rows()
    if args.json:
        print(json.dumps(table, indent=1))
    else:
        print(f"{'variant':52s} " + " ".join(f"{n:>9s}" for n in table[0]["max_difference"])
              + "  slip max  slip mean    depth  wall s")
        for row in table:
            print(f"{row['variant']:52s} " + " ".join(f"{v:9.2e}" for v in row["max_difference"].values())
                  + f"  {row['slip_max']:8.1e}  {row['slip_mean']:9.1e}  {row['max_penetration']:7.1e}"
                  + f"  {row['wall_time']:6.2f}")
