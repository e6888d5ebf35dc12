"""`phasejax bench`: workload W1 integrated by phasejax and by the alternatives,
one after the other in one process.

W1: 4096 one-rod barrel trajectories at a = 1.9, ε = 0.25 from random states in
the standard box (`attractors.default_box(..., scaled=False)`, seed 0), integrated to t = 600 s,
final states only, float64 (`--quick`: 512 trajectories to t = 60 s). Each
method is warmed up first; its compile (or first-call) time is reported apart.

- ``phasejax``: `phasejax.integrate` with its default solver (RK4, dt = 0.01).
- ``vmap_diffrax``: `jax.vmap` over `diffrax.diffeqsolve`, Tsit5 adaptive,
  rtol = atol = 1e-8, the model's natural state (what a new user writes).
- ``numba_rk4``: a numba RK4 loop over trajectories, `prange` over all cores,
  on the natural state (φ, φ', x, x', b), dt = 0.01 — phasejax's step, so the
  same accuracy.
- ``numba_rk4_same_formulation``: the same loop on phasejax's formulation
  (cos φ, sin φ carried as state, renormalised every 1000 steps).
- ``scipy_dop853``: `solve_ivp(method="DOP853", rtol=1e-8, atol=1e-8)` per
  trajectory on a subset, its wall time scaled to the batch.

Agreement: final states are compared on the cylinder (φ as cos φ, sin φ) with
the scipy subset as reference; the tolerance is 1e-2 (RK4 at dt = 0.01
accumulates a phase error along the limit cycle of ~1e-3 by t = 600 s). The
full batches of the other methods are compared with phasejax's: the fraction
within the tolerance is reported (trajectories from near a basin boundary can
end on different attractors under any change of integrator).

numba and scipy are benchmark extras (``pip install ".[bench]"``).
"""

from __future__ import annotations

import math
import os
import platform
import time

import numpy as np

TOLERANCE = 1e-2


def _machine() -> dict:
    model = platform.processor()
    try:
        with open("/proc/cpuinfo") as f:
            model = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {"cores": len(os.sched_getaffinity(0)), "cpu": model, "python": platform.python_version()}


def _reset_peak_rss() -> None:
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
    except OSError:
        pass


def _peak_rss_mb() -> float | None:
    try:
        with open("/proc/self/status") as f:
            line = next(line for line in f if line.startswith("VmHWM"))
        return int(line.split()[1]) / 1024
    except (OSError, StopIteration):
        return None


def _cylinder(states: np.ndarray) -> np.ndarray:
    return np.concatenate([np.cos(states[:, :1]), np.sin(states[:, :1]), states[:, 1:]], axis=1)


def _difference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.max(np.abs(_cylinder(a) - _cylinder(b)), axis=1)


def _timed(run, warm):
    start = time.perf_counter()
    warm()
    compile_s = time.perf_counter() - start
    _reset_peak_rss()
    start = time.perf_counter()
    final, steps = run()
    return final, steps, time.perf_counter() - start, compile_s, _peak_rss_mb()


# -- the alternatives ------------------------------------------------------------

def _phasejax(model, params, y0, t1):
    from .flow import integrate

    def run():
        result = integrate(model, params, y0, t1)
        return result.final_state, int(result.n_steps.sum())

    return _timed(run, lambda: integrate(model, params, y0, 0.02))


def _vmap_diffrax(model, params, y0, t1):
    import diffrax
    import jax
    import jax.numpy as jnp

    @jax.jit
    def solve(ys, t_end):
        def one(y):
            sol = diffrax.diffeqsolve(
                diffrax.ODETerm(model.vector_field), diffrax.Tsit5(), 0.0, t_end, 0.01, y, args=params,
                stepsize_controller=diffrax.PIDController(rtol=1e-8, atol=1e-8),
                saveat=diffrax.SaveAt(t1=True), max_steps=200_000, throw=False)
            return sol.ys[-1], sol.stats["num_accepted_steps"]
        return jax.vmap(one)(ys)

    ys = jnp.asarray(y0)

    def run():
        final, steps = jax.device_get(solve(ys, t1))
        return np.asarray(final), int(np.sum(steps))

    return _timed(run, lambda: jax.block_until_ready(solve(ys, 0.02)))


