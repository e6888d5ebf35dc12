"""Regenerate the mode figures of docs/modes.md into docs/figures/.

For each parameter point the attractor catalogue (the same call as
`phasejax attractors` at its defaults: 256 starts, seed 0, every cycle
certified by Newton) gives a state on each mode; each mode is then integrated
(tsit5, tolerances 1e-8, like `phasejax simulate`) for a short transient and
a window of a few periods, which the figure draws:

- modes_fig4_a1.9_eps0.25.png: the one-rod barrel's three coexisting modes
  at (1.9, 0.25): rolling 1:1, rolling 1:3 and the 0:1 cycle (paper, Fig. 4);
- modes_fig6_a1.9_eps0.019-0.015.png: the slow modes at ε = 0.019 / 0.017 /
  0.015 (paper, Fig. 6);
- modes_fig9_barrel2_a1.9.png: the two-rod barrel's rolling 1:1 and
  1:3 at (1.9, 1.0) and its 1:3 at (1.9, 0.5), with the (x_1, x_2) plane
  (paper, Fig. 9);
- mode_1to1_a1.9_eps0.25.gif: an animation of the 1:1 mode at (1.9, 0.25);
- modes.json: the numbers quoted in docs/modes.md.

Run from the repository's root: ``python scripts/mode_figures.py`` (about
45 s on 2 shared cores, the two-rod catalogue most of it). ``--only fig4`` (or
fig6, fig9, gif) redoes one; ``--out DIR`` writes elsewhere.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from phasejax import flow
from phasejax.attractors import catalogue
from phasejax.models import get_model
from phasejax.plotting import animate_barrel, plot_modes

OUT = Path(__file__).resolve().parents[1] / "docs" / "figures"
SOLVER = flow.Solver(method="tsit5", rtol=1e-8, atol=1e-8)
TRANSIENT = 50.0  # s integrated from the catalogue's state before the window

# (kind, label or None for any, direction): the entries each figure shows, in order
FIG4 = ("barrel1", 1.9, [(0.25, "rolling", "1:1", 1), (0.25, "rolling", "1:3", 1), (0.25, "cycle", "0:1", 0)])
FIG6 = ("barrel1", 1.9, [(0.019, "rolling", "1:1", 1), (0.019, "backforth_stationary", None, 0),
                         (0.017, "backforth_stationary", None, 0), (0.015, "backforth_drifting", None, 1)])
FIG9 = ("barrel2", 1.9, [(1.0, "rolling", "1:1", 1), (1.0, "rolling", "1:3", 1), (0.5, "rolling", "1:3", 1)])

_catalogues: dict = {}


def _catalogue(model, a, eps):
    key = (model.name, a, eps)
    if key not in _catalogues:
        start = time.perf_counter()
        _catalogues[key] = catalogue(model, model.default_params().replace(a=a, eps=eps))
        print(f"catalogue {key}: {time.perf_counter() - start:.1f} s", flush=True)
    return _catalogues[key]


def _pick(cat, kind, label, direction):
    found = [e for e in cat.attractors if e.kind == kind and (label is None or e.label == label)
             and e.direction == direction and e.certified in ("stable", None)]
    if not found:
        raise LookupError(f"no {kind} {label or ''} (direction {direction}) in the catalogue: "
                          + ", ".join(f"{e.kind} {e.label} {e.direction}" for e in cat.attractors))
    return max(found, key=lambda e: e.basin_fraction)


def _window(model, params, entry):
    """The mode over a few of its periods (or 60 s where it has none)."""
    if entry.period:
        n = 3 if entry.period < 5 else 2
        length = n * entry.period
    else:
        length = 60.0
    save_dt = min(0.02, length / 1500)
    res = flow.integrate(model, params, entry.state, TRANSIENT + length, window=length, save_dt=save_dt,
                         solver=SOLVER)
    assert flow.Status(int(res.status)).label == "ok", res
    t, ys = np.asarray(res.window_t), np.asarray(res.window)
    return t, ys, float(model.mean_velocity(ys[0], ys[-1], t[-1] - t[0], params))


def _name(entry, eps):
    kind = {"rolling": "rolling", "cycle": "cycle (at rest)", "backforth_stationary": "back-and-forth, stationary",
            "backforth_drifting": "back-and-forth, drifting"}.get(entry.kind, entry.kind)
    text = f"ε = {eps}: {kind} {entry.label or ''}".rstrip()
    if entry.period:
        text += f", T = {entry.period:.3f} s"
    return text


def mode_figure(spec, path, title, numbers):
    name, a, rows = spec
    model = get_model(name)
    modes = []
    for eps, kind, label, direction in rows:
        params = model.default_params().replace(a=a, eps=eps)
        entry = _pick(_catalogue(model, a, eps), kind, label, direction)
        t, ys, window_v = _window(model, params, entry)
        mean_v = entry.mean_velocity if entry.mean_velocity is not None else window_v
        modes.append({"t": t, "ys": ys, "name": _name(entry, eps), "mean_velocity": mean_v, "params": params})
        numbers.append({"figure": path.name, "model": name, "a": a, "eps": eps, "kind": entry.kind,
                        "label": entry.label, "direction": entry.direction, "period": entry.period,
                        "mean_velocity": entry.mean_velocity, "window_mean_velocity": round(window_v, 6),
                        "window": [float(t[0]), float(t[-1])], "amplitude": entry.amplitude,
                        "basin_fraction": entry.basin_fraction, "certified": entry.certified,
                        "max_multiplier": entry.max_multiplier, "state": [round(v, 6) for v in entry.state]})
    plot_modes(model, model.default_params().replace(a=a), modes, title=title, path=path)
    print(f"wrote {path}", flush=True)


def mode_gif(path, numbers):
    model = get_model("barrel1")
    params = model.default_params().replace(a=1.9, eps=0.25)
    entry = _pick(_catalogue(model, 1.9, 0.25), "rolling", "1:1", 1)
    start = time.perf_counter()
    result = animate_barrel(model, params, entry.state, 3 * entry.period, path, fps=20, settle=TRANSIENT)
    numbers.append({"figure": path.name, "model": "barrel1", "a": 1.9, "eps": 0.25, "label": entry.label,
                    "frames": result.frames, "fps": result.fps, "mean_velocity": round(result.mean_velocity, 6),
                    "seconds_to_make": round(time.perf_counter() - start, 2), "bytes": path.stat().st_size})
    print(f"wrote {path} ({result.frames} frames, {path.stat().st_size / 1e3:.0f} kB)", flush=True)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", choices=["fig4", "fig6", "fig9", "gif"], action="append")
    parser.add_argument("--out", type=Path, default=OUT, help="Folder for the figures and modes.json "
                        "(default: docs/figures).")
    args = parser.parse_args(argv)
    only = set(args.only or ["fig4", "fig6", "fig9", "gif"])
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    numbers_path = out / "modes.json"
    old = json.loads(numbers_path.read_text()) if numbers_path.exists() else []
    numbers: list = []
    jobs = {
        "fig4": lambda: mode_figure(FIG4, out / "modes_fig4_a1.9_eps0.25.png",
                                    "one-rod barrel, a = 1.9, ε = 0.25: the three coexisting modes", numbers),
        "fig6": lambda: mode_figure(FIG6, out / "modes_fig6_a1.9_eps0.019-0.015.png",
                                    "one-rod barrel, a = 1.9: the slow modes at ε = 0.019, 0.017 and 0.015",
                                    numbers),
        "fig9": lambda: mode_figure(FIG9, out / "modes_fig9_barrel2_a1.9.png",
                                    "two-rod barrel, a = 1.9: rolling 1:1 and 1:3 at ε = 1.0, 1:3 at ε = 0.5", numbers),
        "gif": lambda: mode_gif(out / "mode_1to1_a1.9_eps0.25.gif", numbers),
    }
    files = {"fig4": "modes_fig4_a1.9_eps0.25.png", "fig6": "modes_fig6_a1.9_eps0.019-0.015.png",
             "fig9": "modes_fig9_barrel2_a1.9.png", "gif": "mode_1to1_a1.9_eps0.25.gif"}
    for job in ["fig4", "fig6", "fig9", "gif"]:
        if job in only:
            jobs[job]()
    redone = {files[j] for j in only}
    kept = [row for row in old if row["figure"] not in redone]
    order = list(files.values())  # the figures' order, whichever were redone
    rows = sorted(kept + numbers, key=lambda row: order.index(row["figure"]))
    numbers_path.write_text(json.dumps(rows, indent=1) + "\n")
    print(f"wrote {numbers_path}")


if __name__ == "__main__":
    main()
