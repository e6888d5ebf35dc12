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
- modes_tori_barrel2_a1.9_eps1.0.png: the two-rod barrel's slow and fast
  drifting motions at (1.9, 1.0), quasi-periodic: v_b(t), (x_1, x_2), and the
  Poincaré section x_1 = 0 (upward) over 1000 s, a closed curve for a torus,
  with each motion's Lyapunov spectrum from the tangent flow over 2000 s and
  its rotation number (actuator cycles per revolution);
- mode_1to1_a1.9_eps0.25.gif: an animation of the 1:1 mode at (1.9, 0.25);
- modes.json: the numbers quoted in docs/modes.md.

Run from the repository's root: ``python scripts/mode_figures.py`` (about
45 s on 2 shared cores, the two-rod catalogue most of it). ``--only fig4`` (or
fig6, fig9, tori, gif) redoes one; ``--out DIR`` writes elsewhere.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from phasejax import flow
from phasejax.attractors import catalogue, lyapunov_spectrum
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


def _section(t, ys, index):
    """Upward crossings of coordinate `index` through 0, linearly interpolated: (times, states)."""
    x = ys[:, index]
    k = np.where((x[:-1] < 0) & (x[1:] >= 0))[0]
    w = (-x[k] / (x[k + 1] - x[k]))[:, None]
    return t[k] + w[:, 0] * (t[k + 1] - t[k]), (1 - w) * ys[k] + w * ys[k + 1]


def tori_figure(path, numbers, eps=1.0, a=1.9, long=1000.0, spectrum_time=2000.0):
    """The two-rod barrel's quasi-periodic motions at (a, eps), one row each, slow first."""
    import matplotlib.pyplot as plt

    model = get_model("barrel2")
    params = model.default_params().replace(a=a, eps=eps)
    entries = sorted((e for e in _catalogue(model, a, eps).attractors if e.kind == "quasiperiodic"
                      and e.direction == 1), key=lambda e: abs(e.mean_velocity))
    R = float(params.R)
    i_x1, i_x2, i_phi = (model.state_names.index(n) for n in ("x1", "x2", "phi"))
    fig, axes = plt.subplots(len(entries), 3, figsize=(14, 3.8 * len(entries)), constrained_layout=True,
                             squeeze=False)
    for row, entry in zip(axes, entries):
        spec = lyapunov_spectrum(model, params, entry.state, time=spectrum_time, k=4)
        res = flow.integrate(model, params, spec.final_state, long, window=long, save_dt=0.01, solver=SOLVER)
        t, ys = np.asarray(res.window_t), np.asarray(res.window)
        revolutions = (ys[-1, i_phi] - ys[0, i_phi]) / (2 * np.pi)
        t_sec, sec = _section(t, ys, i_x1)
        rotation = len(t_sec) / abs(revolutions)
        v = R * ys[:, model.state_names.index("dphi")]
        what = ("slow torus: back and forth, drifting" if np.any(ys[:, model.state_names.index("dphi")] < 0)
                else "fast torus: rolling, modulated")
        short = t <= t[0] + 40.0
        row[0].plot(t[short] - t[0], v[short], lw=0.9)
        row[0].axhline(0, color="0.6", lw=0.6)
        row[0].set(xlabel="t (s)", ylabel="$v_b$ (m/s)")
        row[0].set_title(f"{what}\n$\\langle v_b\\rangle$ = {entry.mean_velocity:.3f} m/s, "
                         f"basin {entry.basin_fraction:.1%} (+)", fontsize=10)
        row[1].plot(ys[short, i_x1], ys[short, i_x2], lw=0.6)
        row[1].set(xlabel="$x_1$ (m)", ylabel="$x_2$ (m)", aspect="equal")
        row[1].set_title(f"$(x_1, x_2)$ over 40 s\n{rotation:.2f} actuator cycles per revolution", fontsize=10)
        row[2].plot(np.mod(sec[:, i_phi], 2 * np.pi), R * sec[:, model.state_names.index("dphi")], ".", ms=1.5)
        lam = ", ".join(f"{x:+.3f}" for x in spec.exponents)
        row[2].set(xlabel="φ mod 2π (rad) at $x_1$ = 0 ↑", ylabel="$v_b$ (m/s) there")
        row[2].set_title(f"section over {long:.0f} s ({len(t_sec)} returns): a closed curve\n"
                         f"Lyapunov exponents (1/s): {lam}", fontsize=10)
        numbers.append({"figure": path.name, "model": "barrel2", "a": a, "eps": eps, "kind": entry.kind,
                        "motion": what, "direction": entry.direction, "mean_velocity": entry.mean_velocity,
                        "basin_fraction": entry.basin_fraction, "lyapunov_exponents": spec.exponents.round(5).tolist(),
                        "lyapunov_time": spectrum_time, "section_returns": len(t_sec),
                        "revolutions": round(float(revolutions), 3), "cycles_per_revolution": round(rotation, 4),
                        "state": [round(v, 6) for v in entry.state]})
    fig.suptitle(f"two-rod barrel, a = {a}, ε = {eps}: the quasi-periodic (torus) motions")
    fig.savefig(path, dpi=120)
    plt.close(fig)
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
    parser.add_argument("--only", choices=["fig4", "fig6", "fig9", "tori", "gif"], action="append")
    parser.add_argument("--out", type=Path, default=OUT, help="Folder for the figures and modes.json "
                        "(default: docs/figures).")
    args = parser.parse_args(argv)
    only = set(args.only or ["fig4", "fig6", "fig9", "tori", "gif"])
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
        "tori": lambda: tori_figure(out / "modes_tori_barrel2_a1.9_eps1.0.png", numbers),
        "gif": lambda: mode_gif(out / "mode_1to1_a1.9_eps0.25.gif", numbers),
    }
    files = {"fig4": "modes_fig4_a1.9_eps0.25.png", "fig6": "modes_fig6_a1.9_eps0.019-0.015.png",
             "fig9": "modes_fig9_barrel2_a1.9.png", "tori": "modes_tori_barrel2_a1.9_eps1.0.png",
             "gif": "mode_1to1_a1.9_eps0.25.gif"}
    for job in ["fig4", "fig6", "fig9", "tori", "gif"]:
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
