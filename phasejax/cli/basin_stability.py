"""`phasejax continue-attractors`: basin stability along one parameter, the
catalogue's attractors followed from value to value as tracks."""

from __future__ import annotations

import json
import math
import sys

import click

from ._app import MODEL_HELP, OPTION_OF_FIELD, CliError, OutputPath, app, figure_file, model_and_params
from ._progress import Bar, quiet_option

OPTION_OF_FIELD.update({"name": "--param", "values": "--from/--to", "feature_tol": "--feature-tol"})


def _marks(items: tuple[str, ...]) -> dict[str, float]:
    """--mark TEXT=VALUE items as {text: value}."""
    out = {}
    for item in items:
        text, sep, value = item.rpartition("=")
        try:
            number = float(value)
        except ValueError:
            number = math.nan
        if not sep or not text.strip() or not math.isfinite(number):
            raise CliError(f"--mark = {item!r} is not allowed: it must be TEXT=VALUE with a finite number, "
                           "e.g. '1:1 fold=0.975472'")
        out[text.strip()] = number
    return out


def _guard(model_name: str, model, n: int, options, yes: bool) -> None:
    """Refuse a sweep of n trajectories in all estimated beyond 30 min or half the memory, unless --yes."""
    from ..sweeps.cost import refusal, search_estimate

    why = refusal(search_estimate(model_name, model.dim, n, options.max_time, options.solver.dt))
    if why is not None and not yes:
        raise CliError(f"--n-ic x --steps = {n} is not allowed without --yes: the sweep's trajectories are estimated "
                       f"to take {why}: rerun with --yes to run them anyway, or make --n-ic or --steps smaller")


@app.command("continue-attractors")
@click.option("--model", required=True, help=MODEL_HELP)
@click.option("--a", type=float, default=None, help="Neuron gain a (default 1.9), unless it is --param.")
@click.option("--eps", type=float, default=None, help="Adaption rate ε (default 0.25), unless it is --param.")
@click.option("--param", required=True, help="The parameter swept, e.g. eps.")
@click.option("--from", "start", type=float, required=True, help="First value of --param.")
@click.option("--to", "stop", type=float, required=True, help="Last value of --param.")
@click.option("--steps", type=int, default=18, show_default=True,
              help="Values of --param, evenly spaced from --from to --to (both included).")
@click.option("--n-ic", type=int, default=128, show_default=True,
              help="Initial conditions sampled at each value (the same sample at every value).")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of the initial-condition sampler.")
@click.option("--max-time", type=float, default=1600.0, show_default=True,
              help="Integration budget per trajectory (s).")
@click.option("--feature-tol", type=float, default=None,
              help="Largest relative change of <v_b>, period and amplitude between neighbouring values that still "
                   "continues a track (default 0.25).")
@click.option("--set", "set_", multiple=True, metavar="NAME=VALUE", help="Any other parameter (repeatable).")
@click.option("--plot", type=OutputPath(dir_okay=False), default=None,
              help="Draw each track's basin fraction against the parameter into this figure file.")
@click.option("--mark", "marks", multiple=True, metavar="TEXT=VALUE",
              help="A parameter value drawn as a vertical line on --plot, e.g. '1:1 fold=0.975472' (repeatable).")
@click.option("--folds", is_flag=True,
              help="Continue each periodic track's orbit over the range (phasejax continue) and mark the folds that "
                   "end a stable part of its branch on --plot.")
