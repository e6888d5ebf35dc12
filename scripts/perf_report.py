"""The measurements of docs/performance.md: run them, save their JSON, write the page's tables.

    python scripts/perf_report.py [--quick] [--only w1,stream,...] [--pendulum N [--peer-python PATH]]
    python scripts/perf_report.py --from-json docs/figures/perf       # tables from saved JSON, nothing run

Every measurement is one command (`phasejax bench ...`, `scripts/stream_step_cost.py`, or this
script's own `--measure NAME` for the engine, accuracy and memory figures), run in a process of
its own; its JSON is saved as `<results>/<name>.json` with the command, the machine and the date
(`<name>_quick.json` for the cheaper variant that `--quick` runs). The tables go into the page
between `<!-- perf_report: TABLE -->` and `<!-- /perf_report -->`, replacing what was there, so a
rerun refreshes the numbers in place. A table shows a measurement's full variant where one is
saved, else its quick variant (labelled as such), else says which command measures it.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import pathlib
import re
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "performance.md"
RESULTS = ROOT / "docs" / "figures" / "perf"


#: a command's prefix that runs it with an empty compilation cache, as on a new machine
EMPTY_CACHE = "PHASEJAX_CACHE_DIR=$(mktemp -d)"
#: the phase-diagram table's rows
PHASE_DIAGRAM_ROWS = ("quick_job", "quick_job_empty_cache", "fig2_rows", "fig2_job")

# name: (table, full command, quick command or None); a command is what a reader types
MEASUREMENTS = {
    "w1": ("w1", "phasejax bench --json", "phasejax bench --quick --json"),
    "quick_job": ("phase_diagram", "phasejax bench --phase-diagram configs/quick.yaml --json",
                  "phasejax bench --phase-diagram configs/quick.yaml --rows 4 --json"),
    "quick_job_empty_cache": ("phase_diagram",
                       f"{EMPTY_CACHE} phasejax bench --phase-diagram configs/quick.yaml --json", None),
    "fig2_rows": ("phase_diagram", "phasejax bench --phase-diagram configs/fig2_phase_diagram.yaml --rows 5 --json",
                  None),
    "fig2_job": ("phase_diagram", "phasejax bench --phase-diagram configs/fig2_phase_diagram.yaml --json", None),
    "stream": ("stream", "python scripts/stream_step_cost.py --json",
               "python scripts/stream_step_cost.py --n 2048 --seconds 100 --repeats 2 --json"),
    "engine": ("engine", "python scripts/perf_report.py --measure engine", None),
    "accuracy": ("accuracy", "python scripts/perf_report.py --measure accuracy", None),
    "memory": ("memory", "python scripts/perf_report.py --measure memory", None),
    "pendulum": ("pendulum", "phasejax bench --pendulum {n} --json", None),
}
TABLES = ("w1", "phase_diagram", "stream", "pendulum", "engine", "accuracy", "memory")


# -- the measurements this script makes itself (`--measure NAME`) --------------------------

def _engine() -> dict:
    """Million trajectory-steps/s of the RK4 kernel (W1's starts, 20 s) on 1 and on all host devices
    (median of five calls)."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    from phasejax import flow
    from phasejax.attractors import default_box, sample_box
    from phasejax.models import get_model

    model = get_model("barrel1")
    params0 = model.default_params()
    rows = []
    for n, dtype in ((512, jnp.float64), (4096, jnp.float64), (4096, jnp.float32)):
        y0 = sample_box(model, default_box(model, params0, scaled=False), n, seed=0)
        steps = 2000
        params = params0.broadcast((n,), dtype)
        args = (params, jnp.asarray(y0.T, dtype=dtype), jnp.asarray(0.01, dtype=dtype), jnp.int32(steps), jnp.int32(1))
        row = {"n": n, "dtype": jnp.dtype(dtype).name}
        for devices in sorted({1, len(flow.host_devices())}):
            run = flow.RungeKutta().compiled(model, 0, devices)
            jax.block_until_ready(run(*args[:3], jnp.int32(1), jnp.int32(1)))
            times = []
            for _ in range(5):
                start = time.perf_counter()
                jax.block_until_ready(run(*args))
                times.append(time.perf_counter() - start)
            row[f"{devices}_devices_M_per_s"] = round(n * steps / float(np.median(times)) / 1e6, 2)
        rows.append(row)
    return {"rows": rows, "host_devices": len(flow.host_devices()), "t1": 20.0, "dt": 0.01}


def _accuracy(n: int = 64) -> dict:
    """Final-state error (max over coordinates) of RK4 against Tsit5 at rtol = atol = 1e-12."""
    import jax.numpy as jnp
    import numpy as np

    import phasejax
    from phasejax.attractors import default_box, sample_box
    from phasejax.models import get_model

    model = get_model("barrel1")
    params = model.default_params()
    y0 = sample_box(model, default_box(model, params, scaled=False), n, seed=1)
    variants = (("RK4 dt = 0.02", dict(solver=phasejax.Solver(dt=0.02))),
                ("RK4 dt = 0.01 (default)", dict(solver=phasejax.Solver(dt=0.01))),
                ("RK4 dt = 0.005", dict(solver=phasejax.Solver(dt=0.005))),
                ("RK4 dt = 0.01, float32", dict(dtype=jnp.float32)))
    out = {label: {} for label, _ in variants}
    for t1 in (5.0, 60.0):
        reference = phasejax.integrate(model, params, y0, t1,
                                       solver=phasejax.Solver(method="tsit5", rtol=1e-12, atol=1e-12))
        for label, kwargs in variants:
            r = phasejax.integrate(model, params, y0, t1, **kwargs)
            d = np.max(np.abs(r.final_state.astype(float) - reference.final_state), axis=1)
            out[label][f"t{t1:g}"] = {"median": float(np.median(d)), "max": float(np.max(d))}
    return {"n": n, "errors": out}


# VmHWM of the child itself: getrusage's ru_maxrss would carry the parent's peak over fork and exec
_MEMORY_CHILD = """
import numpy as np, phasejax
from phasejax.models import get_model
m = get_model("barrel1")
y0 = np.random.default_rng(0).uniform(-0.4, 0.4, size=({n}, 5))
phasejax.integrate(m, m.default_params(), y0, t1=5.0)
print(next(int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmHWM")) // 1024)
"""


def _memory() -> dict:
    """Peak resident memory of a process that integrates N trajectories to t = 5 s (final states only)."""
    rows = []
    for n in (4096, 40960):
        run = subprocess.run([sys.executable, "-c", _MEMORY_CHILD.format(n=n)], capture_output=True, text=True,
                             check=True)
        rows.append({"n": n, "peak_mb": int(run.stdout.split()[-1])})
    return {"rows": rows, "ratio": round(rows[1]["peak_mb"] / rows[0]["peak_mb"], 3)}


OWN = {"engine": _engine, "accuracy": _accuracy, "memory": _memory}


# -- running and saving ------------------------------------------------------------------

def _argv(command: str) -> tuple[list[str], dict]:
    """The argument vector of a command, and its environment (the `EMPTY_CACHE` prefix: a new
    empty folder as the compilation cache)."""
    env = dict(os.environ)
    if command.startswith(EMPTY_CACHE + " "):
        env["PHASEJAX_CACHE_DIR"] = tempfile.mkdtemp(prefix="phasejax-cache-")
        command = command[len(EMPTY_CACHE) + 1:]
    return _words(command), env


def _words(command: str) -> list[str]:
    words = command.split()
    if words[0] == "phasejax":
        return [sys.executable, "-m", "phasejax", *words[1:], "--quiet"]
    if words[0] == "python":
        return [sys.executable, *words[1:]]
    raise ValueError(f"command {command!r}: starts with phasejax or python")


def _json(stdout: str):
    """A command's JSON: its whole stdout (indented JSON), else its last line (after other output)."""
    try:
        return json.loads(stdout)
    except json.JSONDecodeError:
        return json.loads(stdout.strip().splitlines()[-1])


def run_measurement(name: str, quick: bool, results: pathlib.Path, pendulum: int, peer_python: str | None) -> None:
    """Run one measurement's command and save its JSON record; a failure is reported, not raised."""
    from phasejax.bench import _machine

    _, full, cheap = MEASUREMENTS[name]
    command = cheap if quick and cheap else full
    command = command.format(n=pendulum)
    argv, env = _argv(command)
    if name == "pendulum" and peer_python:
        argv += ["--peer-python", peer_python]
    print(f"perf_report: {command} ...", file=sys.stderr, flush=True)
    start = time.perf_counter()
    done = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        print(f"perf_report: {name} failed ({done.returncode}): {done.stderr.strip()[-800:]}", file=sys.stderr)
        return
    record = {"name": name, "command": command, "variant": "quick" if command == cheap else "full",
              "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d"),
              "machine": _machine(), "command_wall_s": round(wall, 1),
              "result": _json(done.stdout)}
    results.mkdir(parents=True, exist_ok=True)
    path = results / f"{name}{'_quick' if record['variant'] == 'quick' else ''}.json"
    path.write_text(json.dumps(record, indent=1) + "\n")
    print(f"perf_report: {name}: {wall:.0f} s, saved {path.relative_to(ROOT)}", file=sys.stderr, flush=True)