def _numba_kernels():
    import numba

    @numba.njit(inline="always")
    def rates(c, s, dphi, x, dx, b, p):
        a, eps, omega2, gamma, m, M, R, psi, inertia_factor, g = p
        rate = 1.0 / (1.0 + math.exp(-a * (x - b)))
        db = eps * a * (2.0 * rate - 1.0)
        target = 2.0 * R * (rate - 0.5)
        target_rate = 2.0 * R * a * rate * (1.0 - rate) * (dx - db)
        force = m * (-omega2 * (x - target) - gamma * (dx - target_rate))
        A = (1.0 + inertia_factor) * M * R * R + m * (R * R + x * x + 2.0 * R * x * s)
        r_phi = -(2.0 * m * (x + R * s) * dx * dphi + m * R * x * dphi * dphi * c + m * g * x * c) - psi * dphi
        r_x = force + m * x * dphi * dphi - m * g * s
        cc = m * R * c
        ddphi = (r_phi + cc * r_x / m) / (A - cc * cc / m)
        return ddphi, (r_x + cc * ddphi) / m, db

    @numba.njit(inline="always")
    def natural(y, p, out):
        ddphi, ddx, db = rates(math.cos(y[0]), math.sin(y[0]), y[1], y[2], y[3], y[4], p)
        out[0], out[1], out[2], out[3], out[4] = y[1], ddphi, y[3], ddx, db

    @numba.njit(inline="always")
    def carried(y, p, out):
        ddphi, ddx, db = rates(y[5], y[6], y[1], y[2], y[3], y[4], p)
        out[0], out[1], out[2], out[3], out[4] = y[1], ddphi, y[3], ddx, db
        out[5], out[6] = -y[6] * y[1], y[5] * y[1]

    def make(rhs, dim, renorm):
        @numba.njit(parallel=True, fastmath=False)
        def integrate(y0, p, dt, n_steps):
            n = y0.shape[0]
            final = np.empty((n, 5))
            steps = np.zeros(n, dtype=np.int64)
            R = p[6]
            for i in numba.prange(n):
                y = np.empty(dim)
                y[:5] = y0[i]
                if dim == 7:
                    y[5], y[6] = math.cos(y0[i, 0]), math.sin(y0[i, 0])
                k1 = np.empty(dim)
                k2 = np.empty(dim)
                k3 = np.empty(dim)
                k4 = np.empty(dim)
                tmp = np.empty(dim)
                for j in range(n_steps):
                    rhs(y, p, k1)
                    for d in range(dim):
                        tmp[d] = y[d] + 0.5 * dt * k1[d]
                    rhs(tmp, p, k2)
                    for d in range(dim):
                        tmp[d] = y[d] + 0.5 * dt * k2[d]
                    rhs(tmp, p, k3)
                    for d in range(dim):
                        tmp[d] = y[d] + dt * k3[d]
                    rhs(tmp, p, k4)
                    for d in range(dim):
                        y[d] += dt / 6.0 * (k1[d] + 2.0 * (k2[d] + k3[d]) + k4[d])
                    steps[i] += 1
                    if abs(y[2]) > R:  # off the rod: stop, as phasejax does
                        break
                    if renorm and (j + 1) % 1000 == 0:
                        norm = math.sqrt(y[5] * y[5] + y[6] * y[6])
                        y[5] /= norm
                        y[6] /= norm
                final[i] = y[:5]
            return final, steps

        return integrate

    return make(natural, 5, False), make(carried, 7, True)


def _numba(kernel, params, y0, t1, dt=0.01):
    p = np.array([params.as_dict()[k] for k in ("a", "eps", "omega2", "gamma", "m", "M", "R", "psi",
                                                 "inertia_factor", "g")])
    n_steps = int(round(t1 / dt))

    def run():
        final, steps = kernel(y0, p, t1 / n_steps, n_steps)
        return final, int(steps.sum())

    return _timed(run, lambda: kernel(y0[:2], p, dt, 2))


def _scipy(model, params, y0, t1, n_subset):
    import jax
    from scipy.integrate import solve_ivp

    field = jax.jit(lambda y: model.vector_field(0.0, y, params))
    rhs = lambda t, y: np.asarray(field(y))  # noqa: E731

    def run():
        finals, steps = [], 0
        for y in y0[:n_subset]:
            sol = solve_ivp(rhs, (0.0, t1), y, method="DOP853", rtol=1e-8, atol=1e-8)
            finals.append(sol.y[:, -1])
            steps += len(sol.t) - 1
        return np.array(finals), steps

    return _timed(run, lambda: rhs(0.0, y0[0]))


