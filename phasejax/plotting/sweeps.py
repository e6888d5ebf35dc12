"""Figures of sweep datasets: phase diagrams, basin-fraction maps, basin images.

Functions of a finished dataset only (`sweeps.open_dataset`); they never run
a simulation.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.patches import Patch
from matplotlib.ticker import FuncFormatter, NullFormatter

from .._display import with_units, wrapped


def _axis_label(ds, dim: str) -> str:
    """From the store's own attributes (the model's `AbstractParams.units` and `long_names`,
    `state_units` for a basin map's axes)."""
    return with_units(ds[dim].attrs.get("long_name", dim), ds[dim].attrs.get("units", ""))


def _is_log(values: np.ndarray) -> bool:
    v = np.asarray(values, dtype=float)
    if len(v) < 3 or (v <= 0).any():
        return False
    ratios = v[1:] / v[:-1]
    return bool(np.allclose(ratios, ratios[0], rtol=1e-6)) and not np.allclose(np.diff(v), np.diff(v)[0], rtol=1e-6)


def _edges(values: np.ndarray, log: bool) -> np.ndarray:
    v = np.log(values) if log else np.asarray(values, dtype=float)
    if len(v) == 1:
        mid = np.array([v[0] - 0.5, v[0] + 0.5]) if not log else np.array([v[0] - 0.1, v[0] + 0.1])
    else:
        inner = (v[1:] + v[:-1]) / 2
        mid = np.concatenate([[v[0] - (inner[0] - v[0])], inner, [v[-1] + (v[-1] - inner[-1])]])
    return np.exp(mid) if log else mid


def _scales(ax, xlog: bool, ylog: bool) -> None:
    ax.set_xscale("log" if xlog else "linear")
    ax.set_yscale("log" if ylog else "linear")
    for axis, log in ((ax.xaxis, xlog), (ax.yaxis, ylog)):
        if log:  # minor labels of a short log axis collide
            axis.set_minor_formatter(NullFormatter())


def _grid_axes(ds):
    """(row dim, column dim): the phase diagram is drawn with the second swept parameter on x."""
    dims = list(ds.attrs.get("grid_dims", ds["n_r"].dims))
    return dims[0], dims[1] if len(dims) > 1 else None


#: diameter (points) of the dots that mark cells near a boundary, in the map and in its legend
NEAR_DOT_SIZE = 3.0


