"""Figures of the switching experiment: v_b(t) of the runs superimposed (the
paper's figure), and the outcome of a sweep against the phase of the switch."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .timeseries import finish_figure  # noqa: E402


def plot_switch_traces(result, *, title: str = "", path=None):
    """v_b of every run against the time since the end of the settling, a
    dashed line at each run's switch, the outcome in the legend."""
    fig, ax = plt.subplots(figsize=(10, 4.2), constrained_layout=True)
    for k, run in enumerate(result.runs):
        color = f"C{k % 10}"
        outcome = run.kind if run.label is None else f"{run.kind} {run.label}"
        if run.mean_velocity is not None:
            outcome += f", ⟨v_b⟩ = {run.mean_velocity:+.3f} m/s"
        ax.plot(result.trace_t, result.trace_v[k], lw=1.0, color=color,
                label=f"switch at t = {run.t_switch:g} s → {outcome}")
        ax.axvline(run.t_switch, color=color, lw=0.8, ls="--")
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set(xlabel="time since the end of the settling t (s)",
           ylabel=r"barrel velocity $v_b = R\,\dot\varphi$ (m/s)", xlim=(result.trace_t[0], result.trace_t[-1]))
    ax.legend(loc="upper left", fontsize=8)
    return finish_figure(fig, path, title, ax=ax)


def plot_switch_phase_map(result, *, title: str = "", path=None):
    """Left: the direction each run ends up rolling in against the phase of
    the starting cycle at its switch; right: the same against the switch time."""
    runs = [r for r in result.runs if r.phase is not None]
    phase = np.array([r.phase for r in runs])
    t = np.array([r.t_switch for r in runs])
    direction = np.array([r.direction for r in runs])
    fig, (ax_p, ax_t) = plt.subplots(1, 2, figsize=(12, 4.2), constrained_layout=True)
    for d, name, color in ((1, "rolls right (+1)", "C0"), (-1, "rolls left (−1)", "C3"), (0, "no rolling (0)", "0.5")):
        pick = direction == d
        if pick.any():
            ax_p.scatter(phase[pick], direction[pick], s=14, color=color, label=name)
            ax_t.scatter(t[pick], direction[pick], s=14, color=color, label=name)
    period = result.start.period
    ax_p.set(xlabel="phase of the starting cycle at the switch (period %s)" %
             ("?" if period is None else f"{period:.3f} s"), ylabel="direction of the final motion",
             xlim=(0, 1), ylim=(-1.5, 1.5), yticks=[-1, 0, 1])
    ax_t.set(xlabel="switch time after the settling t_switch (s)", ylabel="direction of the final motion",
             ylim=(-1.5, 1.5), yticks=[-1, 0, 1])
    ax_p.legend(loc="center right", fontsize=8)
    return finish_figure(fig, path, title)
