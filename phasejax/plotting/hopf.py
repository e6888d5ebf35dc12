"""The Hopf curve in the (a, ε) plane, with Hopf points on cuts through it."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # figures go to files; no display is needed or assumed
import matplotlib.pyplot as plt
import numpy as np

A_LABEL = "neuron gain a (1/m)"
EPS_LABEL = "adaption rate ε (m²/s)"


def plot_hopf_curve(curves, *, points=(), title: str = "", log_eps: bool = True, ax=None, path=None):
    """Draw each `HopfCurve` of `curves` ({label: curve}) in the (ε, a) plane,
    ε on x and a on y as in the phase diagrams (`log_eps`: ε on a log axis):
    solid where the Hopf bifurcation is supercritical (l1 < 0), dashed where it
    is subcritical, turning points as diamonds. `points` are `HopfPoint`s on
    cuts (a or ε fixed), drawn as dots with the cut as a dotted line."""
    fig, ax = (ax.figure, ax) if ax is not None else plt.subplots(figsize=(7, 5), constrained_layout=True)
    for k, (label, curve) in enumerate(curves.items()):
        color = f"C{k}"
        l1 = curve.lyapunov if curve.lyapunov is not None else np.full(len(curve.a), -1.0)
        sub = np.where(l1 > 0, curve.a, np.nan)
        # later curves thinner, on top, so that coinciding curves stay visible
        ax.plot(curve.eps, np.where(l1 > 0, np.nan, curve.a), color=color, lw=max(1.0, 4.0 - 2.5 * k),
                alpha=0.6 if k == 0 else 1.0, label=f"Hopf curve, {label}")
        if np.any(np.isfinite(sub)):
            ax.plot(curve.eps, sub, color=color, lw=1.6, ls="--", label=f"subcritical (l1 > 0), {label}")
        if curve.turning_points is not None and len(curve.turning_points):
            ax.plot(curve.turning_points[:, 1], curve.turning_points[:, 0], "D", color=color, ms=6, mfc="none",
                    label=f"turning point, {label}")
    for k, p in enumerate(points):
        a, eps = (p.params.a, p.params.eps)
        ax.plot([eps], [a], "o", color="k", ms=5, label="Hopf points on the cuts" if k == 0 else None)
    cuts = {(p.param, float(p.params.eps if p.param == "a" else p.params.a)) for p in points}
    for scanned, fixed in sorted(cuts):
        if scanned == "a":  # ε fixed
            ax.axvline(fixed, color="0.5", lw=0.8, ls=":")
        else:
            ax.axhline(fixed, color="0.5", lw=0.8, ls=":")
    if log_eps:
        ax.set_xscale("log")
    ax.set(xlabel=EPS_LABEL, ylabel=A_LABEL, title=title or "Hopf curve of the off mode")
    ax.legend(loc="best", fontsize=8)
    if path is not None:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig
