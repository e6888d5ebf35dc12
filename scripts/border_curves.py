"""The borders of the one-rod barrel's stable rolling regions in the (ε, a)
plane: every fold, period doubling, torus point and period-blowup end of the
branches of the 1:3 and 1:1 modes of a = 1.9, ε = 0.25 (continued in ε),
continued in a by `phasejax continue --curves a`.

    python scripts/border_curves.py [--curve-steps 120] [--replot] [--out docs/figures]

Writes docs/figures/border_curves.json ({"1:3": <the CLI's JSON>, "1:1": <same>})
and docs/figures/border_curves.png (ε log-scaled on x, a on y). Method and
results: docs/cycles.md, "Two-parameter continuation".
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "figures"
STYLES = {"fold": ("C0", "fold of cycles"), "period_doubling": ("C3", "period doubling"),
          "torus": ("C2", "torus (Neimark–Sacker)"), "period_blowup": ("C4", "fixed period (homoclinic approx.)")}
MODE_STYLE = {"1:3": "-", "1:1": ":"}


def run(mode: str, steps: int) -> dict:
    cmd = [sys.executable, "-m", "phasejax.cli", "continue", "--model", "barrel1", "--a", "1.9", "--eps", "0.25",
           "--mode", mode, "--param", "eps", "--curves", "a", "--curve-steps", str(steps), "--json"]
    started = time.perf_counter()
    out = subprocess.run(cmd, cwd=ROOT, check=True, stdout=subprocess.PIPE, text=True).stdout
    print(f"{mode}: {time.perf_counter() - started:.0f} s", file=sys.stderr, flush=True)
    return json.loads(out)


def plot(results: dict, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(7.5, 5.5), constrained_layout=True)
    for mode, result in results.items():
        for c in result["curves"]:
            if c["type"] not in STYLES or c["same_as"] is not None or len(c["eps"]) < 2:
                continue
            color = STYLES[c["type"]][0]
            ax.plot([e if e is not None else float("nan") for e in c["eps"]],
                    [a if a is not None else float("nan") for a in c["a"]], color=color,
                    lw=2.0 if c["bounds_stability"] else 1.0, ls="-" if c["bounds_stability"] else "--",
                    alpha=0.9 if mode == "1:3" else 0.5)
            for m in c["met"]:
                if m["type"] == "cusp":
                    ax.plot(m["eps"], m["a"], "x", color=color, ms=9, mew=2)
        for c in result["curves"]:
            o = c["origin_values"]
            ax.plot(o["eps"], o["a"], "o", mfc="white", mec=STYLES.get(c["type"], ("0.4",))[0], ms=6)
    ax.set_xscale("log")
    ax.set(xlabel=r"adaption rate $\varepsilon$ (m²/s)", ylabel=r"neuron gain $a$ (1/m)",
           title="one-rod barrel: the special points of the 1:1/1:3 branch of a = 1.9 (circles)\n"
                 "continued in a; dashed: on unstable cycles")
    ax.title.set_fontsize(10)
    present = {c["type"] for r in results.values() for c in r["curves"] if len(c["eps"]) > 1}
    handles = [Line2D([], [], color=c, lw=2, label=text) for t, (c, text) in STYLES.items() if t in present]
    handles += [Line2D([], [], color="0.3", lw=2, label="bounds the stable cycle (--mode 1:3 run)"),
                Line2D([], [], color="0.3", lw=2, alpha=0.5, label="the same from the --mode 1:1 run"),
                Line2D([], [], color="0.3", lw=1, ls="--", label="on unstable cycles"),
                Line2D([], [], marker="x", color="0.3", mew=2, ls="none", label="cusp")]
    ax.legend(handles=handles, fontsize=8, loc="best")
    ax.grid(alpha=0.3, which="both")
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--curve-steps", type=int, default=120)
    parser.add_argument("--replot", action="store_true", help="Only redraw the PNG from the JSON.")
    parser.add_argument("--out", type=Path, default=OUT, help="Folder for the JSON and the figure "
                        "(default: docs/figures).")
    args = parser.parse_args(argv)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    if args.replot:
        results = json.loads((out / "border_curves.json").read_text())
    else:
        results = {mode: run(mode, args.curve_steps) for mode in ("1:3", "1:1")}
        (out / "border_curves.json").write_text(json.dumps(results))
    plot(results, out / "border_curves.png")


if __name__ == "__main__":
    main()
