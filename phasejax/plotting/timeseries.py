"""Time series and phase plane of one trajectory's saved window (the paper's
mode figures: x(t), v_b(t) and the (x, v_b) plane)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # figures go to files; no display is needed or assumed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..models import AbstractModel  # noqa: E402


def plot_window(model: AbstractModel, params, t, ys, *, title: str = "", path=None):
    """Three panels from a window `ys` of shape (n, dim) sampled at times `t`:
    ball position(s) against time, the velocity against time, and the phase
    plane (ball position, velocity). For a rolling model the velocity is the
    barrel's v_b = R φ'; for the fixed rod, the ball's dx/dt."""
    t = np.asarray(t)
    ys = np.asarray(ys)
    if model.rolls:
        rods = [i for i, name in enumerate(model.state_names) if name.startswith("x")]
        velocity = np.asarray(model.velocity(ys, params))
        v_label = r"barrel velocity $v_b = R\,\dot\varphi$ (m/s)"
    else:
        rods = [model.state_names.index("x")]
        velocity = ys[:, model.state_names.index("v")]
        v_label = r"ball velocity $\dot x$ (m/s)"

    fig, (ax_x, ax_v, ax_phase) = plt.subplots(1, 3, figsize=(14, 4.2), constrained_layout=True)
    for i in rods:
        label = "$x_{%s}$" % model.state_names[i][1:] if len(model.state_names[i]) > 1 else "$x$"
        ax_x.plot(t, ys[:, i], lw=1.0, label=label)
        ax_phase.plot(ys[:, i], velocity, lw=0.8, label=label)
    ax_x.set(xlabel="time t (s)", ylabel="ball position on rod x (m)", title="ball position")
    ax_v.plot(t, velocity, lw=1.0, color="C3")
    ax_v.axhline(0.0, color="0.6", lw=0.6)
    ax_v.set(xlabel="time t (s)", ylabel=v_label, title="velocity")
    ax_phase.set(xlabel="ball position on rod x (m)", ylabel=v_label, title="phase plane")
    if len(rods) > 1:
        ax_x.legend(title="rod", loc="upper right")
        ax_phase.legend(title="rod", loc="upper right")
    if title:
        fig.suptitle(title)
    if path is not None:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig
