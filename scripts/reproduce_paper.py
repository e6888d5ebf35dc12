"""Regenerate every figure of the paper that phasejax covers (docs/paper.md).

    python scripts/reproduce_paper.py --list              # the figures, what makes them, their cost
    python scripts/reproduce_paper.py                     # all of them into docs/figures/
    python scripts/reproduce_paper.py --only fig7 [--only fig4 ...] [--out DIR] [--quick]

Each entry runs the project's own script or command that makes that figure
(scripts/mode_figures.py, branch_figures.py, hopf_figures.py,
border_curves.py, border_disagreements.py, `phasejax switch`, `phasejax
run` of the shipped jobs) in a child process, so that each
figure costs what its own command costs and nothing here re-implements
them. The files keep the names they have in docs/figures/, so that a
folder written with --out can be compared with the committed figures file
by file.

--quick makes the entries that have a size smaller (fewer starts, shorter
sweeps, coarser grids, shorter curves) to check that the chain runs; its
figures are not the paper's. Without --out it writes into
results/reproduce_paper_quick/figures/, never over docs/figures/.

Datasets of the jobs (zarr stores) go to --work (default
results/reproduce_paper[_quick]/); a job already complete there is reused.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"


@dataclass(frozen=True)
class Context:
    out: Path    # where the figures go
    work: Path   # datasets and other intermediate files
    quick: bool


@dataclass(frozen=True)
class Entry:
    key: str
    paper: str       # the paper's figure it reproduces, or "beyond the paper"
    what: str
    outputs: tuple[str, ...]
    #: wall seconds on this project's 2-core machine with little else running. full: the
    #: timings of the doc named in `source`, with a margin. quick: measured with this script
    #: beside other jobs (load average 5-8) and divided by 3, about the ratio of wall to CPU
    #: time then (docs/paper.md); fig8's and two_rod's quick runs were measured on a nearly
    #: idle machine; borders' quick run was not measured, its figure is a guess; entries
    #: without a quick size cost the same both ways
    full_s: int
    quick_s: int
    source: str      # the doc that describes the figure and its numbers
    make: Callable[[Context], None]


def _python(*args: str) -> list[str]:
    return [sys.executable, *args]


def _cli(*args: str) -> list[str]:
    return _python("-m", "phasejax.cli", *args)


def _run(cmd: list[str], stdout: Path | None = None) -> None:
    """Run one command from the repository's root; its stderr (progress, timings) passes through."""
    env = dict(os.environ)
    # the child must use the package of this checkout (a worktree, an unpacked copy), not
    # whichever phasejax the interpreter has installed
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    env.setdefault("MPLBACKEND", "Agg")
    print("$ " + " ".join(str(c) for c in cmd) + (f" > {stdout}" if stdout else ""), file=sys.stderr, flush=True)
    if stdout is None:
        subprocess.run(cmd, cwd=ROOT, env=env, check=True)
    else:
        with open(stdout, "w") as handle:
            subprocess.run(cmd, cwd=ROOT, env=env, check=True, stdout=handle)


def _smaller_job(job_file: Path, ctx: Context, changes: dict) -> Path:
    """The shipped job with `changes` merged in (a section's keys replaced), renamed with
    a _quick suffix so that its store never meets the full job's; written under work/."""
    job = yaml.safe_load(job_file.read_text())
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(job.get(key), dict):
            job[key] = {**job[key], **value}
        else:
            job[key] = value
    job["name"] = f"{job['name']}_quick"
    path = ctx.work / f"{job['name']}.yaml"
    path.write_text(yaml.safe_dump(job, sort_keys=False))
    return path


def _job(ctx: Context, job_file: str, quick_changes: dict, figures: dict[str, str]) -> Path:
    """Run a shipped job (or its smaller version) into work/ with its figures, and copy each
    figure `figures` names (the suffix after the job's name: "" for the main one) to the
    name docs/figures/ gives it; returns the dataset's path."""
    path = ROOT / job_file
    if ctx.quick:
        path = _smaller_job(path, ctx, quick_changes)
    name = yaml.safe_load(path.read_text())["name"]
    # --yes: fig2 is estimated at up to 19 min (measured ~11), beyond `run`'s 30 min guard only
    # on slow machines; this script is the explicit request to run it
    _run(_cli("run", str(path), "--out", str(ctx.work), "--yes", "--quiet"))
    for suffix, target in figures.items():
        shutil.copyfile(ctx.work / f"{name}{suffix}.png", ctx.out / target)
    return ctx.work / f"{name}.zarr"


def make_fig2(ctx: Context) -> None:
    dataset = _job(ctx, "configs/fig2_phase_diagram.yaml", {
        "grid": {"a": {"linspace": [1.0, 2.6, 10]}, "eps": {"logspace": [0.01, 1.5, 10]}},
        "initial_conditions": {"count": 16, "seed_from_neighbours": 4},
        "mapping": {"max_time": 400},
        "borders": {"max_branches": 1, "curve_steps": 10}},
        {"": "phase_diagram_fig2.png", "_basin_fractions": "phase_diagram_fig2_basin_fractions.png"})
    _run(_python("scripts/border_disagreements.py", str(dataset), str(ctx.out / "fig2_border_disagreements.json")))


