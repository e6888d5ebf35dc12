"""Time series and phase plane of one trajectory's saved window (the paper's
mode figures: x(t), v_b(t) and the (x, v_b) plane)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # figures go to files; no display is needed or assumed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .._display import with_units  # noqa: E402
from ..models import AbstractModel  # noqa: E402



def finish_figure(fig, path, title: str = "", *, dpi: int = 120, ax=None):
    """The end every figure function shares: the title (the axes' own, when `ax` is given,
    else the figure's), then, when `path` is given, the PNG written and the figure closed."""
    if title:
        (ax.set_title if ax is not None else fig.suptitle)(title)
    if path is not None:
        fig.savefig(path, dpi=dpi)
        plt.close(fig)
    return fig

def _rates(model: AbstractModel, params, ys: np.ndarray, index: int) -> np.ndarray:
    """d/dt of coordinate `index` along the window ys (n, dim), from the vector field."""
    return np.asarray(model.vector_field(0.0, ys.T, params))[index]


def _coordinate_label(name: str) -> str:
    """x1 -> $x_{1}$, x -> $x$: a state name as a math label."""
    stem = name.rstrip("0123456789")
    return f"${stem}_{{{name[len(stem):]}}}$" if stem != name else f"${name}$"


def quantity_label(q, *, mean: bool = False) -> str:
    """An axis label for a `models.Quantity`: ``barrel velocity $v_b$ (m/s)``, or with
    `mean` ``mean barrel velocity $\\langle v_b\\rangle$ (m/s)``."""
    if mean:
        return with_units(rf"mean {q.name} $\langle {q.symbol}\rangle$", q.units)
    return with_units(f"{q.name} ${q.symbol}$", q.units)


def plot_window(model: AbstractModel, params, t, ys, *, title: str = "", path=None):
    """Three panels from a window `ys` of shape (n, dim) sampled at times `t`:
    the actuator coordinate(s) (`model.actuator_indices`: the barrels' ball
    positions) against time, the velocity against time, and the phase plane
    (actuator, velocity). For a rolling model the velocity is `model.velocity`
    (the barrel's v_b = R φ'), named by `model.velocity_quantity`; otherwise the
    first actuator's rate (the fixed rod's dx/dt). Units from `model.state_units`."""
    t = np.asarray(t)
    ys = np.asarray(ys)
    rods = list(model.actuator_indices)
    units = model.state_units
    if model.rolls:
        velocity = np.asarray(model.velocity(ys, params))
        v_label = quantity_label(model.velocity_quantity)
    else:
        velocity = _rates(model, params, ys, rods[0])
        rate_units = f"{units[rods[0]]}/s" if units[rods[0]] else "1/s"
        v_label = with_units(f"rate of {_coordinate_label(model.state_names[rods[0]])}", rate_units)
    names = ", ".join(_coordinate_label(model.state_names[i]) for i in rods)
    x_label = with_units(f"actuator {names}", units[rods[0]])

    fig, (ax_x, ax_v, ax_phase) = plt.subplots(1, 3, figsize=(14, 4.2), constrained_layout=True)
    for i in rods:
        label = _coordinate_label(model.state_names[i])
        ax_x.plot(t, ys[:, i], lw=1.0, label=label)
        ax_phase.plot(ys[:, i], velocity, lw=0.8, label=label)
    ax_x.set(xlabel="time t (s)", ylabel=x_label, title="actuator")
    ax_v.plot(t, velocity, lw=1.0, color="C3")
    ax_v.axhline(0.0, color="0.6", lw=0.6)
    ax_v.set(xlabel="time t (s)", ylabel=v_label, title="velocity")
    ax_phase.set(xlabel=x_label, ylabel=v_label, title="phase plane")
    if len(rods) > 1:
        ax_x.legend(title="rod", loc="upper right")
        ax_phase.legend(title="rod", loc="upper right")
    return finish_figure(fig, path, title)


def _room_for_legend(ax, fraction=0.3):
    """Raise the top of the y range so that a legend in the upper corner sits above the curves."""
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi + fraction * (hi - lo))


