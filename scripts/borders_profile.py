"""Where a phase-diagram job's borders spend their time: compiled calls, their counts and iterations.

    python scripts/borders_profile.py [--job configs/quick.yaml] [--store DIR] [--empty-cache]

Runs the job's map without its borders into a temporary folder (or reads a finished store,
`--store`), then computes its borders (`sweeps.borders.compute_borders`) with every call of the
tracer's problems timed: the branch's corrector, tangent and point, and the border curves'
corrector, Jacobian, test-function matrices, domain check and test functions. With
`--empty-cache` the process starts with an empty compilation cache (as a new machine does) and
the compile and trace time of each compiled function is reported too. Numbers in
docs/performance.md, "Where the borders spend their time".
"""

from __future__ import annotations

import argparse
import collections
import os
import sys
import tempfile
import time


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--job", default="configs/quick.yaml")
    parser.add_argument("--store", help="a finished store of the job (default: run its map first)")
    parser.add_argument("--empty-cache", action="store_true", help="start with an empty compilation cache")
    args = parser.parse_args(argv)
    if args.empty_cache:
        os.environ["PHASEJAX_CACHE_DIR"] = tempfile.mkdtemp(prefix="phasejax-cache-")

    import jax.monitoring
    import numpy as np
    import xarray as xr

    import phasejax._exported as exported
    from phasejax.config import load_job
    from phasejax.cycles import continuation, curves
    from phasejax.models import get_model
    from phasejax.sweeps import run_job
    from phasejax.sweeps.borders import compute_borders

    job = load_job(args.job)
    model = get_model(job.model)
    if args.store:
        ds = xr.open_zarr(args.store).load()
    else:
        directory = tempfile.mkdtemp(prefix="borders-profile-")
        ds, _ = run_job(job.model_copy(update={"borders": None}), directory, log=lambda line: None)

    # compile and trace time, by the compiled function being built (exported functions only)
    building, compile_time = ["other"], collections.defaultdict(float)

    def listener(event, seconds, **_):
        if event.endswith(("backend_compile_duration", "jaxpr_trace_duration")):
            compile_time[(building[0], event.rsplit("/", 1)[-1].split("_")[1])] += seconds

    jax.monitoring.register_event_duration_secs_listener(listener)
    export = exported._exported

    def naming(fun, name, *rest):
        building[0] = ".".join(name.split(".")[-2:])
        return export(fun, name, *rest)

    exported._exported = naming

    calls = collections.defaultdict(list)

    def timed(cls, method, tag):
        original = getattr(cls, method)

        def wrapper(self, *a, **k):
            start = time.perf_counter()
            out = original(self, *a, **k)
            calls[tag].append((time.perf_counter() - start, out[2] if tag.endswith("correct") else None,
                               out[1] if tag.endswith("correct") else None))
            return out

        setattr(cls, method, wrapper)

    for method in ("correct", "tangent", "point"):
        timed(continuation.CycleBranch, method, f"branch {method}")
    for method in ("correct", "jacobian", "info", "outside", "tests"):
        timed(curves._Curve, method, f"curve {method}")

    start = time.perf_counter()
    found, segments, _ = compute_borders(job, ds, model, log=lambda line: None)
    wall = time.perf_counter() - start
    traced = [c for c in found if c.same_as is None and len(c.period) > 1]
    print(f"{args.job}: borders {wall:.1f} s, {len(traced)} curves traced ({sum(len(c.period) for c in traced)} "
          f"points), {len(segments)} stable segments")
    print(f"{'call':18s} {'n':>6s} {'total s':>8s} {'median ms':>10s}  iterations")
    for tag, rows in calls.items():
        seconds = np.array([r[0] for r in rows])
        line = f"{tag:18s} {len(rows):6d} {seconds.sum():8.1f} {1e3 * np.median(seconds):10.1f}"
        if rows[0][1] is not None:
            iterations, ok = np.array([r[1] for r in rows]), np.array([r[2] for r in rows])
            line += f"  mean {iterations.mean():.2f}, median {np.median(iterations):.0f}; {int((~ok).sum())} failed"
        print(line)
    if compile_time:
        print(f"compile and trace (s), by compiled function; in all {sum(compile_time.values()):.1f} s")
        for (name, kind), seconds in sorted(compile_time.items(), key=lambda kv: -kv[1])[:16]:
            print(f"  {seconds:6.2f}  {kind:8s} {name}")


if __name__ == "__main__":
    sys.exit(main())