def _load(results: pathlib.Path, name: str):
    """The saved record of `name`: its full variant where saved, else its quick one, else None."""
    for suffix in ("", "_quick"):
        path = results / f"{name}{suffix}.json"
        if path.exists():
            return json.loads(path.read_text())
    return None


# -- the tables --------------------------------------------------------------------------

def _fmt(v, digits=3):
    if v is None:
        return "–"
    if isinstance(v, float) and (abs(v) >= 1e4 or (v != 0 and abs(v) < 1e-2)):
        return f"{v:.1e}"
    return f"{v:.{digits}g}" if isinstance(v, float) else str(v)


def _source(record: dict) -> str:
    m = record["machine"]
    line = (f"Measured {record['date']} by `{record['command']}` on {m['cores']} cores ({m['cpu']}), "
            f"Python {m['python']}.")
    if record["variant"] == "quick":
        full = MEASUREMENTS[record["name"]][1]
        line += f" This is the quick variant; `{full}` (`python scripts/perf_report.py --only {record['name']}`) " \
                "measures the full one."
    return line


def _missing(name: str) -> str:
    script = f"python scripts/perf_report.py --only {name}" + (" --pendulum N" if name == "pendulum" else "")
    return f"Not measured on this machine yet: `{MEASUREMENTS[name][1].format(n='N')}` (`{script}`) measures it."