def plot_modes(model, params, modes, *, title: str = "", path=None):
    """One row per mode: ball position(s) x_k(t), the barrel velocity v_b(t)
    with its mean ⟨v_b⟩, the (x_k, v_b) phase plane and, with two rods, the
    (x_1, x_2) plane (the paper's mode figures).

    `modes` is a list of dicts with ``t`` and ``ys`` (a window of shape
    (n, dim) sampled at `t`), ``name`` (the row's title, e.g. "rolling 1:1,
    T = 1.892 s") and optionally ``mean_velocity`` (drawn as a dashed line)
    and ``params`` (the row's parameters if they differ from `params`).
    Time is drawn from the window's start.
    """
    rods = list(model.actuator_indices)
    two = len(rods) == 2
    names = ["$x$"] if len(rods) == 1 else ["$x_{%d}$" % (k + 1) for k in range(len(rods))]
    ncols = 4 if two else 3
    fig, axes = plt.subplots(len(modes), ncols, figsize=(4.0 * ncols, 3.0 * len(modes)), squeeze=False,
                             constrained_layout=True)
    v_label = r"$v_b = R\,\dot\varphi$ (m/s)"
    for row, mode in zip(axes, modes):
        p = mode.get("params", params)
        t = np.asarray(mode["t"]) - mode["t"][0]
        ys = np.asarray(mode["ys"])
        v = np.asarray(model.velocity(ys, p))
        at_rest = float(np.max(np.abs(v))) < 1e-6  # the 0:1 cycle: v_b is 0 up to rounding
        ax_x, ax_v, ax_p = row[:3]
        for k, i in enumerate(rods):
            ax_x.plot(t, ys[:, i], lw=1.0, color=f"C{k}", label=names[k])
            if at_rest:  # (x, v_b) would be a line: draw the ball's own phase plane instead
                ax_p.plot(ys[:, i], _rates(model, p, ys, i), lw=0.8, color=f"C{k}",
                          label=f"({names[k]}, d{names[k]}/dt)")
            else:
                ax_p.plot(ys[:, i], v, lw=0.8, color=f"C{k}", label=f"({names[k]}, $v_b$)")
        ax_x.axhline(0.0, color="0.6", lw=0.6)
        ax_x.set(xlabel="time t − t₀ (s)", ylabel="ball position on its rod (m)", xlim=(t[0], t[-1]))
        ax_x.set_title(mode["name"], loc="left", fontsize=10)
        ax_v.plot(t, v, lw=1.0, color="C3", label="$v_b(t)$")
        if mode.get("mean_velocity") is not None:
            ax_v.axhline(mode["mean_velocity"], color="k", lw=0.9, ls="--",
                         label=r"$\langle v_b\rangle$ = %.3f m/s" % mode["mean_velocity"])
        ax_v.axhline(0.0, color="0.6", lw=0.6)
        ax_v.set(xlabel="time t − t₀ (s)", ylabel=v_label, xlim=(t[0], t[-1]))
        if at_rest:
            ax_v.set_ylim(-1.0, 1.0)
            ax_p.set(xlabel="ball position on its rod (m)", ylabel="ball velocity along its rod (m/s)")
            ax_p.set_title("barrel at rest: the ball's own phase plane", fontsize=9)
        else:
            ax_p.set(xlabel="ball position on its rod (m)", ylabel=v_label)
        for ax in row[:3]:
            _room_for_legend(ax)
            ax.legend(loc="upper right", fontsize=8)
        if two:
            ax_q = row[3]
            ax_q.plot(ys[:, rods[0]], ys[:, rods[1]], lw=0.8, color="C4", label="($x_1$, $x_2$)")
            ax_q.plot([0], [0], "k+", ms=8, label="the axis")
            reach = 1.05 * float(np.max(np.abs(ys[:, rods])))
            ax_q.set(xlim=(-reach, reach), ylim=(-reach, 1.5 * reach), aspect="equal",  # room for the legend
                     xlabel="ball 1 on rod 1, $x_1$ (m)", ylabel="ball 2 on rod 2, $x_2$ (m)")
            ax_q.legend(loc="upper right", fontsize=8)
    return finish_figure(fig, path, title, dpi=110)
