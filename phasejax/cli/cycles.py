"""`phasejax cycle` and `phasejax continue`: one periodic orbit with its Floquet
multipliers, and its branch in one parameter."""

from __future__ import annotations

import json
import math
import sys

import click
import numpy as np

from ..models import ParameterError
from ._app import (MODEL_HELP, OPTION_OF_FIELD, CliError, OutputPath, app, figure_file, guard_search, model_and_params,
                   params_text)
from ._progress import Bar, quiet_option

OPTION_OF_FIELD.update({"mode": "--mode", "param": "--param", "range": "--range", "n_segments": "--segments",
                        "directions": "--direction", "second": "--curves", "bounds2": "--range2"})

#: --range when none is given: the paper's cuts.
DEFAULT_RANGES = {"eps": (0.005, 1.5), "a": (1.0, 3.0)}


def _common(f):
    options = [
        click.option("--model", required=True, help=MODEL_HELP),
        click.option("--a", type=float, default=None, help="Neuron gain a (default 1.9)."),
        click.option("--eps", type=float, default=None, help="Adaption rate ε (default 0.25)."),
        click.option("--mode", default=None,
                     help="p:q label of the catalogue's attractor to start from, e.g. 1:1 (or give --y0)."),
        click.option("--y0", default=None, metavar="STATE",
                     help="Start from the orbit the trajectory from this state settles on, instead of a catalogue "
                          "entry (comma-separated, in the model's order)."),
        click.option("--direction", "sense", type=click.Choice(["1", "-1"]), default="1", show_default=True,
                     help="Rolling direction of the catalogue entry (mirror twins)."),
        click.option("--n-ic", type=int, default=256, show_default=True,
                     help="Initial conditions of the catalogue run that finds the mode."),
        click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
                     help="Seed of that catalogue run."),
        click.option("--segments", type=int, default=1, show_default=True, help="Shooting segments (1: single)."),
        click.option("--set", "set_", multiple=True, metavar="NAME=VALUE", help="Any other parameter (repeatable)."),
        click.option("--json", "json_output", is_flag=True, help="Print one JSON object on stdout."),
        click.option("--yes", is_flag=True,
                     help="Run even a catalogue estimated beyond 30 min or half the machine's memory."),
    ]
    for option in reversed(options):
        f = option(f)
    return f


def _seed(model, a, eps, mode, y0, sense, n_ic, seed, segments, set_, yes, *, max_newton=20):
    from ..cycles import ShootingOptions, seed_orbit
    from ..attractors.orbits import orbit_from_state
    from ._states import parse_state

    from ..attractors import MappingOptions

    if n_ic < 1:
        raise CliError(f"--n-ic = {n_ic} is not allowed: it must be an integer >= 1")
    if mode is None and y0 is None:
        raise CliError("--mode = None is not allowed: give --mode P:Q (a catalogue entry) or --y0 STATE")
    m, params = model_and_params(model, a, eps, set_)
    if y0 is None:  # the catalogue that finds the mode runs
        guard_search("--n-ic", n_ic, model, m, MappingOptions(), yes)
    options = ShootingOptions(n_segments=segments, max_newton=max_newton)
    if y0 is not None:
        orbit = orbit_from_state(m, params, parse_state("--y0", y0, m), options=options)
        if mode is not None and orbit.label != mode:
            raise CliError(f"--mode = {mode!r} is not allowed: the orbit from --y0 is {orbit.label}")
    else:
        orbit = seed_orbit(m, params, mode, direction=int(sense), n_ic=n_ic, seed=seed, options=options)
    return m, params, orbit, options


def _finite(v):
    return None if v is None or not math.isfinite(v) else v


@app.command()
@_common
def cycle(model, a, eps, mode, y0, sense, n_ic, seed, segments, set_, json_output, yes):
    """A periodic orbit by shooting from the catalogue's mode, with its Floquet multipliers."""
    from ..cycles import floquet

    m, params, orbit, options = _seed(model, a, eps, mode, y0, sense, n_ic, seed, segments, set_, yes)
    fl = floquet(m, params, orbit, options)
    out = {"model": model, "params": params.as_dict(), "label": orbit.label, "winding": orbit.winding,
           "period": orbit.period, "mean_velocity": orbit.mean_velocity(m), "state": orbit.state.tolist(),
           "multipliers": fl.as_pairs(), "trivial_multiplier_error": fl.trivial_error, "stable": fl.stable,
           "max_multiplier": fl.max_multiplier, "converged": orbit.converged, "residual": orbit.residual,
           "state_names": list(m.state_names),
           "units": {"mean_velocity": m.velocity_quantity.units, "period": "s", "state": list(m.state_units)}}
    if not orbit.converged:
        print(f"shooting did not converge (residual {orbit.residual:.2e})", file=sys.stderr)
    if json_output:
        print(json.dumps(out))
    else:
        v = out["mean_velocity"]
        print(f"{model} {orbit.label} at {params_text(params)}: period {orbit.period:.6f} s"
              + ("" if v is None else ", " + m.velocity_quantity.mean_text(f"{v:.6f}")))
        print("state " + ", ".join(f"{n} = {x:.6f}" for n, x in zip(m.state_names, orbit.state)))
        print("multipliers " + ", ".join(f"{z:.6g}" for z in fl.multipliers))
        print(f"trivial multiplier error {fl.trivial_error:.2e}; max nontrivial |mu| = {fl.max_multiplier:.6f}: "
              + ("stable" if fl.stable else "unstable"))
    if not orbit.converged:
        sys.exit(1)


