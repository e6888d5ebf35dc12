"""The paper's ⟨v_b⟩ figures (docs/cycles.md, section 4; docs/modes.md), computed:
⟨v_b⟩ of every stable rolling branch of the one-rod barrel against ε at a = 1.9
and against a at ε = 0.25, and of the two-rod barrel against ε at a = 1.9 (the
paper's Fig. 8), each branch continued both ways to its ends, unstable parts
dashed, folds and other special points marked, the off mode's Hopf point
marked, and the 0:1 (on) mode's branch drawn at ⟨v_b⟩ = 0 with its stability.

    python scripts/branch_figures.py [--cut eps|a|eps_barrel2|both] [--n-ic 128] [--out docs/figures]

Branches are found by running the attractor catalogue at several points of
the cut: each stable rolling attractor (direction +1; the mirror twins are the
same branches with v_b → −v_b) that no branch computed so far passes through
is shot and continued. Writes docs/figures/branches_{cut}.png and
docs/figures/branches_{cut}.json (special points, branch ends, stop reasons,
and the check against the catalogue: every catalogue entry's ⟨v_b⟩ against
the branch's orbit corrected at exactly that parameter value).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

import phasejax  # noqa: F401  (float64, host devices)
from phasejax.attractors import catalogue
from phasejax.cycles import ContinuationOptions, continue_orbit, seed_orbit, shoot
from phasejax.cycles.continuation import CONTINUATION_SHOOTING
from phasejax.models import get_model
from phasejax.plotting.branches import PARAM_LABELS, draw_branch, legend_handles, plt

CUTS = {
    "eps": {"model": "barrel1", "param": "eps", "fixed": {"a": 1.9}, "range": (0.005, 1.5),
            "samples": (0.02, 0.05, 0.1, 0.18, 0.25, 0.4, 0.6, 0.85, 1.1, 1.4)},
    "a": {"model": "barrel1", "param": "a", "fixed": {"eps": 0.25}, "range": (1.0, 3.0),
          "samples": (1.1, 1.3, 1.5, 1.7, 1.9, 2.1, 2.3, 2.6, 2.9)},
    # the paper's Fig. 8: its samples are the ε values at which it reports modes
    "eps_barrel2": {"model": "barrel2", "param": "eps", "fixed": {"a": 1.9}, "range": (0.3, 1.6),
                    "samples": (0.5, 0.61, 0.76, 0.92, 1.0, 1.122, 1.263, 1.37, 1.5)},
}
TITLES = {"barrel1": "one-rod barrel", "barrel2": "two-rod barrel"}
#: a branch whose period exceeds this (s) is taken to approach a homoclinic orbit
#: (10× the 1:1 period at the paper's point)
MAX_PERIOD = 20.0
OUT = Path(__file__).resolve().parent.parent / "docs" / "figures"


def log(*args):
    print(*args, file=sys.stderr, flush=True)


def branch_velocity_at(branch, value):
    """⟨v_b⟩ of every stretch of the branch crossing `value` (linear interpolation)."""
    x = branch.column("value")
    v = np.array([np.nan if u is None else u for u in branch.column("mean_velocity")], dtype=float)
    out = []
    for i in range(len(x) - 1):
        if min(x[i], x[i + 1]) <= value <= max(x[i], x[i + 1]) and x[i] != x[i + 1]:
            w = (value - x[i]) / (x[i + 1] - x[i])
            out.append((i, (1 - w) * v[i] + w * v[i + 1], bool(branch.points[i].stable)))
    return out


def covered(branches, entry, value, rel=0.01):
    """The branch through the catalogue's `entry` at `value`, if one computed so far passes there."""
    for b in branches:
        for _, v, _ in branch_velocity_at(b, value):
            if abs(v - entry.mean_velocity) < rel * abs(entry.mean_velocity):
                return b
    return None


