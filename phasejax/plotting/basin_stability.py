"""Basin stability along a parameter: each track's basin fraction against the
parameter with its ±1 standard-error band, and given parameter values (folds
of continued branches, say) as vertical lines."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # figures go to files; no display is needed or assumed
import matplotlib.pyplot as plt
import numpy as np

from .._display import wrapped
from .branches import param_label


def plot_basin_stability(result, path=None, *, model=None, marks: dict[str, float] | None = None,
                         title: str = ""):
    """One line per track of `result` (a `BasinStability`): basin fraction (markers at
    the values computed; hollow where the attractor was reached from the previous
    value's states only) with a band of ±1 standard error; `marks` (text → value)
    drawn as dotted vertical lines. The parameter axis is named by `model`'s
    parameters if given."""
    fig, ax = plt.subplots(figsize=(8, 4.8), constrained_layout=True)
    colors: dict[str, str] = {}
    for track in result.tracks:
        # mirror twins (and a family's later tracks) share a colour; the − direction is dashed
        family = " ".join(w for w in track.name.split() if w not in ("+", "-") and not w.startswith("#"))
        color = colors.setdefault(family, f"C{len(colors) % 10}")
        x = np.array(track.values)
        f = np.array([pt.basin_fraction for pt in track.points])
        se = np.array([pt.basin_fraction_se for pt in track.points])
        seed_only = np.array([pt.seed_only for pt in track.points])
        ax.fill_between(x, np.clip(f - se, 0, 1), np.clip(f + se, 0, 1), color=color, alpha=0.18, lw=0)
        ax.plot(x, f, color=color, lw=1.6, ls="--" if track.direction < 0 else "-", marker="o", ms=4,
                label=track.name)
        if seed_only.any():
            ax.plot(x[seed_only], f[seed_only], ls="none", marker="o", ms=6, mfc="white", mec=color, mew=1.3)
    for text, value in (marks or {}).items():
        ax.axvline(value, color="0.35", ls=":", lw=1.2)
        ax.text(value, 0.98, f"{text} ", transform=ax.get_xaxis_transform(), fontsize=7, color="0.25", ha="right",
                va="top", rotation=90)
    fixed = ", ".join(f"{k} = {v:g}" for k, v in result.params.items() if k in ("a", "eps"))
    ax.set(xlabel=param_label(model, result.name), ylabel="basin fraction (of the sampled starts)", ylim=(0, 1.02),
           title=wrapped(title or f"{result.model}{' at ' + fixed if fixed else ''}: basin stability along "
                         f"{result.name}, {result.n_ic} starts per value (band: ±1 s.e.; hollow: reached "
                         "from the previous value's states only)", 80))
    ax.title.set_fontsize(9)
    ax.legend(fontsize=7, ncol=2, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.grid(alpha=0.3)
    if path is not None:
        fig.savefig(path, dpi=130)
        plt.close(fig)
    return fig
