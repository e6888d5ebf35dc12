"""How much work XLA's CPU backend does in one step of the streaming search and of `integrate`.

Both engines run a compiled loop whose innermost body is one RK step of every lane. On
the CPU backend each loop fusion in that body is a pass over the lanes (its inputs read,
its output written), so the step's cost follows the number of fusions more than the
number of operations in them. This script compiles both loops for a model, finds the
innermost while body with the most fusions in each compiled program, and prints its
fusions, the HLO operations inside them (nested computations counted) and the
dynamic-update-slices (the rows a step writes to the block buffers):

    python scripts/step_fusions.py [--models barrel1,pendulum] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import re

import phasejax._jaxconfig  # noqa: F401  (float64, before jax is used)
from phasejax import flow
from phasejax.attractors import MappingOptions, stream
from phasejax.attractors.sampling import default_box, sample_box
from phasejax.models import get_model
from phasejax.models.loading import load_model

ROOT = pathlib.Path(__file__).resolve().parents[1]
MODELS = {"pendulum": (lambda: load_model(str(ROOT / "examples/torqued_pendulum.py") + ":TorquedPendulum"), 0.05),
          "barrel1": (lambda: get_model("barrel1"), 0.01), "barrel2": (lambda: get_model("barrel2"), 0.01)}


def _computations(text: str) -> dict[str, str]:
    out = {}
    for block in re.split(r"\n(?=\S.*\{\n)", text):
        match = re.match(r"(?:ENTRY )?%(\S+) ", block)
        if match:
            out[match.group(1)] = block
    return out


def _ops(comps: dict[str, str], name: str) -> int:
    block = comps[name]
    return len(re.findall(r"^\s+\S+ = ", block, re.M)) + sum(
        _ops(comps, sub) for sub in re.findall(r"calls=%(\S+?)[,}\s]", block) if sub in comps)


def innermost_step(text: str) -> dict:
    """The innermost while body (one containing no while) with the most loop fusions."""
    comps = _computations(text)
    bodies = set(re.findall(r"body=%(\S+?)[,}\s]", text))
    best = None
    for name in bodies:
        block = comps.get(name, "")
        if " while(" in block:
            continue
        fusions = re.findall(r"= \S+ fusion\(.*?calls=%(\S+?)[,}\s]", block)
        row = {"fusions": len(fusions), "ops": sum(_ops(comps, f) for f in fusions if f in comps),
               "dynamic_update_slices": sum("dynamic-update-slice" in comps.get(f, "") for f in fusions)
               + len(re.findall(r"= \S+ dynamic-update-slice\(", block))}
        if best is None or row["fusions"] > best["fusions"]:
            best = row
    return best or {"fusions": 0, "ops": 0, "dynamic_update_slices": 0}


def _captured(module, name: str, run) -> str:
    """The compiled text of the program `module.name(...)` returns, captured while `run()` calls it."""
    original = getattr(module, name)
    texts = []

    def spy(*key):
        fn = original(*key)

        def call(*args):
            if not texts:
                texts.append(fn.lower(*args).compile().as_text())
            return fn(*args)
        return call

    setattr(module, name, spy)
    try:
        run()
    finally:
        setattr(module, name, original)
    return texts[0]


def measure(name: str) -> dict:
    make, dt = MODELS[name]
    model = make()
    params = model.default_params()
    y0 = sample_box(model, default_box(model, params), 2048, 5)
    options = MappingOptions(t_transient=10.0, window=40.0, max_time=50.0, settle_tol=1e-14,
                             solver=flow.RungeKutta(dt=dt))
    settings = dataclasses.replace(options.stream(), lanes=1024)
    searched = _captured(stream, "_compiled", lambda: stream.stream_search(model, params, y0, settings))
    integrated = _captured(flow, "_rk_compiled", lambda: flow.integrate(model, params, y0, 10.0,
                                                                        solver=flow.RungeKutta(dt=dt),
                                                                        chunk_size=len(y0)))
    return {"model": name, "stream": innermost_step(searched), "integrate": innermost_step(integrated)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--models", default="barrel1,pendulum")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = [measure(m) for m in args.models.split(",")]
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    for row in rows:
        s, i = row["stream"], row["integrate"]
        print(f"{row['model']}: one step of the stream {s['fusions']} loop fusions ({s['ops']} ops, "
              f"{s['dynamic_update_slices']} buffer rows written), of integrate {i['fusions']} ({i['ops']} ops)")


if __name__ == "__main__":
    main()
