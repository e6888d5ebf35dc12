"""`phasejax bench`: workload W1 by phasejax and the alternatives, side by side."""

from __future__ import annotations

import json

import click

from ._app import CliError, app
from ._progress import Bar, quiet_option


@app.command()
@click.option("--quick", is_flag=True, help="512 trajectories to t = 60 s instead of 4096 to t = 600 s.")
@click.option("--json", "json_output", is_flag=True, help="Print one JSON object on stdout.")
@quiet_option
def bench(quick, json_output, quiet):
    """Workload W1 by phasejax, vmapped diffrax, numba RK4 (two formulations) and scipy DOP853."""
    from ..bench import run_benchmark

    with Bar("methods", 5, quiet=quiet) as bar:
        def progress(k, n, name):
            bar.update(k, "done" if name is None else f"now: {name}", total=n)

        try:
            out = run_benchmark(quick=quick, log=bar.log, progress=progress if bar.enabled else None)
        except ImportError as err:
            raise CliError(f'bench needs the benchmark extras: pip install ".[bench]" ({err})') from None
    if json_output:
        print(json.dumps(out))
        return
    w = out["workload"]
    print(f"W1: {w['n_trajectories']} barrel1 trajectories to t = {w['t1']:g} s, {w['dtype']}, "
          f"{w['machine']['cores']} cores ({w['machine']['cpu']}), {w['host_devices']} XLA host devices")
    print(f"{'method':<28} {'wall s':>10} {'compile s':>9} {'Mtraj-steps/s':>13} {'steps':>13} {'x phasejax':>10} "
          f"{'peak MB':>8} {'measured':>8}")
    for name, r in out["results"].items():
        ratio = out["ratios"].get(name, 1.0)
        mark = "*" if r.get("scaled") else " "
        print(f"{name:<28} {r['wall_s']:>9.2f}{mark} {r['compile_s']:>9.2f} {r['traj_steps_per_s'] / 1e6:>13.2f} "
              f"{r['steps']:>12d}{mark} {ratio:>10.2f} {r['peak_rss_mb'] or float('nan'):>8.0f} "
              f"{r['trajectories_measured']:>8d}")
    for name, r in out["results"].items():
        if r.get("scaled"):
            print(f"* {name}: measured on {r['trajectories_measured']} of {w['n_trajectories']} trajectories; "
                  f"its wall time and steps are scaled to {w['n_trajectories']}")
    print(f"max final-state difference vs scipy on its subset: {out['max_final_state_diff']:.2e} "
          f"(tolerance {out['tolerance']:g}); fraction within tolerance of phasejax: "
          + ", ".join(f"{k} {v:.3f}" for k, v in out["fraction_within_tolerance_of_phasejax"].items()))