def check_against_catalogue(model, base, param, branch, entry, value):
    """Correct the branch's orbit at exactly `value` and compare ⟨v_b⟩ with the catalogue."""
    best = None
    for i, v, stable in branch_velocity_at(branch, value):
        if abs(v - entry.mean_velocity) < 0.01 * abs(entry.mean_velocity):
            pt = branch.points[i]
            orbit = shoot(model, base.replace(**{param: value}), pt.state, pt.period, entry.p)
            if orbit.converged:
                rel = abs(orbit.mean_velocity(model) - entry.mean_velocity) / abs(entry.mean_velocity)
                best = rel if best is None else min(best, rel)
    return best


def run_cut(cut_name: str, n_ic: int):
    cut = CUTS[cut_name]
    name = cut["param"]
    model = get_model(cut["model"])
    base = model.default_params().replace(**cut["fixed"])
    lo, hi = cut["range"]
    branches, found = [], []
    on_mode = None  # (value, params, catalogue) where the 0:1 mode was first seen
    start = time.perf_counter()
    for value in cut["samples"]:
        params = base.replace(**{name: value})
        cat = catalogue(model, params, n_ic=n_ic, seed=0)
        rolling = [a for a in cat.attractors if a.kind == "rolling" and a.direction == 1]
        if on_mode is None and any(a.label == "0:1" for a in cat.attractors):
            on_mode = (value, params, cat)
        log(f"{name} = {value}: " + ", ".join(f"{a.label} {a.mean_velocity:.4f}" for a in rolling))
        for entry in rolling:
            found.append((value, entry))
            through = covered(branches, entry, value)
            if through is not None:
                through.modes.add(entry.label)
                continue
            orbit = seed_orbit(model, params, entry.label, cat=cat, options=CONTINUATION_SHOOTING)
            if not orbit.converged:
                log(f"  shooting from {entry.label} at {name} = {value} did not converge")
                continue
            t0 = time.perf_counter()
            branch = continue_orbit(model, params, orbit, name, (lo, hi), label=entry.label,
                                    options=ContinuationOptions(max_steps=500, ds_max=0.25, max_period=MAX_PERIOD))
            branch.start = (value, entry.label)  # type: ignore[attr-defined]
            branch.modes = {entry.label}  # type: ignore[attr-defined]
            log(f"  continued {entry.label} from {name} = {value}: {len(branch.points)} points, "
                f"{time.perf_counter() - t0:.0f} s, stop {branch.stop_reason}")
            for sp in branch.special_points:
                log(f"    {sp.type} {name} = {sp.value:.6f} <v_b> = {sp.mean_velocity:.4f} T = {sp.period:.4f}")
            branches.append(branch)
    checks = []
    for value, entry in found:
        rels = [r for r in (check_against_catalogue(model, base, name, b, entry, value) for b in branches)
                if r is not None]
        checks.append({name: value, "label": entry.label, "catalogue_mean_velocity": entry.mean_velocity,
                       "relative_difference": min(rels) if rels else None})
    resting = None
    if on_mode is not None:  # the 0:1 (on) mode, barrel at rest: drawn at <v_b> = 0
        value, params, cat = on_mode
        orbit = seed_orbit(model, params, "0:1", cat=cat, options=CONTINUATION_SHOOTING)
        resting = continue_orbit(model, params, orbit, name, (lo, hi), label="0:1",
                                 options=ContinuationOptions(max_steps=500, ds_max=0.25, max_period=MAX_PERIOD))
        resting.start, resting.modes = (value, "0:1"), {"0:1"}  # type: ignore[attr-defined]
        log(f"  continued 0:1 from {name} = {value}: {len(resting.points)} points, stop {resting.stop_reason}")
        for sp in resting.special_points:
            log(f"    {sp.type} {name} = {sp.value:.6f} T = {sp.period:.4f}")
    log(f"cut {cut_name}: {time.perf_counter() - start:.0f} s")
    return model, base, branches, checks, found, resting


def hopf_marks(model, base, cut_name):
    from phasejax.bifurcations import hopf_points

    lo, hi = CUTS[cut_name]["range"]
    return hopf_points(model, base, CUTS[cut_name]["param"], lo, hi)


