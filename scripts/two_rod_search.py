"""The search for the paper's higher 1:M modes of the two-rod barrel at a = 1.9
(docs/modes.md, "The search for the paper's higher 1:M modes").

Two searches, both written to --out (default docs/figures):

- ``--kicks``: at each ε where the paper reports a 1:M with M ≥ 5, the paper's
  method (states sampled on every attractor of the default catalogue, their
  velocities φ', x_1', x_2' kicked by Gaussian impulses of 0.5, 1.5 and 3.0
  rad/s or m/s, 64 kicks per attractor and size) and a large random sample
  (1024 starts from the default box, seed 7), each a certified catalogue; and
  on each torus the best seed for the claimed M (the section return whose
  state M actuator cycles later is closest on the cylinder), shot by Newton
  where that recurrence is closer than 0.25. → two_rod_kicks.json
- ``--scan``: a fine scan of ε ∈ [0.45, 1.55] (step 0.0025) started from
  states on the slow torus, the fast torus and the 1:3 at ε = 1.0, every cell
  one certified catalogue of those three starts (a locked p:q cycle is found
  where the scan crosses its window), and the rotation number of each
  outcome (upward crossings of x_1 = 0 per barrel revolution over 400 s):
  the devil's staircase of the two tori. → two_rod_rotation.png, .json

    python scripts/two_rod_search.py --kicks --scan [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from phasejax import flow
from phasejax.attractors import catalogue
from phasejax.attractors.catalogue import catalogue_cells
from phasejax.attractors.detect import embed
from phasejax.cycles import floquet, shoot
from phasejax.models import get_model

OUT = Path(__file__).resolve().parents[1] / "docs" / "figures"
A = 1.9
#: the paper's higher modes of the two-rod barrel at a = 1.9: eps -> M
CLAIMS = {0.61: 9, 0.76: 13, 0.92: 21, 1.009: 8, 1.122: 7, 1.263: 6, 1.37: 11, 1.5: 5}
KICK_SIZES = (0.5, 1.5, 3.0)
N_KICKS = 64
N_WIDE = 1024


def log(*args):
    print(*args, flush=True)


def _entry(a):
    return {"kind": str(a.kind), "label": a.label, "direction": a.direction, "mean_velocity": a.mean_velocity,
            "period": a.period, "basin_fraction": round(a.basin_fraction, 4), "certified": a.certified,
            "max_multiplier": a.max_multiplier}


def _x1_returns(model, ys):
    x1 = ys[:, model.state_names.index("x1")]
    return np.where((x1[:-1] < 0) & (x1[1:] >= 0))[0]


def _rotation(model, ys):
    """Upward crossings of x_1 = 0 per barrel revolution over the samples ys, or None at rest."""
    turns = (ys[-1, 0] - ys[0, 0]) / (2 * np.pi)
    return len(_x1_returns(model, ys)) / abs(turns) if abs(turns) > 0.5 else None


def best_seed(model, params, state, M):
    """The return on the orbit from `state` whose state M actuator cycles later is closest (max-norm on
    the cylinder): (distance, turns in those M cycles, the state, the time between them)."""
    res = flow.integrate(model, params, state, 400.0, window=400.0, save_dt=0.01)
    ys, t = np.asarray(res.window), np.asarray(res.window_t)
    up = _x1_returns(model, ys)
    z = embed(model, ys[up])
    gaps = np.max(np.abs(z[M:] - z[:-M]), axis=1)
    k = int(np.argmin(gaps))
    turns = (ys[up[k + M], 0] - ys[up[k], 0]) / (2 * np.pi)
    return float(gaps[k]), float(turns), ys[up[k]], float(t[up[k + M]] - t[up[k]])


def kicks(model, out: Path):
    rng = np.random.default_rng(1)
    velocities = [model.state_names.index(n) for n in ("dphi", "dx1", "dx2")]
    report = {}
    for eps, M in CLAIMS.items():
        start = time.perf_counter()
        params = model.default_params().replace(a=A, eps=eps)
        base = catalogue(model, params)
        known = [a for a in base.attractors if a.kind.is_attractor and a.state]
        starts = []
        for a in known:
            res = flow.integrate(model, params, np.array(a.state), 20.0, window=20.0, save_dt=0.05)
            for size in KICK_SIZES:
                picked = np.asarray(res.window)[rng.integers(0, len(res.window), N_KICKS)].copy()
                picked[:, velocities] += size * rng.normal(size=(N_KICKS, len(velocities)))
                starts.append(picked)
        kicked = catalogue(model, params, np.concatenate(starts), seed=None)
        wide = catalogue(model, params, n_ic=N_WIDE, seed=7)
        newton = []
        for a in base.attractors:
            if not (a.kind.is_irregular and a.direction == 1):
                continue
            gap, turns, seed_state, period = best_seed(model, params, np.array(a.state), M)
            row = {"torus_mean_velocity": a.mean_velocity, "best_recurrence": round(gap, 4),
                   "turns_in_M_cycles": round(turns, 3), "period_guess": round(period, 4)}
            if gap < 0.25 and round(turns) != 0:
                orbit = shoot(model, params, seed_state, period, int(round(turns)))
                row["converged"] = bool(orbit.converged)
                if orbit.converged:
                    fl = floquet(model, params, orbit)
                    row.update(period=orbit.period, max_multiplier=fl.max_multiplier, stable=bool(fl.stable))
            newton.append(row)
        report[str(eps)] = {
            "claimed_M": M, "base_catalogue": [_entry(a) for a in base.attractors],
            "n_kicked": int(sum(len(s) for s in starts)), "kicked": [_entry(a) for a in kicked.attractors],
            "n_wide": N_WIDE, "wide": [_entry(a) for a in wide.attractors], "newton": newton,
            "wall_s": round(time.perf_counter() - start, 1)}
        found = sorted({a.label for c in (base, kicked, wide) for a in c.attractors
                        if a.kind.is_periodic and a.certified == "stable"})
        log(f"eps = {eps} (paper: 1:{M}): stable cycles found {found}; newton {newton}; "
            f"{report[str(eps)]['wall_s']} s")
    (out / "two_rod_kicks.json").write_text(json.dumps(report, indent=1, default=float) + "\n")
    log(f"wrote {out / 'two_rod_kicks.json'}")


def scan(model, out: Path, lo=0.45, hi=1.55, step=0.0025):
    start = time.perf_counter()
    at_one = catalogue(model, model.default_params().replace(a=A, eps=1.0))
    pick = {"slow torus": lambda e: e.kind == "quasiperiodic" and 0 < e.mean_velocity < 1.0,
            "fast torus": lambda e: e.kind == "quasiperiodic" and e.mean_velocity > 1.0,
            "1:3": lambda e: e.kind == "rolling" and e.label == "1:3" and e.direction == 1}
    starts = {name: np.array(next(e for e in at_one.attractors if test(e)).state) for name, test in pick.items()}
    grid = np.round(np.arange(lo, hi + step / 2, step), 6)
    cell_params = [model.default_params().replace(a=A, eps=float(e)).validate() for e in grid]
    y0 = np.stack(list(starts.values()))
    cats = catalogue_cells(model, cell_params, [y0] * len(grid))
    # rotation numbers over 400 s after the catalogue's own budget, from each start's final state there
    final = np.array([[c.attractors[c.labels[k]].state or y0[k] for k in range(len(y0))] for c in cats])
    params = model.default_params().replace(a=A, eps=np.repeat(grid, len(y0)))
    res = flow.integrate(model, params, final.reshape(-1, model.dim), 400.0, window=400.0, save_dt=0.05)
    windows = np.asarray(res.window).reshape(len(grid), len(y0), -1, model.dim)
    rows = []
    for i, (eps, cat) in enumerate(zip(grid, cats)):
        for k, name in enumerate(starts):
            e = cat.attractors[cat.labels[k]]
            rows.append({"eps": float(eps), "start": name, **_entry(e), "rotation": _rotation(model, windows[i, k])})
    locked = sorted({(r["label"], r["kind"]) for r in rows if r["label"] and r["certified"] == "stable"})
    log(f"scan: {len(grid)} values of eps x {len(y0)} starts, {time.perf_counter() - start:.0f} s; "
        f"stable cycles reached: {locked}")
    (out / "two_rod_rotation.json").write_text(json.dumps(rows, indent=1, default=float) + "\n")
    figure(rows, out / "two_rod_rotation.png")


def figure(rows, path):
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(11, 8), sharex=True, constrained_layout=True)
    for ax, (lo, hi), title in zip(axes, ((10, 60), (0.8, 3.5)), ("from the slow torus",
                                                                    "from the fast torus and from the 1:3")):
        marks, named = {}, set()
        for r in rows:
            rho = r["rotation"]
            if rho is None or not lo <= rho <= hi:
                continue
            if r["kind"] == "quasiperiodic":
                style = dict(color="0.55", marker=".", ms=3)
                key = "quasi-periodic (torus)"
            elif r["kind"] == "chaotic":
                style = dict(color="C3", marker="x", ms=4)
                key = "chaotic"
            elif r["certified"] == "stable":
                style = dict(color="C0" if r["label"] in ("1:3", "1:1") else "C2", marker="o", ms=4)
                key = "stable 1:1 or 1:3 cycle" if r["label"] in ("1:3", "1:1") else "stable locked cycle p:q"
                if r["label"] not in named and r["label"] not in ("1:3", "1:1"):
                    named.add(r["label"])  # each locked cycle named once, at its first ε
                    ax.annotate(r["label"], (r["eps"], rho), textcoords="offset points", xytext=(4, 6), fontsize=8)
            else:
                style = dict(color="C1", marker="+", ms=4)
                key = "other (unresolved, unstable)"
            ax.plot(r["eps"], rho, ls="none", **style, label=key if key not in marks else None)
            marks[key] = True
        for eps, M in CLAIMS.items():
            ax.axvline(eps, color="C4", lw=0.7, ls=":")
            ax.text(eps, hi, f" 1:{M}", color="C4", fontsize=8, va="top", rotation=90)
        ax.set(ylabel="actuator cycles per revolution", ylim=(lo, hi), title=title)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    axes[-1].set_xlabel("adaption rate ε (m²/s)")
    fig.suptitle(f"two-rod barrel, a = {A}: rotation numbers along ε (dotted: the paper's ε and its 1:M)")
    fig.savefig(path, dpi=130)
    plt.close(fig)
    log(f"wrote {path}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kicks", action="store_true")
    parser.add_argument("--scan", action="store_true")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    model = get_model("barrel2")
    if args.kicks:
        kicks(model, args.out)
    if args.scan:
        scan(model, args.out)


if __name__ == "__main__":
    main()
