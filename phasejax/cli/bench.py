"""`phasejax bench`: workload W1 by phasejax and the alternatives, side by side."""

from __future__ import annotations

import json
import sys

import click

from ._app import CliError, app


@app.command()
@click.option("--quick", is_flag=True, help="512 trajectories to t = 60 s instead of 4096 to t = 600 s.")
@click.option("--json", "json_output", is_flag=True, help="Print one JSON object on stdout.")
def bench(quick, json_output):
    """Workload W1 by phasejax, vmapped diffrax, numba RK4 (two formulations) and scipy DOP853."""
    from ..bench import run_benchmark

    try:
        out = run_benchmark(quick=quick, log=lambda msg: print(msg, file=sys.stderr))
    except ImportError as err:
        raise CliError(f'bench needs the benchmark extras: pip install ".[bench]" ({err})') from None
    if json_output:
        print(json.dumps(out))
        return
    w = out["workload"]
    print(f"W1: {w['n_trajectories']} barrel1 trajectories to t = {w['t1']:g} s, {w['dtype']}, "
          f"{w['machine']['cores']} cores ({w['machine']['cpu']}), {w['host_devices']} XLA host devices")
    print(f"{'method':<28} {'wall s':>9} {'compile s':>9} {'Mtraj-steps/s':>13} {'steps':>12} {'x phasejax':>10} "
          f"{'peak MB':>8}")
    for name, r in out["results"].items():
        ratio = out["ratios"].get(name, 1.0)
        print(f"{name:<28} {r['wall_s']:>9.2f} {r['compile_s']:>9.2f} {r['traj_steps_per_s'] / 1e6:>13.2f} "
              f"{r['steps']:>12d} {ratio:>10.2f} {r['peak_rss_mb'] or float('nan'):>8.0f}")
    print(f"max final-state difference vs scipy on its subset: {out['max_final_state_diff']:.2e} "
          f"(tolerance {out['tolerance']:g}); fraction within tolerance of phasejax: "
          + ", ".join(f"{k} {v:.3f}" for k, v in out["fraction_within_tolerance_of_phasejax"].items()))
