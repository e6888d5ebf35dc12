"""How the phase-diagram job's cost grows with cells and with initial conditions.

    python scripts/phase_diagram_scaling.py > scaling.json

Runs fig2_phase_diagram.yaml's settings (a in [1, 2.6], eps in [0.01, 1.5]
log-spaced, 8 seeds per cell, RK4 at 0.02 s, the streaming search up to 800 s a trajectory)
at three grid sizes with 64 initial conditions per cell and at three numbers of
initial conditions on an 8 x 8 grid, each timed on its second run (the first
compiles its shapes). Every attractor is certified, as in the job; the Hopf
line and the borders are left out: neither grows with cells or initial
conditions (the borders' cost is per branch: docs/performance.md).
"""

import json
import sys
import tempfile
import time
from pathlib import Path

import yaml

from phasejax.config import parse_job
from phasejax.sweeps import run_job

ROOT = Path(__file__).resolve().parent.parent
BASE = yaml.safe_load((ROOT / "configs" / "fig2_phase_diagram.yaml").read_text())


def job(side: int, n_ic: int, name: str):
    spec = dict(BASE, name=name, hopf_line=False, borders=None, output={"figures": False})
    spec["grid"] = {"a": {"linspace": [1.0, 2.6, side]}, "eps": {"logspace": [0.01, 1.5, side]}}
    spec["initial_conditions"] = dict(BASE["initial_conditions"], count=n_ic)
    return parse_job(spec)


def timed(side: int, n_ic: int) -> dict:
    """The second of two runs of the job: the first pays the compiles of its shapes."""
    with tempfile.TemporaryDirectory() as directory:
        run_job(job(side, n_ic, f"warm{side}_n{n_ic}"), directory, log=lambda _: None)
    with tempfile.TemporaryDirectory() as directory:
        start = time.perf_counter()
        _, summary = run_job(job(side, n_ic, f"s{side}_n{n_ic}"), directory, log=lambda _: None)
        wall = time.perf_counter() - start
    return {"cells": side * side, "n_ic": n_ic, "wall_s": round(wall, 2), "trajectories": summary["trajectories_now"],
            "ms_per_trajectory": round(1e3 * wall / summary["trajectories_now"], 3),
            "ms_per_cell": round(1e3 * wall / side**2, 1), "n_r_cells": summary["n_r_cells"]}


def main():
    out = {"cells": [timed(side, 64) for side in (4, 8, 16)],
           "initial_conditions": [timed(8, n) for n in (16, 64, 256)]}
    per_cell = out["cells"][-1]["ms_per_cell"]
    out["fig2_extrapolation_s"] = round(2500 * per_cell / 1e3, 1)
    print(json.dumps(out, indent=1))
    print(f"fig2 (2500 cells) extrapolated from 16x16: {out['fig2_extrapolation_s']} s", file=sys.stderr)


if __name__ == "__main__":
    main()
