"""Trajectory-steps per second of `phasejax.integrate` on the one-rod barrel.

4096 trajectories from random states in the box |φ'|, |x|, |x'|, |b| < 0.4
(φ uniform on the circle), a = 1.9, ε = 0.25, to t = 600, final state only.
Compilation is timed apart (a first call on a short span), then the median of
`--repeat` timed runs is reported. Usage: python scripts/throughput.py [--n 4096] [--t1 600]
"""

import argparse
import json
import time

import numpy as np

import phasejax
from phasejax.models import get_model


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=4096)
    ap.add_argument("--t1", type=float, default=600.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    model = get_model("barrel1")
    params = model.default_params()
    rng = np.random.default_rng(0)
    y0 = rng.uniform(-0.4, 0.4, size=(args.n, model.dim))
    y0[:, 0] = rng.uniform(0, 2 * np.pi, size=args.n)

    start = time.perf_counter()
    phasejax.integrate(model, params, y0, t1=1.0)
    compile_s = time.perf_counter() - start

    walls = []
    for _ in range(args.repeat):
        start = time.perf_counter()
        result = phasejax.integrate(model, params, y0, t1=args.t1)
        walls.append(time.perf_counter() - start)
    wall = float(np.median(walls))
    steps = int(result.n_steps.sum())
    print(json.dumps({
        "n_trajectories": args.n, "t1": args.t1, "compile_and_first_call_s": round(compile_s, 2),
        "wall_s_median": round(wall, 2), "wall_s_all": [round(w, 2) for w in walls],
        "steps_total": steps, "steps_per_trajectory_median": float(np.median(result.n_steps)),
        "traj_steps_per_s": round(steps / wall), "statuses": result.status_counts(),
    }))


if __name__ == "__main__":
    main()
