"""How long a job will take, estimated before any work from its size alone.

The estimate is deliberately pessimistic: every trajectory is taken to run its
whole `max_time` budget (early stopping, which usually ends most of them far
sooner, is not counted on), at about the streaming search's rate of
trajectory-steps per second on this project's 2-core machine (its table in
docs/performance.md; less for the bigger models), plus certification per cell
and the borders per branch, both set well above what a typical cell and branch
take. `phasejax run` refuses a job estimated
beyond `LIMIT_S` unless given `--yes` (docs/reliability.md); the commands that
run one attractor search (`attractors`, and `cycle`, `continue` through the
catalogue that finds their mode) refuse one estimated beyond `LIMIT_S` or
beyond half the machine's memory (`search_estimate`, `refusal`), before any
array of initial conditions exists.
"""

from __future__ import annotations

import math
import os

LIMIT_S = 30 * 60
# trajectory-steps per second of the search on 2 cores, wall time (docs/performance.md)
RK4_RATE = {"fixed_rod": 30e6, "barrel1": 20e6, "barrel2": 10e6}
CERTIFY_S_PER_CELL = 0.1  # a cell's share of shooting and Floquet multipliers, with room
BORDERS_S_PER_BRANCH = 90.0  # a branch's continuation and curves, several times a typical one


def estimate(job) -> dict:
    """{'trajectories', 'steps', 'seconds', 'parts'}: the job's worst-case cost on this machine."""
    mapping = job.mapping
    if job.kind == "phase_diagram":
        cells = math.prod(len(axis.array()) for axis in job.grid.values())
        per_cell = job.initial_conditions.count + job.initial_conditions.seed_from_neighbours
        trajectories = cells * per_cell
    else:
        ic = job.initial_conditions
        cells = 1
        trajectories = ic.x.linspace[2] * ic.y.linspace[2]
    # a job's search is fixed-step (the config refuses an adaptive engine there)
    steps = trajectories * mapping.max_time / mapping.solver.dt
    parts = {"integration": steps / _rate(job.model)}
    if job.certify:
        parts["certification"] = cells * CERTIFY_S_PER_CELL if job.kind == "phase_diagram" else 60.0
    borders = getattr(job, "borders", None)
    if borders is not None:
        parts["borders"] = borders.max_branches * BORDERS_S_PER_BRANCH
    return {"trajectories": int(trajectories), "steps": float(steps), "seconds": float(sum(parts.values())),
            "parts": {k: round(v, 1) for k, v in parts.items()}}


#: bytes one trajectory of an attractor search holds on the host, beyond the fixed cost:
#: its initial state, its record and the grouping's columns, each a few times over (taken
#: generously: 10^5 pendulum trajectories peaked at 0.87 GB with the ~0.7 GB that JAX and
#: the compiled programs hold whatever the batch, docs/performance.md)
BYTES_PER_TRAJECTORY = 640
BYTES_PER_COORDINATE = 24


def search_estimate(model_name: str, dim: int, n: int, max_time: float, dt: float) -> dict:
    """{'seconds', 'bytes'}: the worst case of one attractor search of n trajectories (every
    one running its whole max_time at the conservative RK4 rate; `model_name` a registered
    model's, else the slowest rate)."""
    return {"seconds": n * max_time / dt / _rate(model_name),
            "bytes": n * (BYTES_PER_TRAJECTORY + BYTES_PER_COORDINATE * dim)}


def _rate(model_name: str) -> float:
    """RK4 trajectory-steps per second of a registered model; the slowest rate for any other."""
    return RK4_RATE.get(model_name, min(RK4_RATE.values()))


def memory_limit() -> int:
    """Half of this machine's physical memory (bytes); 8 GiB where the system does not say."""
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") // 2
    except (ValueError, OSError, AttributeError):
        return 8 << 30


def refusal(cost: dict) -> str | None:
    """Why a search of this cost needs --yes, or None: beyond LIMIT_S or beyond `memory_limit`."""
    reasons = []
    if cost["seconds"] > LIMIT_S:
        reasons.append(f"up to {describe(cost['seconds'])} on a 2-core machine (more than {describe(LIMIT_S)})")
    if cost["bytes"] > memory_limit():
        reasons.append(f"{cost['bytes'] / 2**30:.1f} GiB of memory (more than half of this machine's, "
                       f"{memory_limit() / 2**30:.1f} GiB)")
    return " and ".join(reasons) or None


def describe(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"
