"""The one-rod barrel's 1:1 mode in MuJoCo beside the reduced model (docs/rigid.md).

Two rows, a = 1.9, both from the state of the reduced model's certified 1:1
cycle (as `phasejax attractors --a 1.9 --eps E --json` gives it), integrated
for 20 s by MuJoCo (`RigidBarrel`, default options) and by the reduced ODE
(tsit5 at 1e-10):

- ε = 0.25: v_b(t) of both over the last 6 s, and |Δφ|, |Δx| between them over
  the 20 s (log scale);
- ε = 0.5: v_b(t) of both over the first 6 s, and the height of MuJoCo's axis
  above its resting height with the reduced model's normal force N(t)
  (`ground_reaction`): where N < 0 the reduced barrel would need the ground to
  pull it down, and the MuJoCo barrel leaves the ground.

Writes docs/figures/rigid_1to1_a1.9.png (``--out DIR`` elsewhere); about 1 min
on 2 shared cores, the two catalogues most of it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from phasejax import flow  # noqa: E402
from phasejax.attractors import catalogue  # noqa: E402
from phasejax.models import get_model  # noqa: E402
from phasejax.rigid import RigidBarrel, ground_reaction  # noqa: E402

OUT = Path(__file__).resolve().parents[1] / "docs" / "figures"
T1, SHOWN = 20.0, 6.0


def _one_to_one(model, params):
    entry = next(e for e in catalogue(model, params).attractors
                 if e.label == "1:1" and e.direction == 1 and e.certified == "stable")
    return np.array(entry.state)


def main(out: Path) -> Path:
    model = get_model("barrel1")
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), constrained_layout=True)
    for row, eps in zip(axes, (0.25, 0.5)):
        params = model.default_params().replace(eps=eps)
        y0 = _one_to_one(model, params)
        rigid = RigidBarrel(model, params).run(y0, T1, save_dt=0.005)
        reduced = flow.integrate(model, params, y0, T1, window=T1, save_dt=0.005,
                                 solver=flow.Solver(method="tsit5", rtol=1e-10, atol=1e-10))
        t, ys = np.asarray(reduced.window_t), np.asarray(reduced.window)
        shown = t >= T1 - SHOWN if eps == 0.25 else t <= SHOWN
        left, right = row
        left.plot(t[shown], params.R * ys[shown, 1], color="k", lw=2.2, label="reduced ODE")
        left.plot(rigid.window_t[shown], params.R * rigid.window[shown, 1], color="tab:orange", lw=1.1,
                  label="MuJoCo")
        left.set(xlabel="t (s)", ylabel="v_b = R φ' (m/s)", title=f"1:1 at a = 1.9, ε = {eps:g}: barrel velocity")
        left.legend(loc="lower right", fontsize=8)
        if eps == 0.25:
            for column, name in ((0, "φ (rad)"), (2, "x (m)")):
                right.semilogy(t[1:], np.abs(rigid.window[1:, column] - ys[1:, column]), label=f"|Δ{name}|")
            right.set(xlabel="t (s)", ylabel="|MuJoCo − reduced|", title="difference from the same start")
            right.legend(fontsize=8, loc="lower right")
        else:
            normal, _ = ground_reaction(model, params, ys[shown])
            right.plot(t[shown], 1e3 * rigid.axis_window[shown, 1], color="tab:orange", label="MuJoCo: axis height")
            right.set(xlabel="t (s)", ylabel="axis height above rest (mm)", title="the barrel leaves the ground")
            twin = right.twinx()
            twin.plot(t[shown], normal, color="k", lw=1, ls="--", label="reduced: normal force N")
            twin.axhline(0, color="gray", lw=0.6)
            twin.set_ylabel("N (newton)")
            handles = right.get_legend_handles_labels()[0] + twin.get_legend_handles_labels()[0]
            right.legend(handles, [h.get_label() for h in handles], fontsize=8, loc="upper left",
                         bbox_to_anchor=(0.0, -0.14), ncol=2, frameon=False)
    path = out / "rigid_1to1_a1.9.png"
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")
    return path


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT, help="folder for the figure")
    main(parser.parse_args().out)
