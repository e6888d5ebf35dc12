"""Two-parameter curves of special points of cycle branches (`SpecialCurve`s) in a
parameter plane: a log-scaled parameter of the model (the barrels' ε) on x, on a
log axis, the other on y — the phase-diagram convention."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D

from .._display import wrapped
from .branches import param_label

STYLES = {"fold": ("C0", "fold of cycles"), "period_doubling": ("C3", "period doubling"),
          "torus": ("C2", "torus (Neimark–Sacker)"), "period_blowup": ("C4", "fixed large period (homoclinic)"),
          "branch_point": ("C7", "branch point"), "reversal": ("C1", "velocity touches 0 (rolling | back-and-forth)")}


def _axes_of(curves, log_scaled=()):
    """(x, y): a log-scaled parameter on x, else the curves' first parameter."""
    first, second = curves[0].params
    return (first, second) if first in log_scaled or second not in log_scaled else (second, first)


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

def plot_curves(curves, path=None, *, title: str = "", model=None):
    """The curves in their parameter plane; `model` names the axes (its parameters' labels)
    and says which are log-scaled (`log_scaled_params`)."""
    fig, ax = plt.subplots(figsize=(7, 5), constrained_layout=True)
    log_scaled = model.log_scaled_params if model is not None else ()
    x, y = _axes_of(curves, log_scaled) if curves else (None, None)
    draw_curves(ax, curves, x=x, y=y)
    if x in log_scaled:
        ax.set_xscale("log")
    types = [t for t in STYLES if any(c.type == t for c in curves)]
    handles = [Line2D([], [], color=STYLES[t][0], lw=1.8, label=STYLES[t][1]) for t in types]
    handles += [Line2D([], [], color="0.3", lw=1.8, ls="-", label="bounds the stable cycle"),
                Line2D([], [], color="0.3", lw=1.1, ls="--", label="on unstable cycles"),
                Line2D([], [], marker="o", mfc="white", mec="0.3", ls="none", label="one-parameter point"),
                Line2D([], [], marker="x", color="0.3", mew=2, ls="none", label="cusp")]
    ax.legend(handles=handles, fontsize=8)
    if curves:
        ax.set(xlabel=param_label(model, x), ylabel=param_label(model, y))
    ax.set_title(wrapped(title, 70))
    ax.title.set_fontsize(10)
    ax.grid(alpha=0.3, which="both")
    if path is not None:
        fig.savefig(path, dpi=130)
        plt.close(fig)
    return fig