@app.command("continue")
@_common
@click.option("--param", default="eps", show_default=True, help="Parameter field to continue in.")
@click.option("--range", "range_", type=float, nargs=2, default=None, metavar="LO HI",
              help="Parameter bounds (default: eps 0.005 1.5; a 1.0 3.0).")
@click.option("--both/--up-only", "both", default=True, show_default=True,
              help="Continue in both directions from the start, or only towards larger values.")
@click.option("--max-steps", type=int, default=300, show_default=True, help="Points per direction at most.")
@click.option("--ds-max", type=float, default=0.1, show_default=True, help="Largest arclength step.")
@click.option("--plot", type=OutputPath(dir_okay=False), default=None,
              help="Draw <v_b> along the branch into this PNG file (with --curves: the curves in the (eps, a) plane).")
@click.option("--curves", "second", default=None, metavar="PARAM",
              help="Continue every fold, period doubling, torus point, period-blowup end and reversal (where v_b "
                   "starts to change sign) in this second parameter.")
@click.option("--range2", type=float, nargs=2, default=None, metavar="LO HI",
              help="Bounds of the second parameter (default: eps 0.005 1.5; a 1.0 3.0).")
@click.option("--curve-steps", type=int, default=100, show_default=True,
              help="Points per direction of each two-parameter curve at most.")
@quiet_option
def continue_(model, a, eps, mode, y0, sense, n_ic, seed, segments, set_, json_output, yes, param, range_, both,
              max_steps, ds_max, plot, second, range2, curve_steps, quiet):
    """Continue the catalogue's mode in one parameter, locating folds, period doublings and torus points."""
    from ..cycles import ContinuationOptions, continue_orbit
    from ..cycles.continuation import CONTINUATION_SHOOTING

    m = model_and_params(model, a, eps, set_)[0]
    fields = m.default_params().field_names()
    if param not in fields:
        raise CliError(f"--param = {param!r} is not allowed: it must be one of {', '.join(fields)}")
    params = model_and_params(model, a, eps, set_)[1]
    lo, hi = _parameter_range(params, param, range_, "--range", "--param")
    for name, v, ok in (("--max-steps", max_steps, max_steps >= 1), ("--ds-max", ds_max, ds_max > 0),
                        ("--segments", segments, segments >= 1)):
        if not ok:
            raise CliError(f"{name} = {v!r} is not allowed: it must be > 0")
    if plot is not None:
        figure_file("--plot", plot)
    if range2 is not None and second is None:
        raise CliError(f"--range2 = {range2[0]!r} {range2[1]!r} is not allowed: it needs --curves PARAM")
    if second is not None:
        range2 = _second_range(params, param, second, range2, curve_steps)
    m, params, orbit, options = _seed(model, a, eps, mode, y0, sense, n_ic, seed, segments, set_, yes,
                                      max_newton=CONTINUATION_SHOOTING.max_newton)
    if not orbit.converged:
        given = f"--mode = {mode!r}" if y0 is None else f"--y0 = {y0!r}"
        raise CliError(f"{given} is not allowed: shooting from it did not converge")
    copts = ContinuationOptions(max_steps=max_steps, ds_max=ds_max, shooting=options)
    print(f"continuing {orbit.label} in {param} over [{lo:g}, {hi:g}] ...", file=sys.stderr)
    found: list[str] = []
    with Bar(f"{orbit.label} in {param}: points", max_steps * (2 if both else 1), quiet=quiet) as bar:
        def progress(point, specials):
            found.extend(f"{sp.type} {sp.value:.4g}" for sp in specials)
            for sp in specials:
                bar.log(f"{sp.type} at {param} = {sp.value:.8f}")
            bar.update(None, f"{param} {point.value:.5g}, T {point.period:.4g} s; special: "
                       + (", ".join(found) if found else "none yet"))
            bar.advance()

        branch = continue_orbit(m, params, orbit, param, (lo, hi), directions="both" if both else "up",
                                options=copts, label=orbit.label, progress=progress if bar.enabled else None)
        bar.update(len(branch.points), total=len(branch.points))
    out = {"model": model, "params": params.as_dict(), **branch.as_dict()}
    out["branch"]["mean_velocity"] = [_finite(v) for v in out["branch"]["mean_velocity"]]
    out["branch"]["amplitude"] = [_finite(v) for v in out["branch"]["amplitude"]]
    curves = None
    if second is not None:
        curves = _curves(m, params, branch, second, range2, (lo, hi), curve_steps, options)
        out["curves"] = [c.as_dict() for c in curves]
    if plot is not None and curves is not None:
        from ..plotting.curves import plot_curves

        plot_curves(curves, plot, title=f"{model}: special points of the {orbit.label} branch (from "
                    f"{params_text(params)}) continued in ({param}, {second})", model=m)
    elif plot is not None:
        from ..plotting.branches import plot_branch

        plot_branch(branch, plot, title=f"{model}: {orbit.label} branch from {params_text(params)}\n"
                    f"stop: {branch.stop_reason}", model=m)
    if json_output:
        print(json.dumps(out))
        return
    print(f"{model} {orbit.label} continued in {param}: {len(branch.points)} points; stop: {branch.stop_reason}")
    print(f"{param} from {min(p.value for p in branch.points):.6g} to {max(p.value for p in branch.points):.6g}")
    for sp in branch.special_points:
        v = "-" if sp.mean_velocity is None else f"{sp.mean_velocity:.6f}"
        print(f"{sp.type:<16} {param} = {sp.value:.8f} (± {sp.tolerance:.1e})  "
              f"{m.velocity_quantity.mean_text(v)}  period = {sp.period:.6f} s")
    for c in curves or []:
        print(f"{c.type:<16} curve from {param} = {c.origin.value:.6f}: {len(c.period)} points, "
              f"{param} {np.nanmin(c.values[param]):.6g} .. {np.nanmax(c.values[param]):.6g}, "
              f"{second} {np.nanmin(c.values[second]):.6g} .. {np.nanmax(c.values[second]):.6g}; "
              f"stop: {c.stop_reason}")


