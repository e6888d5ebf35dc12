"""Branches of periodic orbits: ⟨v_b⟩ (or the period) against the continued
parameter, stable parts solid, unstable parts dashed, special points marked."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # figures go to files; no display is needed or assumed
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D

from .._display import with_units, wrapped
from .timeseries import quantity_label

MARKERS = {"fold": ("o", "fold (saddle-node of cycles)"), "branch_point": ("^", "branch point (pitchfork)"),
           "period_doubling": ("s", "period doubling"), "torus": ("D", "torus (Neimark–Sacker)")}


def param_label(model, name: str) -> str:
    """The axis label of parameter `name`: the model's (`AbstractParams.label`), else the name."""
    return type(model.default_params()).label(name) if model is not None else name


def _runs(stable: np.ndarray):
    """Index ranges [i, j] of constant stability, each sharing its end with the next
    so that the drawn curve has no gaps."""
    start = 0
    for i in range(1, len(stable) + 1):
        if i == len(stable) or stable[i] != stable[start]:
            yield start, min(i, len(stable) - 1), bool(stable[start])
            start = i


def draw_branch(ax, branch, *, color="C0", label=None, y="mean_velocity", mirror=False):
    """One branch on `ax`; `mirror` also draws −y (the mirror-image branch, v_b → −v_b)."""
    x = branch.column("value")
    values = np.array([np.nan if v is None else v for v in branch.column(y)], dtype=float)
    stable = branch.column("stable")
    signs = (1, -1) if mirror else (1,)
    for sign in signs:
        for i, j, is_stable in _runs(stable):
            ax.plot(x[i:j + 1], sign * values[i:j + 1], color=color, lw=1.8 if is_stable else 1.1,
                    ls="-" if is_stable else "--")
        for sp in branch.special_points:
            marker, _ = MARKERS.get(sp.type, ("x", sp.type))
            yv = getattr(sp, y)
            if yv is not None:
                ax.plot(sp.value, sign * yv, marker=marker, ms=7, mfc="white", mec="k", mew=1.3, ls="none",
                        zorder=5)
    if label:
        ax.plot([], [], color=color, lw=1.8, label=label)


def legend_handles(special_types=("fold", "branch_point", "period_doubling", "torus")) -> list:
    """Line styles and markers explained once, for any set of branches."""
    handles = [Line2D([], [], color="0.3", lw=1.8, ls="-", label="stable"),
               Line2D([], [], color="0.3", lw=1.1, ls="--", label="unstable")]
    for kind in special_types:
        marker, text = MARKERS[kind]
        handles.append(Line2D([], [], marker=marker, ms=7, mfc="white", mec="k", mew=1.3, ls="none", label=text))
    return handles


def _flat_axis(ax, values: np.ndarray) -> None:
    """A quantity constant along the branch to round-off (⟨ω⟩ = Ω on a locked step) is drawn
    as the flat line it is: matplotlib would stretch its 1e-12 wiggles over the whole axis,
    labelled with an offset."""
    if values.size == 0:
        return
    scale = max(1.0, float(np.max(np.abs(values))))
    if np.ptp(values) <= 1e-9 * scale:
        mid = float(np.mean(values))
        ax.set_ylim(mid - 0.05 * scale, mid + 0.05 * scale)
        ax.ticklabel_format(axis="y", useOffset=False)


def plot_branch(branch, path=None, *, title: str = "", model=None):
    """⟨v⟩ along one branch (the amplitude for a model that does not roll), for
    `phasejax continue --plot`; named and in the units the branch's model gave
    (`Branch.velocity`, `Branch.amplitude_units`), the parameter axis by `model`'s
    parameters if given."""
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    rolls = any(v is not None for v in branch.column("mean_velocity"))
    y, ylabel = ("mean_velocity", quantity_label(branch.velocity, mean=True)) if rolls else \
        ("amplitude", with_units("amplitude of the actuator", branch.amplitude_units))
    draw_branch(ax, branch, color="C0", label=f"{branch.label or 'cycle'} branch", y=y)
    types = sorted({sp.type for sp in branch.special_points if sp.type in MARKERS})
    ax.set(xlabel=param_label(model, branch.param), ylabel=ylabel,
           title=wrapped(title or f"{branch.label or 'cycle'} branch\nstop: {branch.stop_reason}", 70))
    ax.title.set_fontsize(10)
    values = np.array([np.nan if v is None else v for v in branch.column(y)], dtype=float)
    _flat_axis(ax, values[np.isfinite(values)])
    ax.legend(handles=ax.get_legend_handles_labels()[0] + legend_handles(types), fontsize=8)
    ax.grid(alpha=0.3)
    if path is not None:
        fig.savefig(path, dpi=130)
        plt.close(fig)
    return fig