def run_benchmark(quick: bool = False, n_scipy: int | None = None, log=print, size: tuple | None = None,
                  progress=None) -> dict:
    """W1 through every method; `size` = (trajectories, t1) overrides the workload (tests).

    `progress(k, n_methods, name)`, if given, is called before each method (k from 0) and once at the end
    (k = n_methods, name None). A method that measured fewer trajectories than the workload (scipy) has
    its wall time and steps scaled to the workload and ``"scaled": true``."""
    from .attractors import default_box, sample_box
    from .flow import host_devices
    from .models import get_model

    n, t1 = size or ((512, 60.0) if quick else (4096, 600.0))
    n_scipy = n_scipy or (4 if quick else 16)
    model = get_model("barrel1")
    params = model.default_params()
    y0 = sample_box(model, default_box(model, params, scaled=False), n, seed=0)
    workload = {"name": "W1", "model": "barrel1", "a": 1.9, "eps": 0.25, "n_trajectories": n, "t1": t1,
                "dtype": "float64", "box_seed": 0, "machine": _machine(), "host_devices": len(host_devices())}

    finals, results = {}, {}
    numba_natural, numba_carried = _numba_kernels()
    methods = [
        ("phasejax", lambda: _phasejax(model, params, y0, t1)),
        ("numba_rk4", lambda: _numba(numba_natural, params, y0, t1)),
        ("numba_rk4_same_formulation", lambda: _numba(numba_carried, params, y0, t1)),
        ("vmap_diffrax", lambda: _vmap_diffrax(model, params, y0, t1)),
        ("scipy_dop853", lambda: _scipy(model, params, y0, t1, n_scipy)),
    ]
    for k, (name, method) in enumerate(methods):
        if progress is not None:
            progress(k, len(methods), name)
        log(f"bench: {name} ...")
        final, steps, wall, compile_s, peak = method()
        measured = len(final)
        scale = n / measured
        results[name] = {
            "wall_s": round(wall * scale, 3), "compile_s": round(compile_s, 3),
            "traj_steps_per_s": round(steps / wall), "steps": int(round(steps * scale)),
            "peak_rss_mb": None if peak is None else round(peak, 1), "trajectories_measured": measured,
            "scaled": measured != n,
        }
        finals[name] = final
        log(f"bench: {name}: {results[name]}")

    if progress is not None:
        progress(len(methods), len(methods), None)
    reference = finals["scipy_dop853"]
    subset = {name: float(np.max(_difference(f[:len(reference)], reference))) for name, f in finals.items()}
    agreement = {name: float(np.mean(_difference(f, finals["phasejax"]) < TOLERANCE))
                 for name, f in finals.items() if name != "scipy_dop853"}
    base = results["phasejax"]["wall_s"]
    return {
        "workload": workload,
        "results": results,
        "ratios": {name: round(r["wall_s"] / base, 2) for name, r in results.items() if name != "phasejax"},
        "max_final_state_diff": max(v for k, v in subset.items() if k != "scipy_dop853"),
        "final_state_diff_vs_scipy": subset,
        "fraction_within_tolerance_of_phasejax": agreement,
        "tolerance": TOLERANCE,
    }


# -- the phase-diagram workload ----------------------------------------------------

