"""Where a phase-diagram job's rows spend their time, stage by stage.

Runs a warm-up row (its compiles not counted), then the given rows of the job's first
axis as one job under `cProfile` (figures, Hopf line and borders off), and prints each
stage's share of the rows' wall time (cumulative time of the function that does it) and
how many trajectory-seconds and lane-steps the search integrated, against numba's W1
(4096 trajectories x 600 s at dt = 0.01: 2.46e8 steps):

    python scripts/phase_diagram_profile.py [--job configs/fig2_phase_diagram.yaml] [--rows 5,15,25,35,45]
                                            [--warm 24] [--json]

The shares hold within one run only (the machine's speed moves between runs).
"""

from __future__ import annotations

import argparse
import cProfile
import importlib
import json
import pstats
import tempfile
import time

import numpy as np
import yaml

from phasejax.config import parse_job
from phasejax.sweeps import run_job

W1_STEPS = 4096 * 60_000
#: stage: the function whose cumulative time it is (module suffix, name)
STAGES = {
    "search (streaming loop)": ("attractors/stream.py", "stream_search"),
    "certification": ("attractors/certify.py", "certify_cells"),
    "of it: Newton (shooting)": ("cycles/shooting.py", "shoot_batch"),
    "grouping": ("attractors/group.py", "group_records"),
    "of it: orbit samples": ("attractors/mapping.py", "samples"),
    "Lyapunov exponents of unsettled trajectories": ("attractors/mapping.py", "largest_lyapunov"),
    "catalogues assembled": ("attractors/catalogue.py", "_assemble"),
    "dataset written (once per job)": ("sweeps/store.py", "result"),
    "tracing (shapes first met in these rows)": ("interpreters/partial_eval.py", "trace_to_jaxpr"),
}


def _job(spec: dict, axis: np.ndarray, rows: list[int], name: str):
    first = next(iter(spec["grid"]))
    return parse_job(dict(spec, name=name, grid=dict(spec["grid"], **{first: {"values": [float(axis[i])
                                                                                      for i in rows]}})))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--job", default="configs/fig2_phase_diagram.yaml")
    parser.add_argument("--rows", default="5,15,25,35,45")
    parser.add_argument("--warm", type=int, default=24)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    with open(args.job) as f:
        spec = yaml.safe_load(f)
    spec = dict(spec, output={"figures": False}, hopf_line=False, borders=None)
    job = parse_job(spec)
    axis = np.asarray(job.grid[next(iter(job.grid))].array())
    rows = sorted(int(r) for r in args.rows.split(","))
    integrated = []
    # the modules, not the names the package exports under the same names
    mapping = importlib.import_module("phasejax.attractors.mapping")
    search = mapping.stream_search

    def counted(*a, **k):
        records = search(*a, **k)
        integrated.append(float(records.time.sum()))
        return records

    with tempfile.TemporaryDirectory() as d:
        run_job(_job(spec, axis, [args.warm], "warm-up"), d, log=lambda _: None)
    mapping.stream_search = counted
    integrated.clear()
    profile = cProfile.Profile()
    with tempfile.TemporaryDirectory() as d:
        start = time.perf_counter()
        profile.enable()
        run_job(_job(spec, axis, rows, "rows"), d, log=lambda _: None)
        profile.disable()
        wall = time.perf_counter() - start
    stats = pstats.Stats(profile).stats
    shares = {}
    for stage, (where, name) in STAGES.items():
        seconds = sum(v[3] for (path, _, fn), v in stats.items() if fn == name and path.endswith(where))
        shares[stage] = {"s": round(seconds, 2), "share": round(seconds / wall, 3)}
    dt = job.mapping.solver.dt
    out = {"job": args.job, "rows": rows, "wall_s": round(wall, 2), "per_row_s": round(wall / len(rows), 2),
           "stages": shares, "trajectory_seconds": round(sum(integrated)),
           "lane_steps": round(sum(integrated) / dt), "lane_steps_over_w1": round(sum(integrated) / dt / W1_STEPS, 3)}
    if args.json:
        print(json.dumps(out, indent=1))
        return
    print(f"{len(rows)} rows of {args.job}: {out['wall_s']} s ({out['per_row_s']} s a row)")
    for stage, v in shares.items():
        print(f"  {stage:48s} {v['s']:8.2f} s  {100 * v['share']:5.1f} %")
    print(f"integrated {out['trajectory_seconds']} trajectory-seconds, {out['lane_steps']:.3g} lane-steps "
          f"= {out['lane_steps_over_w1']} x W1's")


if __name__ == "__main__":
    main()
