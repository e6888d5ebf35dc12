"""What batching the borders' solves would buy: the cost of one shooting evaluation
against a vmapped batch of k of them, in one compiled call each.

    python scripts/batched_shooting_cost.py > batched.json

A border curve's step is a chord correction (about nine evaluations of the shooting
residual F and its Jacobian F_u) and a tangent (second derivatives of the flow); the
curves of a job are traced one after the other (docs/jobs.md, "Borders"). If the
evaluations of k curves could be made in lockstep, one vmapped call would replace k
calls. This script times exactly that operation on the one-rod barrel's rolling 1:1
orbit at (a, ε) = (1.9, 0.25), with fig2's fixed step (RK4, dt = 0.02 s): the flow
map Φ_T and ∂Φ_T/∂y0 by forward mode (what F and F_u cost), and one column of the
second derivative (what a column of the tangent's Jacobian costs), over T and over
10 T (a long orbit near a period blowup). Medians of 30 calls after a warm-up call;
the k orbits start 1e-6 apart so that no lane is a copy of another.
"""

import json
import statistics
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

from phasejax.attractors import Kind, catalogue
from phasejax.cycles.shooting import jax_params
from phasejax.flow import RungeKutta, flow_map
from phasejax.models import get_model

BATCHES = (1, 2, 4, 8, 16, 32, 64)


def median_time(fn, *args, n: int = 30) -> float:
    jax.block_until_ready(fn(*args))
    times = []
    for _ in range(n):
        start = time.perf_counter()
        jax.block_until_ready(fn(*args))
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main():
    model = get_model("barrel1")
    params = model.default_params().replace(a=1.9, eps=0.25)
    cat = catalogue(model, params, n_ic=32, seed=0, certify=True)
    orbit = next(a for a in cat.attractors if a.kind is Kind.ROLLING and a.label == "1:1")
    y0, period = jnp.asarray(np.asarray(orbit.state, dtype=float)), float(orbit.period)
    engine, p = RungeKutta(dt=0.02), jax_params(params)

    def first(y, T):  # F and F_u of single shooting
        phi = lambda y: flow_map(model, p, y, T, engine=engine)
        return phi(y), jax.jacfwd(phi)(y)

    def second(y, T):  # one column of the second derivative: d/dy (∂Φ/∂y · e) along e
        e = jnp.zeros_like(y).at[0].set(1.0)
        return jax.jvp(lambda y: jax.jvp(lambda z: flow_map(model, p, z, T, engine=engine), (y,), (e,))[1],
                       (y,), (e,))[1]

    rows = []
    for name, fn in (("F and F_u", first), ("second-derivative column", second)):
        for span in (1, 10):
            T = span * period
            single = median_time(jax.jit(fn), y0, T)
            batched = jax.jit(jax.vmap(fn))
            for k in BATCHES[1:]:
                ys = y0[None] + 1e-6 * jnp.arange(k, dtype=float)[:, None]
                Ts = T + 1e-6 * jnp.arange(k, dtype=float)
                t_k = median_time(batched, ys, Ts)
                rows.append({"evaluation": name, "T_s": round(T, 4), "steps": int(np.ceil(T / 0.02)), "k": k,
                             "one_ms": round(1e3 * single, 4), "batch_ms": round(1e3 * t_k, 4),
                             "throughput_gain": round(k * single / t_k, 2)})
                print(f"{name:25s} T = {T:7.3f} s  k = {k:2d}: one {1e3 * single:7.3f} ms, batch "
                      f"{1e3 * t_k:8.3f} ms, throughput {k * single / t_k:5.2f} x", file=sys.stderr)
    print(json.dumps({"orbit": {"label": orbit.label, "period_s": period}, "dt": 0.02,
                      "host_devices": len(jax.devices()), "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