def _parameter_range(params, name: str, given, option: str, named_by: str) -> tuple[float, float]:
    """`given` (or the default range of `name`) checked: LO < HI around the current value, both allowed."""
    if given is None:
        if name not in DEFAULT_RANGES:
            raise CliError(f"{option} = None is not allowed: it must be given (LO HI) for {named_by} {name}")
        given = DEFAULT_RANGES[name]
    lo, hi = given
    value = float(getattr(params, name))
    if not (lo < hi and lo <= value <= hi):
        raise CliError(f"{option} = {lo!r} {hi!r} is not allowed: it must be LO < HI containing {name} = {value}")
    for bound in (lo, hi):
        try:
            params.replace(**{name: bound}).validate()
        except ParameterError as err:
            raise CliError(f"{option} = {lo!r} {hi!r} is not allowed: {name} must be {err.allowed}") from None
    return lo, hi


def _second_range(params, param, second, range2, curve_steps):
    fields = params.field_names()
    if second not in fields or second == param:
        allowed = ", ".join(f for f in fields if f != param)
        raise CliError(f"--curves = {second!r} is not allowed: it must be one of {allowed} (not --param)")
    range2 = _parameter_range(params, second, range2, "--range2", "--curves")
    if curve_steps < 1:
        raise CliError(f"--curve-steps = {curve_steps!r} is not allowed: it must be > 0")
    return range2


def _curves(m, params, branch, second, range2, range1, curve_steps, shooting):
    import dataclasses
    import time

    from ..cycles import CurveOptions, special_point_curves
    from ..cycles.curves import CURVE_SHOOTING

    opts = CurveOptions(max_steps=curve_steps,
                        shooting=dataclasses.replace(CURVE_SHOOTING, n_segments=shooting.n_segments))
    started = [time.perf_counter()]

    def progress(c):
        now = time.perf_counter()
        where = "" if c.same_as is None else f" (the same curve as #{c.same_as})"
        print(f"{c.type} from {branch.param} = {c.origin.value:.6f}{where}: {len(c.period)} points, "
              f"stop: {c.stop_reason} [{now - started[0]:.1f} s]", file=sys.stderr, flush=True)
        started[0] = now

    print(f"continuing {len(branch.special_points)} special points in ({branch.param}, {second}) ...",
          file=sys.stderr, flush=True)
    return special_point_curves(m, params, branch, second, range2, range1, options=opts, progress=progress)
