"""`phasejax.plotting.plot_modes`, the mode figures of docs/modes.md (drawn
here from made-up windows: no integration)."""

import matplotlib.pyplot as plt
import numpy as np

from phasejax.plotting import plot_modes


def _window(model, n, dphi):
    t = np.linspace(0.0, 2.0, n)
    ys = np.zeros((n, model.dim))
    ys[:, 1] = dphi
    for k, name in enumerate(model.state_names):
        if name.startswith("x"):
            ys[:, k] = 0.4 * np.sin(2 * np.pi * t + k)
            ys[:, k + 1] = 0.8 * np.pi * np.cos(2 * np.pi * t + k)
    return t, ys


def test_two_rod_rows_have_four_labelled_panels(barrel2, tmp_path):
    p = barrel2.default_params()
    rolling, resting = _window(barrel2, 50, 2.0), _window(barrel2, 50, 0.0)
    modes = [{"t": rolling[0] + 50, "ys": rolling[1], "name": "rolling", "mean_velocity": 2.0},
             {"t": resting[0], "ys": resting[1], "name": "at rest"}]
    fig = plot_modes(barrel2, p, modes, title="test")
    axes = fig.axes
    assert len(axes) == 8
    assert all(ax.get_xlabel() and ax.get_ylabel() and ax.get_legend() is not None for ax in axes)
    assert axes[0].get_xlim()[0] == 0.0  # time from the window's start
    assert axes[3].get_xlabel().startswith("ball 1") and axes[3].get_ylabel().startswith("ball 2")
    # a barrel at rest gets the ball's own phase plane, not a line at v_b = 0
    assert "ball velocity" in axes[6].get_ylabel()
    plt.close(fig)
    plot_modes(barrel2, p, modes, path=tmp_path / "modes.png")
    assert (tmp_path / "modes.png").read_bytes()[:4] == b"\x89PNG"
