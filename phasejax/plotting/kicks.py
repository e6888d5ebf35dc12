"""The kick matrix as a heat map: a row per kicked attractor, its minimal fatal shock
in the first column and the smallest kick into each other attractor in the others,
every cell annotated with its size (box-scaled norm, `attractors.kicks`)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # figures go to files; no display is needed or assumed
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.ticker import NullFormatter

from .._display import wrapped

FATAL_COLUMN = "fatal shock"


def kick_table(result) -> tuple[list[str], list[str], np.ndarray, list[str | None]]:
    """(row names, column names, sizes, where each fatal shock lands) of a `KickMatrix` or its
    `as_dict` / JSON form. The columns: the fatal shock, then the kicked attractors in row
    order (so the diagonal is the square block's), then every other target as first met.
    A size is NaN on the diagonal and where no kick up to the largest tried reached the target."""
    data = result.as_dict() if hasattr(result, "as_dict") else result
    rows = [entry["name"] for entry in data["kicks"]]
    others = []
    for entry in data["kicks"]:
        others += [t["name"] for t in entry["to"] if t["name"] not in rows and t["name"] not in others]
    columns = [FATAL_COLUMN, *rows, *others]
    sizes = np.full((len(rows), len(columns)), np.nan)
    lands = []
    for i, entry in enumerate(data["kicks"]):
        fatal = entry["minimal_fatal_shock"]
        sizes[i, 0] = np.nan if fatal["size"] is None else fatal["size"]
        lands.append(fatal.get("lands_in"))
        for t in entry["to"]:
            if t["size"] is not None:
                sizes[i, columns.index(t["name"])] = t["size"]
    return rows, columns, sizes, lands


def plot_kick_matrix(result, path=None, *, title: str = ""):
    """The heat map of `result` (a `KickMatrix`, or its `as_dict` / JSON form): colour by
    kick size on a log scale, each cell's size written in it (the fatal shock's with the
    attractor it lands in), "·" on the diagonal, "–" where no kick tried reached the target."""
    data = result.as_dict() if hasattr(result, "as_dict") else result
    rows, columns, sizes, lands = kick_table(data)
    fig, ax = plt.subplots(figsize=(1.25 * len(columns) + 3.2, 0.62 * len(rows) + 2.6), constrained_layout=True)
    finite = sizes[np.isfinite(sizes)]
    low, high = (finite.min(), finite.max()) if finite.size else (0.1, 1.0)
    if high <= low * 1.01:  # one size only: a range around it, so that the colour bar has one
        low, high = low / 1.5, high * 1.5
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.88")  # the diagonal and the targets not reached
    norm = LogNorm(low, high)
    image = ax.imshow(np.ma.masked_invalid(sizes), cmap=cmap, norm=norm, aspect="auto")
    bar = fig.colorbar(image, ax=ax, shrink=0.9)
    bar.set_label("kick size (box-scaled norm)")
    # plain numbers at 1, 2, 5 times the powers of ten, not 4 × 10⁻¹ on the minor ticks
    ticks = [m * 10.0**k for k in range(int(np.floor(np.log10(low))), int(np.ceil(np.log10(high))) + 1)
             for m in (1, 2, 5) if low <= m * 10.0**k <= high]
    if len(ticks) < 2:  # a range narrower than from one of them to the next: its ends
        ticks = sorted(set(ticks) | {float(f"{low:.2g}"), float(f"{high:.2g}")} - {0.0})
        ticks = [t for t in ticks if low <= t <= high] or [low, high]
    bar.set_ticks(ticks, labels=[f"{t:g}" for t in ticks])
    bar.ax.yaxis.set_minor_formatter(NullFormatter())
    for i in range(len(rows)):
        for j, column in enumerate(columns):
            value = sizes[i, j]
            size = 8
            if column == rows[i]:
                text, colour, size = "·", "0.3", 16
            elif not np.isfinite(value):
                text, colour = "–", "0.3"
            else:
                text = f"{value:.4f}"
                if j == 0 and lands[i]:
                    text += f"\n→ {lands[i]}"
                # dark text on the light end of viridis, light text on the dark end
                colour = "black" if norm(value) > 0.6 else "white"
            ax.text(j, i, text, ha="center", va="center", fontsize=size, color=colour)
    ax.axvline(0.5, color="white", lw=3)  # the fatal shock is a column of its own, the minimum of the others
    ax.set_xticks(range(len(columns)), [c.replace(" (not in the catalogue)", "\n(not in catalogue)")
                                        for c in columns], rotation=30, ha="right", fontsize=8)
    ax.set_yticks(range(len(rows)), rows, fontsize=8)
    ax.set_xlabel("lands in: the attractor reached after the kick (first column: any other than the kicked one)")
    ax.set_ylabel("kicked attractor (from)")
    params = data.get("params", {})
    point = ", ".join(f"{k} = {params[k]:g}" for k in ("a", "eps") if isinstance(params.get(k), (int, float)))
    scale = ", ".join(f"w_{c} = {w:.4g}" for c, w in zip(data["coords"], data["widths"]))
    ax.set_title(title or wrapped(f"{data.get('model', '')}{' at ' + point if point else ''}: the smallest kick "
                                  "found from each attractor into each other\n"
                                  f"kicks of {', '.join(data['coords'])}; size √Σ(Δ_i / w_i)² with the sampling "
                                  f"box's widths {scale}", 110), fontsize=9)
    if path is not None:
        fig.savefig(path, dpi=130)
        plt.close(fig)
    return fig