def plot_phase_diagram(ds, path: str | Path) -> Path:
    """n_r in every cell; the Hopf line of model A on top; cells near a boundary dotted."""
    row, col = _grid_axes(ds)
    n_r = ds["n_r"].values
    top = max(2, int(n_r.max()))
    colours = plt.get_cmap("viridis", top + 1)(np.arange(top + 1))
    cmap, norm = ListedColormap(colours), BoundaryNorm(np.arange(-0.5, top + 1.5), top + 1)
    fig, ax = plt.subplots(figsize=(7.5, 6.2), layout="constrained")
    if col is None:
        x = ds[row].values
        ax.step(x, n_r, where="mid", color="k")
        ax.set_xlabel(_axis_label(ds, row))
        ax.set_ylabel("n_r (stable rolling limit cycles)")
        ax.set_xscale("log" if _is_log(x) else "linear")
    else:
        xs, ys = ds[col].values, ds[row].values
        xlog, ylog = _is_log(xs), _is_log(ys)
        mesh = ax.pcolormesh(_edges(xs, xlog), _edges(ys, ylog), n_r, cmap=cmap, norm=norm)
        bar = fig.colorbar(mesh, ax=ax, ticks=np.arange(top + 1))
        bar.set_label("n_r: coexisting stable rolling limit cycles (mirror pairs once)")
        near = ds["near_boundary"].values
        jj, ii = np.meshgrid(np.arange(len(xs)), np.arange(len(ys)))
        handles = []
        if near.any():
            # the legend's marker is drawn exactly as the dots are (ms is the diameter, s the area, in points)
            ax.scatter(xs[jj[near]], ys[ii[near]], s=NEAR_DOT_SIZE ** 2, c="w", edgecolors="k", linewidths=0.4,
                       zorder=4)
            handles.append(plt.Line2D([], [], ls="", marker="o", ms=NEAR_DOT_SIZE, mfc="w", mec="k", mew=0.4,
                                      label="cell near a boundary (docs/jobs.md)"))
        if "hopf_a" in ds and len(ds["hopf_a"]):
            a, eps = ds["hopf_a"].values, ds["hopf_eps"].values
            pieces = ds["hopf_component"].values if "hopf_component" in ds else np.zeros(len(a), int)
            for piece in np.unique(pieces):
                on = pieces == piece
                hx, hy = (eps[on], a[on]) if (row, col) == ("a", "eps") else (a[on], eps[on])
                ax.plot(hx, hy, color="red", lw=2)
            handles.append(plt.Line2D([], [], color="red", lw=2, label="Hopf line of model A (off → on mode)"))
        if "border_curve" in ds and ds.sizes.get("border_point", 0):
            handles += _draw_borders(ax, ds, row, col)
        _scales(ax, xlog, ylog)
        ax.set_xlim(_edges(xs, xlog)[[0, -1]])
        ax.set_ylim(_edges(ys, ylog)[[0, -1]])
        ax.set_xlabel(_axis_label(ds, col))
        ax.set_ylabel(_axis_label(ds, row))
        if handles:  # below the axes, outside the data
            fig.legend(handles=handles, loc="outside lower center", ncol=2, fontsize=8, markerscale=1.0)
    cfg = ds.attrs.get("job_name", "")
    # two lines at least: on one, a job name longer than fig2's ran the title off the figure's left edge
    ax.set_title(wrapped(f"{ds.attrs.get('model', '')} phase diagram ({cfg})\n{ds.sizes.get('ic', 0)} random "
                         "initial conditions per cell", 60))
    path = Path(path)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


BORDER_STYLE = {"fold": ("black", "-"), "period_doubling": ("tab:orange", "-"), "torus": ("tab:pink", "-"),
                "branch_point": ("tab:cyan", "--"), "period_blowup": ("tab:gray", ":"),
                "reversal": ("tab:orange", "--")}


def _draw_borders(ax, ds, row, col) -> list:
    """The border curves (by continuation) over the map: colour by type; a curve that does not bound a
    region of stability is drawn thin."""
    curve = ds["border_curve"].values
    types = ds["border_type"].values
    bounds = ds["border_bounds_stability"].values
    ys, xs = ds[f"border_{row}"].values, ds[f"border_{col}"].values
    handles, seen = [], set()
    for c in np.unique(curve):
        on = curve == c
        if on.sum() < 2:
            continue  # a point that could not be continued (a branch point) draws no curve
        kind = str(types[on][0])
        colour, line = BORDER_STYLE.get(kind, ("k", "-"))
        strong = bool(bounds[on][0])
        ax.plot(xs[on], ys[on], color=colour, ls=line, lw=2.2 if strong else 0.9,
                path_effects=None, zorder=3 if strong else 2)
        if (kind, strong) not in seen:
            seen.add((kind, strong))
            name = "reversal (rolling | back-and-forth)" if kind == "reversal" else kind.replace("_", " ")
            what = name + (" curve (bounds a stable branch)" if strong else " curve (unstable side)")
            handles.append(plt.Line2D([], [], color=colour, ls=line, lw=2.2 if strong else 0.9, label=what))
    return handles