def figure(cut_name, base, branches, hopfs, found, resting, path):
    cut = CUTS[cut_name]
    name = cut["param"]
    fig, ax = plt.subplots(figsize=(8.5, 5.5), constrained_layout=True)
    if resting is not None:
        draw_branch(ax, resting, color="0.45", label="0:1 mode (barrel at rest, on mode)")
    for k, b in enumerate(branches):
        modes = " and ".join(sorted(b.modes, key=lambda m: int(m.split(":")[1])))
        draw_branch(ax, b, color=f"C{k}", label=f"branch of the {modes} mode{'s' if len(b.modes) > 1 else ''}")
    for value, entry in found:
        ax.plot(value, entry.mean_velocity, marker="+", ms=9, mew=1.4, color="C3", ls="none", zorder=6)
    placed = set()
    for value, entry in sorted(found, key=lambda f: -f[0]):
        if entry.label not in placed:  # name each mode once, at its rightmost catalogue sample
            placed.add(entry.label)
            ax.annotate(entry.label, (value, entry.mean_velocity), textcoords="offset points", xytext=(6, 6),
                        fontsize=10, color="C3")
    handles = ax.get_legend_handles_labels()[0]
    for h in hopfs:
        ax.axvline(h.value, color="0.4", lw=0.9, ls=":")
        ax.plot(h.value, 0.0, marker="*", ms=12, color="k", ls="none")
    from matplotlib.lines import Line2D

    if hopfs:
        handles.append(Line2D([], [], marker="*", ms=12, color="k", ls=":", lw=0.9,
                              label=f"Hopf point of the off mode ({name} = {hopfs[0].value:.4f})"))
    handles.append(Line2D([], [], marker="+", ms=9, mew=1.4, color="C3", ls="none",
                          label="attractor catalogue (stable, from random starts)"))
    types = sorted({sp.type for b in branches + ([resting] if resting else []) for sp in b.special_points})
    ax.legend(handles=handles + legend_handles(types), fontsize=8, loc="best")
    fixed = ", ".join(f"{k} = {v:g}" for k, v in cut["fixed"].items())
    ax.set(xlabel=PARAM_LABELS[name], ylabel=r"mean velocity $\langle v_b\rangle$ (m/s)",
           title=f"{TITLES[cut['model']]}, {fixed}: rolling limit cycles (mirror twins at $-\\langle v_b\\rangle$)")
    ax.set_xlim(*cut["range"])
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=140)
    plt.close(fig)


def summary(cut_name, branches, checks, hopfs):
    cut = CUTS[cut_name]
    name = cut["param"]

    def end(p):
        return {name: p.value, "mean_velocity": p.mean_velocity, "period": p.period, "stable": bool(p.stable)}

    return {
        "cut": cut_name, "model": cut["model"], "param": name, "fixed": cut["fixed"], "range": cut["range"],
        "hopf_points": [{name: h.value, "omega": h.omega, "period": h.period, "kind": h.kind} for h in hopfs],
        "branches": [{"start": list(b.start), "modes": sorted(b.modes), "n_points": len(b.points),
                      "stop_reasons": b.stop_reasons, "ends": [end(b.points[0]), end(b.points[-1])],
                      "special_points": [{k: v for k, v in s.as_dict(name).items() if k != "state"}
                                         for s in b.special_points]} for b in branches],
        "catalogue_check": checks,
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cut", choices=("eps", "a", "eps_barrel2", "both"), default="both",
                        help="both: the one-rod barrel's eps and a cuts")
    parser.add_argument("--n-ic", type=int, default=128)
    parser.add_argument("--out", type=Path, default=OUT, help="Folder for the figures and their JSON "
                        "(default: docs/figures).")
    args = parser.parse_args(argv)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    for name in (("eps", "a") if args.cut == "both" else (args.cut,)):
        model, base, branches, checks, found, resting = run_cut(name, args.n_ic)
        hopfs = hopf_marks(model, base, name)
        figure(name, base, branches, hopfs, found, resting, out / f"branches_{name}.png")
        everything = branches + ([resting] if resting is not None else [])
        (out / f"branches_{name}.json").write_text(json.dumps(summary(name, everything, checks, hopfs), indent=1))
        log(f"wrote {out / f'branches_{name}.png'}")


if __name__ == "__main__":
    main()