def run_phase_diagram_benchmark(job_path, rows: int | None = None, log=print, w1_size: tuple | None = None,
                                directory=None) -> dict:
    """A phase-diagram job's wall time over the wall time of W1's ``numba_rk4`` row, both
    measured in this process (the targets of docs/performance.md are this ratio: the
    machine's speed cancels). numba's W1 is timed once before the job and once after it, and the ratio
    uses the mean of the two: W1 alone moved by up to 25 % between runs, within one
    process too, and a drift of the machine's speed during the job then meets both sides
    (docs/performance.md, "Phase-diagram jobs against numba's W1").

    `rows` None: the job as shipped (its Hopf line, certification and borders, compiles
    included; the persistent compilation cache as it is), its wall time from
    `run_job`'s start to its summary. `rows` = K: K rows of the job's grid, evenly
    spaced over its first axis (each seeded from the one before, as in a whole run),
    without the Hopf line and borders, after a warm-up job of one other row (the one
    nearest the middle of the axis) that pays the compiles; the wall time is
    extrapolated to the whole grid as measured × rows / K
    (steady state: compiles, Hopf line and borders not counted). `w1_size` =
    (trajectories, t1) shrinks W1 (tests); `directory` is where the job's store goes (a
    temporary folder by default)."""
    import tempfile

    import yaml

    from .attractors import default_box, sample_box
    from .config import parse_job
    from .models import get_model
    from .sweeps import run_job

    n, t1 = w1_size or (4096, 600.0)
    model = get_model("barrel1")
    params = model.default_params()
    y0 = sample_box(model, default_box(model, params, scaled=False), n, seed=0)
    log("bench: numba_rk4 (W1) ...")
    numba_natural, _ = _numba_kernels()
    _, steps, numba_before, numba_compile, _ = _numba(numba_natural, params, y0, t1)
    log(f"bench: numba_rk4: {numba_before:.2f} s")

    spec = yaml.safe_load(open(job_path).read())
    if spec.get("kind") != "phase_diagram":
        raise ValueError(f"{job_path}: a phase_diagram job is needed (kind: {spec.get('kind')!r})")
    spec = dict(spec, output={"figures": False})
    whole = parse_job(spec)
    first = list(whole.grid)[0]
    axis = whole.grid[first].array()
    measured_rows = len(axis)
    if rows is not None:
        if not 1 <= rows < len(axis):
            raise ValueError(f"rows = {rows}: between 1 and {len(axis) - 1} (or None for the whole job)")
        picked = np.unique(np.round(np.linspace(0, len(axis) - 1, rows)).astype(int))
        # the warm-up row pays the compiles: the unmeasured row nearest the middle of the
        # axis, where the job's kinds of attractor (and so its compiled helpers) are likely
        # all met; an edge row may have none of them, and the measured rows then paid them
        spare = min((i for i in range(len(axis)) if i not in picked), key=lambda i: abs(i - (len(axis) - 1) / 2))
        measured_rows = len(picked)
        part = dict(spec, hopf_line=False, borders=None)

        def rows_job(indices, name):
            return parse_job(dict(part, name=name, grid=dict(spec["grid"], **{first: {
                "values": [float(axis[i]) for i in indices]}})))

        job, warm = rows_job(picked, f"{whole.name}_rows"), rows_job([spare], f"{whole.name}_warmup")
    else:
        job, warm = whole, None

    with tempfile.TemporaryDirectory(dir=directory) as folder:
        if warm is not None:
            log(f"bench: warm-up: row {spare} of {whole.name} ...")
            run_job(warm, folder, log=lambda _: None)
        log(f"bench: {job.name} ({measured_rows} of {len(axis)} rows) ...")
        start = time.perf_counter()
        _, summary = run_job(job, folder, log=lambda _: None)
        wall = time.perf_counter() - start
    log("bench: numba_rk4 (W1) again ...")
    _, _, numba_after, _, _ = _numba(numba_natural, params, y0, t1)
    log(f"bench: numba_rk4: {numba_after:.2f} s")
    numba_wall = 0.5 * (numba_before + numba_after)
    scale = len(axis) / measured_rows
    estimate = wall * scale
    borders = summary["borders_s"]
    return {
        "job": whole.name, "rows": len(axis), "rows_measured": measured_rows, "whole_job": rows is None,
        "phase_diagram_wall_s": round(wall, 3), "phase_diagram_wall_extrapolated_s": round(estimate, 3),
        "trajectories_measured": summary["trajectories_now"],
        # the whole job's borders (None with --rows: not computed), and the ratio without them
        "borders_s": borders,
        "ratio_without_borders": None if borders is None else round((wall - borders) / numba_wall, 3),
        # four significant figures, not three decimals: a small W1 runs in well under a millisecond
        "numba_rk4": {"wall_s": float(f"{numba_wall:.4g}"),
                      "runs_s": [float(f"{w:.4g}") for w in (numba_before, numba_after)],
                      "compile_s": round(numba_compile, 3), "steps": steps, "n_trajectories": n, "t1": t1},
        "ratio": round(estimate / numba_wall, 3),
        "machine": _machine(),
    }


# -- the pendulum against pyBasin ---------------------------------------------------

PENDULUM_MODEL = "examples/torqued_pendulum.py:TorquedPendulum"
PYBASIN_SCRIPT = "scripts/pybasin_pendulum.py"


