"""Two-parameter curves of special points of cycle branches (`SpecialCurve`s) in
the (ε, a) plane: ε on x, log-scaled, a on y — the phase-diagram convention."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D

from .branches import PARAM_LABELS

STYLES = {"fold": ("C0", "fold of cycles"), "period_doubling": ("C3", "period doubling"),
          "torus": ("C2", "torus (Neimark–Sacker)"), "period_blowup": ("C4", "fixed large period (homoclinic)"),
          "branch_point": ("C7", "branch point"), "reversal": ("C1", "v_b touches 0 (rolling | back-and-forth)")}


def _axes_of(curves):
    first, second = curves[0].params
    return (first, second) if first == "eps" or second != "eps" else (second, first)


def draw_curves(ax, curves, *, x=None, y=None):
    """Each curve as a line (solid where its origin bounds a stable region, dashed
    otherwise), its origin as a dot, cusps as crosses; `x`, `y` name the axes' parameters."""
    if not curves:
        return
    if x is None:
        x, y = _axes_of(curves)
    for c in curves:
        if c.same_as is not None:
            continue
        color, _ = STYLES.get(c.type, ("k", c.type))
        xs, ys = np.asarray(c.values[x], float), np.asarray(c.values[y], float)
        ax.plot(xs, ys, color=color, lw=1.8 if c.bounds_stability else 1.1, ls="-" if c.bounds_stability else "--")
        for m in c.met:
            if m["type"] == "cusp":
                ax.plot(m[x], m[y], marker="x", color=color, ms=8, mew=2, ls="none", zorder=6)
    for c in curves:
        color, _ = STYLES.get(c.type, ("k", c.type))
        if c.origin_values:
            ax.plot(c.origin_values[x], c.origin_values[y], marker="o", mfc="white", mec=color, mew=1.5, ms=6,
                    ls="none", zorder=5)

def plot_curves(curves, path=None, *, title: str = ""):
    fig, ax = plt.subplots(figsize=(7, 5), constrained_layout=True)
    x, y = _axes_of(curves) if curves else ("eps", "a")
    draw_curves(ax, curves, x=x, y=y)
    if x == "eps":
        ax.set_xscale("log")
    types = [t for t in STYLES if any(c.type == t for c in curves)]
    handles = [Line2D([], [], color=STYLES[t][0], lw=1.8, label=STYLES[t][1]) for t in types]
    handles += [Line2D([], [], color="0.3", lw=1.8, ls="-", label="bounds the stable cycle"),
                Line2D([], [], color="0.3", lw=1.1, ls="--", label="on unstable cycles"),
                Line2D([], [], marker="o", mfc="white", mec="0.3", ls="none", label="one-parameter point"),
                Line2D([], [], marker="x", color="0.3", mew=2, ls="none", label="cusp")]
    ax.legend(handles=handles, fontsize=8)
    ax.set(xlabel=PARAM_LABELS.get(x, x), ylabel=PARAM_LABELS.get(y, y), title=title)
    ax.title.set_fontsize(10)
    ax.grid(alpha=0.3, which="both")
    if path is not None:
        fig.savefig(path, dpi=130)
        plt.close(fig)
    return fig