def _w1(record: dict) -> list[str]:
    r = record["result"]
    w = r["workload"]
    lines = [f"W1: {w['n_trajectories']} barrel1 trajectories, a = 1.9, ε = 0.25, to t = {w['t1']:g} s, "
             f"{w['dtype']}, {w['host_devices']} XLA host devices.", "",
             "| method | wall (s) | compile (s) | M traj-steps/s | wall / phasejax | peak RSS (MB) |",
             "| --- | ---: | ---: | ---: | ---: | ---: |"]
    for name, m in r["results"].items():
        scaled = f" (scaled from {m['trajectories_measured']})" if m["scaled"] else ""
        ratio = r["ratios"].get(name, 1.0)
        lines.append(f"| `{name}`{scaled} | {m['wall_s']:.2f} | {m['compile_s']:.2f} | "
                     f"{m['traj_steps_per_s'] / 1e6:.3g} | {ratio:.3g} | {_fmt(m['peak_rss_mb'], 4)} |")
    fractions = r["fraction_within_tolerance_of_phasejax"]
    agree = ", ".join(f"`{k}` {v:.3f}" for k, v in fractions.items() if k != "phasejax")
    lines += ["", f"Largest final-state difference from scipy's DOP853 on its subset: {r['max_final_state_diff']:.1e} "
              f"(tolerance {r['tolerance']:g}); fraction of the batch within the tolerance of phasejax's final "
              f"states: {agree}."]
    return lines


def _phase_diagram(records: dict) -> list[str]:
    lines = ["| job | what was timed | job (s) | extrapolated (s) | of it borders (s) | numba W1 (s) | ratio | "
             "ratio without borders | command |",
             "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | --- |"]
    notes = []
    for name in PHASE_DIAGRAM_ROWS:
        record = records.get(name)
        if record is None:
            notes.append(_missing(name))
            continue
        r = record["result"]
        what = "the whole job" if r["whole_job"] else f"{r['rows_measured']} of {r['rows']} rows"
        if record["command"].startswith(EMPTY_CACHE):
            what += ", empty compilation cache"
        runs = " / ".join(f"{w:.3g}" for w in r["numba_rk4"]["runs_s"])
        lines.append(f"| {r['job']} | {what} | {r['phase_diagram_wall_s']:.1f} | "
                     f"{r['phase_diagram_wall_extrapolated_s']:.1f} | {_fmt(r['borders_s'], 4)} | "
                     f"{r['numba_rk4']['wall_s']:.3g} ({runs}) | **{r['ratio']:.3g}** | "
                     f"{_fmt(r['ratio_without_borders'])} | `{record['command']}` |")
        notes.append(_source(record))
    return lines + [""] + notes


def _stream(record: dict) -> list[str]:
    lines = ["| model | dt (s) | lanes × seconds | stream, blocks of B steps | `integrate` | stream / integrate |",
             "| --- | ---: | --- | ---: | ---: | ---: |"]
    for row in record["result"]:
        rates = row["M_lane_steps_per_cpu_s"]
        b = row["block"]
        lines.append(f"| {row['model']} | {row['dt']:g} | {row['n']} × {row['seconds']:g} | "
                     f"{rates['stream']:.3g} (B = {b}) | {rates['integrate']:.3g} | "
                     f"{row['stream_over_integrate']:.3g} |")
    return ["Million lane-steps per CPU-second (both host devices' threads counted).", ""] + lines


def _pendulum(record: dict) -> list[str]:
    r = record["result"]
    mine, peer = r["phasejax"], r["pybasin"]
    lines = ["| N | phasejax run (s) | phasejax peak (MB) | rest basin | pyBasin run (s) | pyBasin peak (MB) | "
             "pyBasin rest basin | pyBasin / phasejax |", "| ---: | ---: | ---: | --- | ---: | ---: | --- | ---: |"]
    if "skipped" in peer:
        lines.append(f"| {r['workload']['n']} | {mine['wall_s']:.1f} | {mine['peak_rss_mb']:.0f} | "
                     f"{mine['rest_basin']:.4f} ± {mine['rest_basin_se']:.4f} | – | – | – | – |")
        return lines + ["", f"pyBasin skipped: {peer['skipped']}."]
    lines.append(f"| {r['workload']['n']} | {mine['wall_s']:.1f} | {mine['peak_rss_mb']:.0f} | "
                 f"{mine['rest_basin']:.4f} ± {mine['rest_basin_se']:.4f} | {peer['wall_s']:.1f} | "
                 f"{peer['peak_rss_mb']:.0f} | {peer['basin_stability']['FP']:.4f} | **{r['ratio']:.3g}** |")
    return lines + ["", f"The rest basins are {r['rest_basin_sigma']:.2g} σ apart."]


def _engine_table(record: dict) -> list[str]:
    r = record["result"]
    devices = r["host_devices"]
    lines = [f"| trajectories | dtype | 1 device (M traj-steps/s) | {devices} devices | gain |",
             "| ---: | --- | ---: | ---: | ---: |"]
    for row in r["rows"]:
        one, many = row["1_devices_M_per_s"], row[f"{devices}_devices_M_per_s"]
        lines.append(f"| {row['n']} | {row['dtype']} | {one:.3g} | {many:.3g} | {many / one:.2f} |")
    return lines