def make_two_rod(ctx: Context) -> None:
    _job(ctx, "configs/two_rod_phase_diagram.yaml", {
        "grid": {"a": {"linspace": [1.0, 2.6, 8]}, "eps": {"logspace": [0.02, 1.6, 8]}},
        "initial_conditions": {"count": 16, "seed_from_neighbours": 4}},
        {"": "phase_diagram_two_rod.png", "_basin_fractions": "phase_diagram_two_rod_basin_fractions.png"})


def make_hopf(ctx: Context) -> None:
    _run(_python("scripts/hopf_figures.py", "--out", str(ctx.out)))


def make_branches(ctx: Context) -> None:
    _run(_python("scripts/branch_figures.py", "--n-ic", "32" if ctx.quick else "128", "--out", str(ctx.out)))


def make_fig8(ctx: Context) -> None:
    _run(_python("scripts/branch_figures.py", "--cut", "eps_barrel2", "--n-ic", "32" if ctx.quick else "128",
                 "--out", str(ctx.out)))


def make_borders(ctx: Context) -> None:
    _run(_python("scripts/border_curves.py", "--curve-steps", "8" if ctx.quick else "120", "--out", str(ctx.out)))


def _modes(only: str) -> Callable[[Context], None]:
    # the mode figures have no size to shrink: the catalogue's 256 starts are what find the
    # small-basin modes (the two-rod 1:1 holds 7 % of them), so --quick runs them as they are
    def make(ctx: Context) -> None:
        _run(_python("scripts/mode_figures.py", "--only", only, "--out", str(ctx.out)))
    return make


SWITCH = ("switch", "--model", "barrel1", "--a", "1.9", "--eps-before", "0.017", "--eps-after", "0.02")


def make_fig7(ctx: Context) -> None:
    # quick: a shorter settling (still on the back-and-forth cycle: it starts on it) and a
    # sweep of 15 switch times instead of 141; the paper's protocol is the full one
    settle = ("--settle", "60") if ctx.quick else ()
    _run(_cli(*SWITCH, "--t-switch", "45", "53", *settle, "--plot", str(ctx.out / "switching_t45_t53.png")))
    sweep = ("35", "70", "15" if ctx.quick else "141")
    _run(_cli(*SWITCH, "--sweep", *sweep, *settle, "--json", "--plot", str(ctx.out / "switching_phase_map.png")),
         stdout=ctx.out / "switching_sweep.json")


def make_basins(ctx: Context) -> None:
    # quick: 12 x 8 pixels, not certified: Newton's compilation was 10 of the 24 s of CPU this
    # map took, and the same five classes come out without it (the quick fig2 certifies)
    _job(ctx, "configs/basins_1p9_0p25.yaml", {
        "initial_conditions": {"x": {"coordinate": "dphi", "linspace": [-5.0, 5.0, 12]},
                               "y": {"coordinate": "x", "linspace": [-0.5, 0.5, 8]}},
        "certify": False},
        {"": "basins_1p9_0p25.png"})


ENTRIES = [
    Entry("fig2", "Fig. 2", "one-rod phase diagram in (a, ε): n_r, Hopf line, border curves; the cells where the "
          "borders disagree", ("phase_diagram_fig2.png", "phase_diagram_fig2_basin_fractions.png",
                               "fig2_border_disagreements.json"), 780, 170, "docs/jobs.md", make_fig2),
    Entry("two_rod", "beyond the paper", "two-rod phase diagram in (a, ε): n_r and the basin fractions",
          ("phase_diagram_two_rod.png", "phase_diagram_two_rod_basin_fractions.png"), 180, 75, "docs/jobs.md",
          make_two_rod),
    Entry("hopf", "Fig. 2 (its red line)", "Hopf curve of the off mode, model A and one-rod barrel",
          ("hopf_curve.png", "hopf_curve_box.png", "hopf_omega_l1.png"), 40, 40, "docs/bifurcations.md", make_hopf),
    Entry("branches", "the ⟨v_b⟩ figure (one rod)", "⟨v_b⟩ of the rolling branches against ε (a = 1.9) and a "
          "(ε = 0.25), stable and unstable, special points, Hopf point",
          ("branches_eps.png", "branches_eps.json", "branches_a.png", "branches_a.json"), 240, 220,
          "docs/cycles.md", make_branches),
    Entry("fig8", "Fig. 8", "two rods at a = 1.9: ⟨v_b⟩ against ε of the rolling branches (1:1, 1:3, 1:2), "
          "stable and unstable, folds and torus points", ("branches_eps_barrel2.png", "branches_eps_barrel2.json"),
          300, 130, "docs/modes.md", make_fig8),
    Entry("borders", "beyond the paper", "the special points of the 1:1/1:3 branch continued in (ε, a)",
          ("border_curves.png", "border_curves.json"), 1110, 300, "docs/cycles.md", make_borders),
    Entry("fig4", "Fig. 4", "one rod at (1.9, 0.25): x(t), v_b(t), (x, v_b) of the 1:1, 1:3 and 0:1 modes",
          ("modes_fig4_a1.9_eps0.25.png", "modes.json"), 40, 40, "docs/modes.md", _modes("fig4")),
    Entry("basins", "beyond the paper", "basins of the modes of Fig. 4 over (φ'(0), x(0))",
          ("basins_1p9_0p25.png",), 40, 20, "docs/jobs.md", make_basins),
    Entry("fig6", "Fig. 6", "one rod at a = 1.9, ε = 0.019 / 0.017 / 0.015: the 1:1 and back-and-forth modes",
          ("modes_fig6_a1.9_eps0.019-0.015.png", "modes.json"), 60, 60, "docs/modes.md", _modes("fig6")),
    Entry("fig7", "Fig. 7", "direction switching: ε 0.017 → 0.02 at t = 45 and 53 s, and the map over the "
          "switch time", ("switching_t45_t53.png", "switching_phase_map.png", "switching_sweep.json"), 60, 60,
          "docs/switching.md", make_fig7),
    Entry("fig9", "Fig. 9", "two rods at a = 1.9: x_1, x_2, v_b and the (x_1, x_2) plane of the 1:1 and 1:3 "
          "(ε = 1.0) and the 1:3 (ε = 0.5)", ("modes_fig9_barrel2_a1.9.png", "modes.json"), 120, 120,
          "docs/modes.md", _modes("fig9")),
    Entry("animation", "beyond the paper", "GIF of the one-rod barrel rolling in its 1:1 mode at (1.9, 0.25)",
          ("mode_1to1_a1.9_eps0.25.gif", "modes.json"), 40, 40, "docs/modes.md", _modes("gif")),
]

