"""The measurements behind docs/performance.md, in one run on this machine.

    python scripts/perf_report.py [--skip-grid] > perf.json

Engine: W1-like batches (one-rod barrel, a = 1.9, ε = 0.25, random box starts)
on 1 and on all host devices, float64 and float32; RK4 accuracy against a tight
Tsit5 reference; peak memory at two batch sizes (subprocesses); end-to-end: the
attractor catalogue at three numbers of initial conditions and grids of
catalogues at three numbers of cells. Medians of `--repeat` runs.
"""

import argparse
import json
import subprocess
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

import phasejax
from phasejax import flow
from phasejax.attractors import catalogue, catalogue_grid, default_box, sample_box
from phasejax.models import get_model

MODEL = get_model("barrel1")
PARAMS = MODEL.default_params()


def median_time(fn, repeat):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def engine(n, t1, repeat, dtype):
    """trajectory-steps/s of the RK4 kernel on 1 device and on all of them."""
    y0 = sample_box(MODEL, default_box(MODEL, PARAMS, scaled=False), n, seed=0)
    steps = int(round(t1 / 0.01))
    params = PARAMS.broadcast((n,), dtype)
    args = (params, jnp.asarray(y0.T, dtype=dtype), jnp.asarray(0.01, dtype=dtype), jnp.int32(steps), jnp.int32(1))
    out = {}
    for devices in sorted({1, len(flow.host_devices())}):
        run = flow.RungeKutta().compiled(MODEL, 0, devices)
        jax.block_until_ready(run(*args[:3], jnp.int32(1), jnp.int32(1)))
        wall = median_time(lambda: jax.block_until_ready(run(*args)), repeat)  # noqa: B023
        out[f"{devices}_devices"] = round(n * steps / wall / 1e6, 2)
    return out


def accuracy(n=64):
    """max and median final-state error of RK4 (and float32) against Tsit5 at rtol 1e-12."""
    y0 = sample_box(MODEL, default_box(MODEL, PARAMS, scaled=False), n, seed=1)
    out = {}
    for t1 in (5.0, 60.0):
        ref = phasejax.integrate(MODEL, PARAMS, y0, t1, solver=phasejax.Solver(method="tsit5", rtol=1e-12, atol=1e-12))
        for label, kwargs in (("rk4_dt0.02", dict(solver=phasejax.Solver(dt=0.02))),
                              ("rk4_dt0.01", dict(solver=phasejax.Solver(dt=0.01))),
                              ("rk4_dt0.005", dict(solver=phasejax.Solver(dt=0.005))),
                              ("rk4_dt0.01_float32", dict(dtype=jnp.float32))):
            r = phasejax.integrate(MODEL, PARAMS, y0, t1, **kwargs)
            d = np.max(np.abs(r.final_state.astype(float) - ref.final_state), axis=1)
            out[f"t{t1:g}_{label}"] = {"median": float(np.median(d)), "max": float(np.max(d))}
    return out


# VmHWM of the child itself: getrusage's ru_maxrss would carry this process's peak over fork and exec
_MEMORY = """
import numpy as np, phasejax
from phasejax.models import get_model
m = get_model("barrel1")
y0 = np.random.default_rng(0).uniform(-0.4, 0.4, size=({n}, 5))
phasejax.integrate(m, m.default_params(), y0, t1=5.0)
print(next(int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmHWM")) // 1024)
"""


def memory():
    out = {}
    for n in (4096, 40960):
        run = subprocess.run([sys.executable, "-c", _MEMORY.format(n=n)], capture_output=True, text=True, check=True)
        out[str(n)] = int(run.stdout.split()[-1])
    out["ratio"] = round(out["40960"] / out["4096"], 3)
    return out


def end_to_end(skip_grid):
    out = {"catalogue": {}, "grid": {}, "grid_ic": {}}
    catalogue(MODEL, PARAMS, n_ic=16)  # compile
    for n_ic in (64, 256, 1024):
        start = time.perf_counter()
        cat = catalogue(MODEL, PARAMS, n_ic=n_ic)
        out["catalogue"][str(n_ic)] = {"wall_s": round(time.perf_counter() - start, 2), "n_r": cat.n_r,
                                       "early_stop_saving": cat.stats["early_stop_saving"]}
    if skip_grid:
        return out

    def grid(side, n_ic):
        params = PARAMS.replace(a=np.linspace(1.2, 2.4, side)[:, None], eps=np.geomspace(0.02, 1.0, side)[None, :])
        start = time.perf_counter()
        cats = catalogue_grid(MODEL, params, n_ic=n_ic)
        return {"wall_s": round(time.perf_counter() - start, 2), "cells": side * side, "n_ic": n_ic,
                "rounds": cats.flat[0].stats["rounds"], "early_stop_saving": cats.flat[0].stats["early_stop_saving"],
                "n_r": [[c.n_r for c in row] for row in cats]}

    for side in (2, 4, 8):
        out["grid"][f"{side}x{side}"] = grid(side, 64)
    for n_ic in (16, 64, 256):
        out["grid_ic"][str(n_ic)] = grid(4, n_ic)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--skip-grid", action="store_true")
    args = ap.parse_args()
    report = {"host_devices": len(flow.host_devices())}
    for n in (512, 2048, 4096):
        report[f"engine_float64_n{n}"] = engine(n, 20.0, args.repeat, jnp.float64)
    report["engine_float32_n4096"] = engine(4096, 20.0, args.repeat, jnp.float32)
    print(json.dumps(report), file=sys.stderr)
    report["accuracy"] = accuracy()
    report["memory_peak_rss_mb"] = memory()
    report["end_to_end"] = end_to_end(args.skip_grid)
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
