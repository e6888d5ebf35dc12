"""The streaming search's cost per lane-step against the plain RK4 engine's, side by side.

For each model, the same initial conditions run (a) through the streaming search
(`attractors/stream.py`) with a settle tolerance no trajectory meets, so every lane
integrates the same `--seconds` and the loop's bookkeeping runs as in a real search
(blocks of the model's own size); (b) through `flow.integrate` (RK4, no
bookkeeping). Cost is process CPU time (both host devices' threads), so the ratio
holds on a loaded machine too; printed are the medians of `--repeats` runs, in
million lane-steps per CPU-second.

    python scripts/stream_step_cost.py [--models pendulum,barrel1] [--n 2048] [--seconds 200] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import statistics
import time

from phasejax.attractors import MappingOptions, stream
from phasejax.attractors.sampling import default_box, sample_box
from phasejax.flow import RungeKutta, integrate
from phasejax.models import get_model
from phasejax.models.loading import load_model

ROOT = pathlib.Path(__file__).resolve().parents[1]
MODELS = {"pendulum": (lambda: load_model(str(ROOT / "examples/torqued_pendulum.py") + ":TorquedPendulum"), 0.05),
          "barrel1": (lambda: get_model("barrel1"), 0.01)}


def measure(name: str, n: int, seconds: float, repeats: int) -> dict:
    make, dt = MODELS[name]
    model = make()
    params = model.default_params()
    y0 = sample_box(model, default_box(model, params), n, 5)
    options = MappingOptions(t_transient=10.0, window=40.0, max_time=seconds, settle_tol=1e-14,
                             solver=RungeKutta(dt=dt))
    block = options.stream().block
    lane_steps = n * round(seconds / dt)

    def cpu(run):
        run()  # compiles
        times = []
        for _ in range(repeats):
            start = time.process_time()
            run()
            times.append(time.process_time() - start)
        return statistics.median(times)

    settings = dataclasses.replace(options.stream(), lanes=1024)
    rates = {"stream": lane_steps / cpu(lambda: stream.stream_search(model, params, y0, settings)) / 1e6,
             "integrate": lane_steps / cpu(lambda: integrate(model, params, y0, seconds, solver=RungeKutta(dt=dt),
                                                             chunk_size=n)) / 1e6}
    return {"model": name, "dt": dt, "n": n, "seconds": seconds, "block": block,
            "M_lane_steps_per_cpu_s": {k: round(v, 2) for k, v in rates.items()},
            "stream_over_integrate": round(rates["stream"] / rates["integrate"], 3)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--models", default="pendulum,barrel1")
    parser.add_argument("--n", type=int, default=2048)
    parser.add_argument("--seconds", type=float, default=200.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    out = [measure(m, args.n, args.seconds, args.repeats) for m in args.models.split(",")]
    if args.json:
        print(json.dumps(out, indent=1))
        return
    for row in out:
        r = row["M_lane_steps_per_cpu_s"]
        print(f"{row['model']} (dt {row['dt']} s, block {row['block']} steps): "
              + ", ".join(f"{k} {v} M/CPU-s" for k, v in r.items())
              + f"; stream / integrate {row['stream_over_integrate']}")


if __name__ == "__main__":
    main()