#: the paper's figures phasejax does not draw yet, and why
NOT_COVERED = {
    "fig8 and fig9 (their 1:5)": "the reduced model has no stable 1:5 at a = 1.9 that kicks, 1024 random starts "
                                 "or Newton found (docs/paper.md, claim 15)",
}


def _duration(seconds: float) -> str:
    minutes, secs = divmod(int(round(seconds)), 60)
    return f"{minutes} min {secs:02d} s" if minutes else f"{secs} s"


def list_entries() -> str:
    lines = [f"{'figure':<10} {'paper':<28} {'full':>12} {'--quick':>12}  writes"]
    for e in ENTRIES:
        lines.append(f"{e.key:<10} {e.paper:<28} {'~' + _duration(e.full_s):>12} {'~' + _duration(e.quick_s):>12}  "
                     + ", ".join(e.outputs))
        lines.append(f"{'':<10} {e.what} ({e.source})")
    total = sum(e.full_s for e in ENTRIES)
    quick = sum(e.quick_s for e in ENTRIES)
    lines.append(f"all: ~{_duration(total)} (--quick ~{_duration(quick)}), estimated for 2 cores with little else "
                 "running; on a shared machine several times more")
    lines.append("not covered yet:")
    lines += [f"  {key}: {why}" for key, why in NOT_COVERED.items()]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter,
                                     epilog=__doc__.split("\n\n", 1)[1])
    parser.add_argument("--list", action="store_true", help="List the figures with their estimated cost; run nothing.")
    parser.add_argument("--only", action="append", metavar="FIG", choices=[e.key for e in ENTRIES],
                        help="Make only this figure (repeatable): " + ", ".join(e.key for e in ENTRIES) + ".")
    parser.add_argument("--out", type=Path, default=None,
                        help="Folder for the figures (default: docs/figures; with --quick "
                             "results/reproduce_paper_quick/figures).")
    parser.add_argument("--work", type=Path, default=None,
                        help="Folder for datasets (default: results/reproduce_paper[_quick]).")
    parser.add_argument("--quick", action="store_true", help="Small sizes: checks the chain, not the paper's figures.")
    args = parser.parse_args(argv)
    if args.list:
        print(list_entries())
        return 0
    base = ROOT / "results" / ("reproduce_paper_quick" if args.quick else "reproduce_paper")
    out = (args.out or (base / "figures" if args.quick else FIGURES)).resolve()
    work = (args.work or base).resolve()
    out.mkdir(parents=True, exist_ok=True)
    work.mkdir(parents=True, exist_ok=True)
    ctx = Context(out=out, work=work, quick=args.quick)
    chosen = [e for e in ENTRIES if args.only is None or e.key in args.only]
    timings = []
    for entry in chosen:
        started = time.perf_counter()
        entry.make(ctx)
        missing = [name for name in entry.outputs if not (out / name).is_file()]
        if missing:
            raise SystemExit(f"reproduce_paper: {entry.key} did not write {', '.join(missing)} in {out}")
        timings.append((entry.key, time.perf_counter() - started))
        print(f"{entry.key}: {_duration(timings[-1][1])}, wrote " + ", ".join(entry.outputs), file=sys.stderr,
              flush=True)
    print("; ".join(f"{key} {_duration(s)}" for key, s in timings) + f"; into {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