# Runs the command given as its arguments, passes its stdout through and appends the peak
# resident memory of that command alone (its own children's rusage: the command is its only child).
_PEAK_WRAPPER = ("import resource, subprocess, sys; r = subprocess.run(sys.argv[1:]); "
                 "sys.stderr.write(f'\\npeak_kb={resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss}'); "
                 "sys.exit(r.returncode)")


def _run_measured(command: list[str], cwd) -> tuple[str, float, float]:
    """Run `command`; (its stdout, wall s, peak resident MB of that process alone)."""
    import subprocess
    import sys

    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", _PEAK_WRAPPER, *command], cwd=cwd, capture_output=True, text=True)
    wall = time.perf_counter() - start
    err, _, peak = done.stderr.rpartition("\npeak_kb=")
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command[:4])} ... failed ({done.returncode}): {err.strip()[-500:]}")
    return done.stdout, wall, int(peak) / 1024


def run_pendulum_benchmark(n: int = 10_000, peer_python: str | None = None, log=print, dt: float = 0.05,
                           window: float = 40.0, seed: int = 0) -> dict:
    """pyBasin's pendulum (`examples/torqued_pendulum.py`) through `phasejax attractors`
    and through pyBasin (`scripts/pybasin_pendulum.py`, in the interpreter `peer_python`:
    pyBasin needs its own Python), one after the other, each in a process of its own
    whose wall time and peak memory are measured. pyBasin is skipped with a reason when
    no peer interpreter is given (or PHASEJAX_PYBASIN_PYTHON names none)."""
    import json
    import math
    import pathlib
    import sys

    root = pathlib.Path(__file__).resolve().parents[1]
    if not (root / PENDULUM_MODEL.split(":")[0]).exists():
        raise ValueError(f"{PENDULUM_MODEL.split(':')[0]} not found beside the package: run from a checkout")
    command = [sys.executable, "-m", "phasejax.cli", "attractors", "--model", PENDULUM_MODEL, "--n-ic", str(n),
               "--seed", str(seed), "--dt", str(dt), "--window", str(window), "--quiet", "--json",
               "--yes"]  # a measurement asked for: the worst-case guard does not apply
    log(f"bench: phasejax attractors on {n} pendulum initial conditions ...")
    out, wall, peak = _run_measured(command, root)
    doc = json.loads(out)
    rest = next(a for a in doc["attractors"] if a["kind"] == "fixpoint")
    rotation = next(a for a in doc["attractors"] if a["kind"] == "rolling")
    mine = {"process_wall_s": round(wall, 2), "wall_s": doc["stats"]["wall_s"], "peak_rss_mb": round(peak, 1),
            "rest_basin": rest["basin_fraction"], "rest_basin_se": rest["basin_fraction_se"],
            "rest_state": rest["state"], "rotation_period": rotation["period"],
            "rotation_max_multiplier": rotation["max_multiplier"], "rotation_certified": rotation["certified"],
            "settled_time_median": doc["stats"]["settled_time_median"], "dt": dt, "window": window}
    log(f"bench: phasejax: {mine}")
    peer_python = peer_python or os.environ.get("PHASEJAX_PYBASIN_PYTHON")
    if not peer_python:
        peer = {"skipped": "no pyBasin interpreter: --peer-python or PHASEJAX_PYBASIN_PYTHON "
                           "(docs/performance.md says how to make one)"}
    else:
        log(f"bench: pyBasin on {n} pendulum initial conditions ...")
        out, wall, peak = _run_measured([peer_python, PYBASIN_SCRIPT, "--n", str(n), "--seed", str(seed)], root)
        result = json.loads(out)
        peer = dict(result, process_wall_s=round(wall, 2), peak_rss_mb=round(peak, 1))
        log(f"bench: pyBasin: {peer}")
    out = {"workload": {"name": "pendulum", "model": PENDULUM_MODEL, "n": n, "seed": seed, "machine": _machine()},
           "phasejax": mine, "pybasin": peer}
    if "skipped" not in peer:
        fp = peer["basin_stability"]["FP"]
        se = math.sqrt(mine["rest_basin_se"] ** 2 + fp * (1 - fp) / n)
        out.update(ratio=round(peer["wall_s"] / mine["wall_s"], 2),
                   process_ratio=round(peer["process_wall_s"] / mine["process_wall_s"], 2),
                   rest_basin_sigma=round(abs(mine["rest_basin"] - fp) / se, 2))
    return out