def plot_basin_fractions(ds, path: str | Path, *, max_panels: int = 9) -> Path:
    """One map per attractor class (the most widespread first): its basin fraction in every cell."""
    row, col = _grid_axes(ds)
    frac = ds["basin_fraction"]
    names = list(ds["class"].values)
    weight = frac.values.reshape(-1, len(names)).sum(axis=0)
    order = [k for k in np.argsort(-weight) if weight[k] > 0][:max_panels]
    n = max(1, len(order))
    ncols = min(3, n)
    nrows = int(np.ceil(n / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.6 * ncols, 3.8 * nrows), constrained_layout=True,
                             squeeze=False)
    for panel, ax in zip(range(nrows * ncols), axes.flat):
        if panel >= len(order):
            ax.set_axis_off()
            continue
        k = order[panel]
        values = frac.values[..., k]
        if col is None:
            ax.plot(ds[row].values, values, "o-")
            ax.set_xlabel(_axis_label(ds, row))
            ax.set_ylabel("basin fraction")
        else:
            xs, ys = ds[col].values, ds[row].values
            xlog, ylog = _is_log(xs), _is_log(ys)
            mesh = ax.pcolormesh(_edges(xs, xlog), _edges(ys, ylog), values, vmin=0, vmax=1, cmap="magma")
            fig.colorbar(mesh, ax=ax, label="basin fraction")
            _scales(ax, xlog, ylog)
            ax.set_xlabel(_axis_label(ds, col))
            ax.set_ylabel(_axis_label(ds, row))
        ax.set_title(names[k], fontsize=10)
    reached = int((weight > 0).sum())
    left_out = reached - len(order)
    shown = (f"all {reached} classes reached" if not left_out else
             f"the {len(order)} most widespread of {reached} classes reached; {left_out} not shown")
    never = len(names) - reached
    # two lines: one is wider than a three-panel figure
    fig.suptitle("basin fraction of each attractor class (random initial conditions)\n" + shown
                 + (f" ({never} more of the registry never reached by a random start)" if never else ""))
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_basins(ds, path: str | Path) -> Path:
    """The basin image: each pixel coloured by the attractor its initial condition reaches."""
    ydim, xdim = ds.attrs.get("grid_dims", list(ds["label"].dims))
    label = ds["label"].values
    names = list(ds["class"].values)
    colours = plt.get_cmap("tab20", max(len(names), 1))(np.arange(len(names)))
    fig, ax = plt.subplots(figsize=(8.5, 6), constrained_layout=True)
    xs, ys = ds[xdim].values, ds[ydim].values
    ax.pcolormesh(_edges(xs, False), _edges(ys, False), label, cmap=ListedColormap(colours),
                  norm=BoundaryNorm(np.arange(-0.5, len(names) + 0.5), len(names)))
    ax.set_xlabel(_axis_label(ds, xdim))
    ax.set_ylabel(_axis_label(ds, ydim))
    velocity = ds["class_mean_velocity"].values if "class_mean_velocity" in ds else [np.nan] * len(names)
    attrs = ds["class_mean_velocity"].attrs if "class_mean_velocity" in ds else {}
    symbol = f"⟨{attrs.get('symbol', 'v')}⟩"
    units = attrs.get("units", "")
    handles = []
    for k, name in enumerate(names):
        text = f"{name} ({100 * float(ds['basin_fraction'].values[k]):.1f} %"
        text += f", {symbol} = {velocity[k]:+.3f} {units}".rstrip() + ")" if np.isfinite(velocity[k]) else ")"
        handles.append(Patch(color=colours[k], label=text))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1), fontsize=8, title="attractor reached")
    # from the axes' left edge: centred over the axes, a long title ran off the figure's left edge
    ax.set_title(wrapped(f"basins of {ds.attrs.get('model', '')} at {ds.attrs.get('parameter_point', '')}".strip(),
                         70), loc="left")
    path = Path(path)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def plot_uncertainty(ds, path: str | Path) -> Path:
    """A basin map's uncertain fraction f(ε) against ε (pixels) on log–log axes, with the
    fitted line f ∝ ε^α (its slope the stored `uncertainty_exponent`, through the centroid
    of the fitted points, as least squares puts it), the slope 1 of a smooth boundary for
    reference, and S_b, S_bb in the title (sweeps/basin_entropy.py)."""
    eps = ds["uncertainty_eps"].values.astype(float)
    fraction = ds["uncertain_fraction"].values.astype(float)
    alpha, alpha_se = float(ds["uncertainty_exponent"]), float(ds["uncertainty_exponent_stderr"])
    used = fraction > 0  # the points the fit used: log f is undefined at f = 0
    fig, ax = plt.subplots(figsize=(7, 5), constrained_layout=True)
    n_pixels = ds["uncertain_fraction"].attrs.get("n_pixels")
    ax.plot(eps[used], fraction[used], "o", color="k", ms=6, zorder=3,
            label=f"uncertain fraction f(ε) of {n_pixels} pixels" if n_pixels else "uncertain fraction f(ε)")
    if used.any():
        x, y = np.log(eps[used]), np.log(fraction[used])
        span = np.geomspace(eps[used].min() / 1.2, eps[used].max() * 1.2, 50)
        if np.isfinite(alpha):
            error = f" ± {alpha_se:.3f}" if np.isfinite(alpha_se) else ""
            ax.plot(span, np.exp(y.mean() + alpha * (np.log(span) - x.mean())), color="tab:red", lw=1.8,
                    label=rf"least-squares fit $f \propto \varepsilon^\alpha$: α = {alpha:.3f}{error} "
                          f"(boundary dimension 2 − α = {2 - alpha:.3f})")
        else:
            ax.plot([], [], " ", label="α undefined: fewer than two ε with uncertain pixels")
        ax.plot(span, np.exp(y.mean() + np.log(span) - x.mean()), color="0.5", ls="--", lw=1.2,
                label="slope 1: a smooth boundary")
    if (~used).any():
        ax.plot([], [], " ", label=f"f = 0 (not drawn) at ε = {', '.join(f'{e:g}' for e in eps[~used])}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xticks(eps, [f"{e:g}" for e in eps])
    ax.xaxis.set_minor_formatter(NullFormatter())
    # a decade or two of f: label 2 and 5 times each power of ten as well, in plain numbers
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.yaxis.set_minor_formatter(FuncFormatter(
        lambda v, _: f"{v:g}" if v > 0 and round(v / 10 ** np.floor(np.log10(v))) in (2, 5) else ""))
    ax.set_xlabel("ε: distance to the pixels compared (pixels)")
    ax.set_ylabel("uncertain fraction f(ε) (of the pixels tested)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper left")

    def pm(name: str) -> str:
        value, error = float(ds[name]), float(ds[f"{name}_stderr"])
        return "undefined" if not np.isfinite(value) else f"{value:.3f}" + (f" ± {error:.3f}" if np.isfinite(error)
                                                                           else "")

    size = ds["basin_entropy"].attrs.get("box_size", "")
    point = f"basins of {ds.attrs.get('model', '')} at {ds.attrs.get('parameter_point', '')}".strip()
    ax.set_title(wrapped(f"{point}: uncertain fraction f(ε)", 70)
                 + f"\nbasin entropy in boxes of {size} × {size} pixels (nat; log 2 = {np.log(2):.3f}):\n"
                 f"S_b = {pm('basin_entropy')}, S_bb = {pm('boundary_basin_entropy')}", loc="left", fontsize=10)
    path = Path(path)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def plot_dataset(ds, out: str | Path | None, *, stem: str | None = None) -> list[Path]:
    """Every figure a dataset has: phase diagram + basin fractions, or the basin image and
    its uncertain fraction (`plot_uncertainty`; where the map had an ε to test, 3 pixels a side).

    `out` is a PNG path (the main figure there, the others beside it with a
    suffix) or a folder; default: the job's name in the current folder."""
    stem = stem or ds.attrs.get("job_name", "phasejax")
    out = Path(out) if out is not None else Path(f"{stem}.png")
    if out.suffix.lower() != ".png":
        out = out / f"{stem}.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    if ds.attrs.get("kind") == "basins":
        figures = [plot_basins(ds, out)]
        if ds.sizes.get("uncertainty_eps", 0):
            figures.append(plot_uncertainty(ds, out.with_name(out.stem + "_uncertainty.png")))
        return figures
    return [plot_phase_diagram(ds, out), plot_basin_fractions(ds, out.with_name(out.stem + "_basin_fractions.png"))]
