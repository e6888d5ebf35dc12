"""`phasejax bench`: workload W1 by phasejax and the alternatives, side by side."""

from __future__ import annotations

import json
import sys

import click

from ._app import CliError, app
from ._progress import Bar, quiet_option


@app.command()
@click.option("--quick", is_flag=True, help="512 trajectories to t = 60 s instead of 4096 to t = 600 s.")
@click.option("--json", "json_output", is_flag=True, help="Print one JSON object on stdout.")
@click.option("--phase-diagram", "phase_diagram", type=click.Path(exists=True, dir_okay=False), default=None,
              help="Instead: this phase-diagram job's wall time over W1's numba_rk4 wall time, one run "
                   "(e.g. configs/fig2_phase_diagram.yaml).")
@click.option("--rows", type=click.IntRange(min=1), default=None,
              help="With --phase-diagram: only this many rows of its grid, evenly spaced, after a warm-up "
                   "row, extrapolated to the whole grid (no Hopf line, no borders).")
@click.option("--pendulum", type=click.IntRange(min=16), default=None, metavar="N",
              help="Instead: pyBasin's pendulum from N initial conditions by `phasejax attractors` and by pyBasin, "
                   "each in its own process (wall time, peak memory, the rest's basin).")
@click.option("--peer-python", type=click.Path(exists=True, dir_okay=False), default=None,
              help="With --pendulum: the Python that has pyBasin (default $PHASEJAX_PYBASIN_PYTHON; without one "
                   "pyBasin is skipped).")
@quiet_option
def bench(quick, json_output, phase_diagram, rows, pendulum, peer_python, quiet):
    """Workload W1 by phasejax, vmapped diffrax, numba RK4 (two formulations) and scipy DOP853;
    or, with --phase-diagram, a job's wall time as a multiple of numba RK4's on W1; or, with
    --pendulum, pyBasin's pendulum by phasejax and by pyBasin."""
    from ..bench import run_benchmark

    if pendulum is not None:
        _pendulum(pendulum, peer_python, json_output, quiet)
        return
    if peer_python is not None:
        raise CliError("--peer-python goes with --pendulum")
    if phase_diagram is not None:
        _phase_diagram_ratio(phase_diagram, rows, quick, json_output, quiet)
        return
    if rows is not None:
        raise CliError("--rows goes with --phase-diagram")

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


def _phase_diagram_ratio(path, rows, quick, json_output, quiet):
    from ..bench import run_phase_diagram_benchmark

    if quick:
        raise CliError("--quick is W1's; with --phase-diagram the ratio is over the whole W1 (use --rows to "
                       "shorten the job)")
    log = (lambda _: None) if quiet or json_output else print
    try:
        out = run_phase_diagram_benchmark(path, rows=rows, log=log)
    except ImportError as err:
        raise CliError(f'bench needs the benchmark extras: pip install ".[bench]" ({err})') from None
    except ValueError as err:
        raise CliError(str(err)) from None
    if json_output:
        print(json.dumps(out))
        return
    estimate = out["phase_diagram_wall_extrapolated_s"]
    what = "the whole job" if out["whole_job"] else \
        f"{out['rows_measured']} of {out['rows']} rows, extrapolated to {estimate:.1f} s"
    before, after = out["numba_rk4"]["runs_s"]
    print(f"{out['job']}: {out['phase_diagram_wall_s']:.2f} s ({what}, {out['trajectories_measured']} trajectories); "
          f"numba_rk4 on W1: {out['numba_rk4']['wall_s']:.2f} s (mean of {before:.2f} s before and {after:.2f} s "
          f"after); ratio {out['ratio']:.2f}")


def _pendulum(n, peer_python, json_output, quiet):
    from ..bench import run_pendulum_benchmark

    log = (lambda _: None) if quiet or json_output else (lambda line: print(line, file=sys.stderr))
    try:
        out = run_pendulum_benchmark(n, peer_python=peer_python, log=log)
    except (ValueError, RuntimeError) as err:
        raise CliError(str(err)) from None
    if json_output:
        print(json.dumps(out))
        return
    mine, peer = out["phasejax"], out["pybasin"]
    print(f"pendulum, {n} initial conditions: phasejax {mine['wall_s']:.1f} s ({mine['process_wall_s']:.1f} s the "
          f"process), peak {mine['peak_rss_mb']:.0f} MB, rest basin {mine['rest_basin']:.4f} ± "
          f"{mine['rest_basin_se']:.4f}, rotation period {mine['rotation_period']:.6f} s "
          f"({mine['rotation_certified']}, max|mu| {mine['rotation_max_multiplier']:.5f})")
    if "skipped" in peer:
        print(f"pyBasin skipped: {peer['skipped']}")
        return
    print(f"pyBasin {peer['version']}: {peer['wall_s']:.1f} s ({peer['process_wall_s']:.1f} s the process), peak "
          f"{peer['peak_rss_mb']:.0f} MB, rest basin {peer['basin_stability']['FP']:.4f}; pyBasin / phasejax "
          f"{out['ratio']:.2f} x ({out['process_ratio']:.2f} x the processes), rest basins "
          f"{out['rest_basin_sigma']:.1f} sigma apart")