def _accuracy_table(record: dict) -> list[str]:
    r = record["result"]
    lines = [f"Final-state error (max over coordinates) against Tsit5 at rtol = atol = 1e-12, {r['n']} random "
             "W1 starts:", "",
             "| | t = 5 s median | t = 5 s max | t = 60 s median | t = 60 s max |",
             "| --- | ---: | ---: | ---: | ---: |"]
    for label, e in r["errors"].items():
        lines.append(f"| {label} | {e['t5']['median']:.1e} | {e['t5']['max']:.1e} | {e['t60']['median']:.1e} | "
                     f"{e['t60']['max']:.1e} |")
    return lines


def _memory_table(record: dict) -> list[str]:
    r = record["result"]
    lines = ["| trajectories | peak RSS (MB) |", "| ---: | ---: |"]
    lines += [f"| {row['n']} | {row['peak_mb']} |" for row in r["rows"]]
    return lines + ["", f"Ratio {r['ratio']:.2f}."]


RENDER = {"w1": _w1, "stream": _stream, "pendulum": _pendulum, "engine": _engine_table,
          "accuracy": _accuracy_table, "memory": _memory_table}


def render(table: str, results: pathlib.Path) -> str:
    if table == "phase_diagram":
        return "\n".join(_phase_diagram({n: _load(results, n) for n in PHASE_DIAGRAM_ROWS}))
    record = _load(results, table)
    if record is None:
        return _missing(table)
    return "\n".join(RENDER[table](record) + ["", _source(record)])


def write_page(results: pathlib.Path, page: pathlib.Path) -> None:
    text = page.read_text()
    for table in TABLES:
        pattern = re.compile(rf"(<!-- perf_report: {table} -->\n).*?(<!-- /perf_report -->)", re.S)
        if not pattern.search(text):
            raise SystemExit(f"{page}: no '<!-- perf_report: {table} -->' ... '<!-- /perf_report -->' markers")
        body = render(table, results)
        text = pattern.sub(lambda m: m.group(1) + body + "\n" + m.group(2), text)  # noqa: B023
    page.write_text(text)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="the cheaper variant of each measurement that has one")
    parser.add_argument("--only", default=None, help="comma-separated measurements: " + ",".join(MEASUREMENTS))
    parser.add_argument("--pendulum", type=int, default=None, metavar="N",
                        help="also pyBasin's pendulum from N initial conditions")
    parser.add_argument("--peer-python", default=None, help="the Python that has pyBasin (for --pendulum)")
    parser.add_argument("--results", type=pathlib.Path, default=RESULTS, help="where the JSON records go")
    parser.add_argument("--from-json", type=pathlib.Path, default=None, metavar="DIR",
                        help="run nothing: write the tables from the records in DIR")
    parser.add_argument("--page", type=pathlib.Path, default=PAGE)
    parser.add_argument("--measure", choices=sorted(OWN), default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.measure:
        print(json.dumps(OWN[args.measure]()))
        return
    if args.from_json is None:
        names = args.only.split(",") if args.only else [n for n in MEASUREMENTS if n != "pendulum"]
        unknown = [n for n in names if n not in MEASUREMENTS]
        if unknown:
            raise SystemExit(f"--only {','.join(unknown)}: not a measurement (one of {', '.join(MEASUREMENTS)})")
        if args.pendulum is not None and "pendulum" not in names:
            names.append("pendulum")
        if "pendulum" in names and args.pendulum is None:
            raise SystemExit("--only pendulum needs --pendulum N (the number of initial conditions)")
        if args.quick:
            names = [n for n in names if MEASUREMENTS[n][2] or n in OWN or n == "pendulum"]
        for name in names:
            run_measurement(name, args.quick, args.results, args.pendulum, args.peer_python)
    write_page(args.from_json or args.results, args.page)


if __name__ == "__main__":
    main()
