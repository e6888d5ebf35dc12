"""Regenerate the figures and the table of docs/bifurcations.md.

    python scripts/hopf_figures.py        # writes docs/figures/hopf_*.png, prints the tables
    python scripts/hopf_figures.py --out DIR
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import phasejax  # noqa: E402, F401  (float64)
from phasejax.bifurcations import hopf_curve, hopf_points, off_mode  # noqa: E402
from phasejax.models import get_model  # noqa: E402
from phasejax.plotting.hopf import A_LABEL, EPS_LABEL, plot_hopf_curve  # noqa: E402

FIGURES = Path(__file__).resolve().parents[1] / "docs" / "figures"
CUTS = [("eps", 0.001, 3.0, {"a": 1.9}), ("a", 0.1, 4.0, {"eps": 0.25})]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=FIGURES, help="Folder for the figures (default: docs/figures).")
    out = parser.parse_args(argv).out
    out.mkdir(parents=True, exist_ok=True)
    curves, points = {}, {}
    for name in ("fixed_rod", "barrel1"):
        model = get_model(name)
        params = model.default_params()
        t0 = time.perf_counter()
        curves[name] = hopf_curve(model, params)
        t1 = time.perf_counter()
        c = curves[name]
        print(f"{name}: curve of {len(c)} points in {t1 - t0:.1f} s; turns back at "
              + ", ".join(f"a = {a:.10f}, eps = {e:.10f} ({w} extremal)"
                          for (a, e), w in zip(c.turning_points, c.turns_in))
              + f"; ends at (a, eps) = ({c.a[0]:.6f}, {c.eps[0]:.6g}) and ({c.a[-1]:.6f}, {c.eps[-1]:.6g})"
              + f"; l1 in [{np.nanmin(c.lyapunov):.4g}, {np.nanmax(c.lyapunov):.4g}]")
        points[name] = []
        print("| model | cut | Hopf point | ω (1/s) | period 2π/ω (s) | l1 | kind |")
        print("| --- | --- | --- | --- | --- | --- | --- |")
        for param, lo, hi, fixed in CUTS:
            pts = hopf_points(model, params.replace(**fixed), param, lo, hi)
            points[name] += pts
            (fname, fval), = fixed.items()
            for p in pts:
                print(f"| {name} | {fname} = {fval} | {param} = {p.value:.10f} | {p.omega:.6f} | "
                      f"{p.period:.5f} | {p.lyapunov:.6g} | {p.kind} |")
        eq = off_mode(model, params)
        print(f"{name} off mode at a = 1.9, eps = 0.25: state {np.array2string(eq.state, precision=6)}, "
              f"eigenvalues {np.array2string(eq.eigenvalues, precision=4)}, stable {eq.stable}")

    fig, ax = plt.subplots(figsize=(7.5, 5.5), constrained_layout=True)
    plot_hopf_curve(curves, points=points["fixed_rod"], ax=ax,
                    title="Hopf curve of the off mode (model A and one-rod barrel)")
    ax.text(0.003, 1.80, "off mode stable", fontsize=9, color="0.3")
    ax.text(0.3, 1.91, "off mode unstable\n(0:1 on mode born\nat the curve)", fontsize=9, color="0.3")
    fig.savefig(out / "hopf_curve.png", dpi=120)
    plt.close(fig)

    c = curves["fixed_rod"]
    fig, (ax_w, ax_l) = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for name, style in (("fixed_rod", dict(lw=2.0)), ("barrel1", dict(lw=1.0, ls="--"))):
        cc = curves[name]
        ax_w.plot(cc.eps, cc.omega, label=name, **style)
        ax_l.plot(cc.eps, -cc.lyapunov, label=name, **style)
    for ax in (ax_w, ax_l):
        ax.set_xscale("log")
        ax.axvline(c.turning_points[0, 1], color="0.6", lw=0.8, ls=":", label="turning point (a minimal)")
        ax.set_xlabel(EPS_LABEL + " along the Hopf curve")
        ax.legend(fontsize=8)
    ax_w.set(ylabel="Hopf frequency ω (1/s)", title="frequency of the cycle born")
    ax_l.set(ylabel="−l1, minus the first Lyapunov coefficient (|q| = 1)", yscale="log",
             title="l1 < 0 all along: supercritical everywhere")
    fig.savefig(out / "hopf_omega_l1.png", dpi=120)
    plt.close(fig)

    box = hopf_curve(get_model("fixed_rod"), ranges={"a": (0.5, 3.0), "eps": (0.01, 1.5)})
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    plot_hopf_curve({"fixed_rod": box}, ax=ax, log_eps=False,
                    title="Hopf curve in the phase-diagram box a ∈ [0.5, 3], ε ∈ [0.01, 1.5]")
    ax.set(xlim=(0.0, 1.5), ylim=(0.5, 3.0), ylabel=A_LABEL)
    fig.savefig(out / "hopf_curve_box.png", dpi=120)
    plt.close(fig)
    print(f"box curve: {len(box)} points")


if __name__ == "__main__":
    main()