@click.option("--json", "json_output", is_flag=True, help="Print one JSON object on stdout.")
@click.option("--yes", is_flag=True, help="Run even a sweep estimated beyond 30 min or half the machine's memory.")
@quiet_option
def continue_attractors(model, a, eps, param, start, stop, steps, n_ic, seed, max_time, feature_tol, set_, plot,
                        marks, folds, json_output, yes, quiet):
    """Basin stability along one parameter: the certified catalogue at each value, seeded with the
    previous value's attractors, and each attractor followed as a track of basin fractions."""
    import numpy as np

    from ..attractors import MappingOptions
    from ..attractors.basin_stability import FEATURE_TOL, basin_stability, track_folds
    from ..models import ParameterError

    m = model_and_params(model, a, eps, set_)[0]
    fields = m.default_params().field_names()
    if param not in fields:
        raise CliError(f"--param = {param!r} is not allowed: it must be one of {', '.join(fields)}")
    given = {"a": a, "eps": eps}
    if given.get(param) is not None:
        raise CliError(f"--{param} = {given[param]!r} is not allowed: {param} is swept by --param (give --from "
                       "and --to instead)")
    if any(item.partition("=")[0].strip() == param for item in set_):
        raise CliError(f"--set {param} is not allowed: {param} is swept by --param (give --from and --to instead)")
    if steps < 2:
        raise CliError(f"--steps = {steps} is not allowed: it must be an integer >= 2")
    if n_ic < 1:
        raise CliError(f"--n-ic = {n_ic} is not allowed: it must be an integer >= 1")
    if not (math.isfinite(start) and math.isfinite(stop)) or start == stop:
        raise CliError(f"--from/--to = {start!r}, {stop!r} is not allowed: they must be two different finite numbers")
    mark_values = _marks(marks)
    if plot is not None:
        plot = figure_file("--plot", plot)
    m, params = model_and_params(model, a, eps, set_)
    values = [float(f"{v:.12g}") for v in np.linspace(start, stop, steps)]  # 0.2, not 0.20000000000000004
    for option, v in (("--from", start), ("--to", stop)):  # a value the model refuses, before any work
        try:
            params.replace(**{param: v}).validate()
        except ParameterError as err:
            raise CliError(f"{option} = {v!r} is not allowed: {param} must be {err.allowed}") from None
    options = MappingOptions(max_time=max_time)
    _guard(model, m, n_ic * steps, options, yes)
    with Bar(f"values of {param}", steps, quiet=quiet) as bar:
        result = basin_stability(m, params, param, values, n_ic=n_ic, seed=seed, options=options,
                                 feature_tol=FEATURE_TOL if feature_tol is None else feature_tol,
                                 progress=(lambda done, total: bar.update(done, "")) if bar.enabled else None)
    print(f"{result.stats['wall_s']:.1f} s for {steps} values of {n_ic} starts (of it the catalogues "
          f"{sum(result.stats['catalogue_wall_s']):.1f} s)", file=sys.stderr)
    found = []
    if folds:
        found = track_folds(m, params, result)
        print(f"folds of the continued branches: {', '.join(f'{f.value:.6f}' for f in found) or 'none'}",
              file=sys.stderr)
        for f in found:
            mark_values.setdefault(f"fold {f.value:.4f}", f.value)
    out = result.as_dict()
    out["model"] = model
    out["marks"] = mark_values
    if folds:
        out["folds"] = [f.as_dict() for f in found]
    if plot is not None:
        from ..plotting.basin_stability import plot_basin_stability

        plot_basin_stability(result, plot, model=m, marks=mark_values)
        print(f"wrote {plot}", file=sys.stderr)
    if json_output:
        print(json.dumps(out))
        return
    shown = [n for n in ("a", "eps") if n in fields] if {"a", "eps"} <= set(fields) else list(fields)
    fixed = ", ".join(f"{n} = {result.params[n]:g}" for n in shown if n != param)
    print(f"{model}{' at ' + fixed if fixed else ''}: {n_ic} initial conditions per value (seed {seed}), "
          f"{param} from {start:g} to {stop:g} in {steps} values; basin fraction ± s.e. "
          "(* reached from the previous value's states only)")
    print(result.table())
    print()
    _summary(result, m)
    for f in found:
        v = "" if f.mean_velocity is None else f", {m.velocity_quantity.mean_text(f'{f.mean_velocity:.4f}')}"
        print(f"fold of the branch through {f.track}: {param} = {f.value:.6f} (± {f.tolerance:.1e}){v}, "
              f"period {f.period:.4f} s")


def _summary(result, model) -> None:
    """A line per track: where it starts and ends, and its features and verdict at its last value."""
    from .._display import text_table

    last = result.values[-1]
    rows = []
    for t in result.tracks:
        pt = t.points[-1]
        end = "(to the last value)" if pt.value == last else "ended"
        rows.append((t.name, t.values[0], pt.value, end, pt.mean_velocity, pt.period, pt.certified, pt.max_multiplier))
    print(text_table(("track", "first", "last", "", f"last {model.velocity_quantity.heading()}", "last period s",
                      "certified", "max|mu|"), rows))
