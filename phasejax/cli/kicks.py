"""`phasejax kicks`: the smallest kicks that knock an attractor off, and where they land."""

from __future__ import annotations

import json
import re
import sys

import click

from ._app import (MODEL_HELP, OPTION_OF_FIELD, CliError, OutputPath, app, figure_file, guard_search,
                   model_and_params, params_text)
from ._progress import Bar, quiet_option

OPTION_OF_FIELD.update({"coords": "--coords", "n_dir": "--n-dir", "n_phase": "--n-phase", "n_radii": "--n-radii",
                        "max_size": "--max-size"})

LABEL = re.compile(r"^\d+:\d+$")


def _mode(mode: str | None) -> str | None:
    """--mode as given, once it reads as a p:q label or a kind (whether the catalogue has it is known later)."""
    from ..attractors import Kind

    if mode is None or LABEL.match(mode) or mode in {str(k) for k in Kind if k.is_settled}:
        return mode
    raise CliError(f"--mode = {mode!r} is not allowed: it must be a p:q label (e.g. 1:1) or the kind of a fixpoint "
                   f"or periodic orbit ({', '.join(str(k) for k in Kind if k.is_settled)})")


def _counts(**counts) -> None:
    for name, value in counts.items():
        if value < 1:
            raise CliError(f"--{name.replace('_', '-')} = {value} is not allowed: it must be an integer >= 1")


@app.command()
@click.option("--model", required=True, help=MODEL_HELP)
@click.option("--a", type=float, default=None, help="Neuron gain a (default 1.9).")
@click.option("--eps", type=float, default=None, help="Adaption rate ε (default 0.25).")
@click.option("--mode", default=None,
              help="The catalogue's attractors to kick: a p:q label (1:1) or a kind (fixpoint, cycle, rolling, ...); "
                   "default every certified stable one.")
@click.option("--coords", default=None, metavar="NAME,...",
              help="The state coordinates kicked, comma-separated (default all), e.g. dphi,x.")
@click.option("--n-dir", type=int, default=16, show_default=True,
              help="Kick directions (at most 2 for one coordinate).")
@click.option("--n-phase", type=int, default=16, show_default=True,
              help="States along one period of the orbit where kicks are applied (a fixpoint has one).")
@click.option("--n-radii", type=int, default=8, show_default=True,
              help="Kick sizes tried before bisection: --max-size, halved --n-radii - 1 times.")
@click.option("--max-size", type=float, default=1.0, show_default=True,
              help="The largest kick tried, in the box-scaled norm (1: the width of the sampling box).")
@click.option("--n-ic", type=int, default=256, show_default=True, help="Initial conditions of the catalogue run.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of the catalogue run's sampler.")
@click.option("--set", "set_", multiple=True, metavar="NAME=VALUE", help="Any other parameter (repeatable).")
@click.option("--plot", type=OutputPath(dir_okay=False), default=None,
              help="Draw the kick matrix as a heat map into this figure file.")
@click.option("--json", "json_output", is_flag=True, help="Print one JSON object on stdout.")
@click.option("--yes", is_flag=True, help="Run even a search estimated beyond 30 min or half the machine's memory.")
@quiet_option
def kicks(model, a, eps, mode, coords, n_dir, n_phase, n_radii, max_size, n_ic, seed, set_, plot, json_output, yes,
          quiet):
    """The minimal fatal shock of each attractor at one (a, ε), and the smallest kick into every other one."""
    from ..attractors import MappingOptions, catalogue
    from ..attractors.kicks import KickOptions, directions, minimal_kicks, select
    from ..models import ParameterError

    mode = _mode(mode)
    _counts(n_dir=n_dir, n_phase=n_phase, n_radii=n_radii)
    if plot is not None:  # before any work: the figure must not fail after minutes of searching
        plot = figure_file("--plot", plot)
    m, params = model_and_params(model, a, eps, set_)
    names = None if coords is None else tuple(c.strip() for c in coords.split(","))
    try:
        options = KickOptions(coords=names, n_dir=n_dir, n_phase=n_phase, n_radii=n_radii, max_size=max_size)
        kicked = options.kicked(m)
    except ParameterError as err:
        what = f"{err.value!r} must be" if err.field == "coords" else "it must be"
        shown = coords if err.field == "coords" else err.value
        raise CliError(f"{OPTION_OF_FIELD[err.field]} = {shown!r} is not allowed: {what} {err.allowed}") from None
    mapping = MappingOptions()
    guard_search("--n-ic", n_ic, model, m, mapping, yes)
    per_source = len(directions(n_dir, len(kicked))) * n_phase * n_radii
    _guard_kicks(model, m, per_source, (n_dir, n_phase, n_radii), mapping, yes)  # one attractor's, before any work
    with Bar("catalogue: trajectories settled", n_ic, quiet=quiet) as bar:
        cat = catalogue(m, params, n_ic=n_ic, seed=seed, options=mapping,
                        progress=(lambda stage, done, total: bar.update(done, stage)) if bar.enabled else None)
    try:
        sources = select(cat, mode)
    except ParameterError as err:
        raise CliError(f"--mode = {mode!r} is not allowed: it must be {err.allowed}") from None
    _guard_kicks(model, m, len(sources) * per_source, (n_dir, n_phase, n_radii), mapping, yes)
    with Bar("kick searches", 1 + options.bisections, quiet=quiet) as bar:
        result = minimal_kicks(m, params, cat, mode=mode, options=options, mapping=mapping,
                               progress=(lambda stage, done, total: bar.update(done, stage)) if bar.enabled else None)
    out = result.as_dict()
    out["model"] = model
    stats = out["stats"]
    print(f"catalogue {stats['catalogue_wall_s']:.1f} s; kicks {stats['wall_s']:.1f} s, {stats['trajectories']} "
          f"trajectories in {stats['search_calls']} searches", file=sys.stderr)
    if plot is not None:
        from ..plotting.kicks import plot_kick_matrix

        plot_kick_matrix(out, plot)
        print(f"wrote {plot}", file=sys.stderr)
    if json_output:
        print(json.dumps(out))
        return
    _table(model, params, result, max_size)


def _guard_kicks(model_name: str, model, n: int, counts: tuple[int, int, int], mapping, yes: bool) -> None:
    """Refuse a grid of n kicked trajectories estimated beyond 30 min or half the memory, unless --yes."""
    from ..sweeps.cost import refusal, search_estimate

    why = refusal(search_estimate(model_name, model.dim, n, mapping.max_time, mapping.solver.dt))
    if why is not None and not yes:
        raise CliError(f"--n-dir x --n-phase x --n-radii = {' x '.join(map(str, counts))} is not allowed without "
                       f"--yes: the {n} kicked trajectories are estimated to take {why}: rerun with --yes to run "
                       "them anyway, or make one of them smaller")


def _table(model: str, params, result, max_size: float) -> None:
    """The kick matrix: a row per kicked attractor, its fatal shock and the smallest kick into
    each catalogue entry (the columns), then each fatal shock's kick, state and phase."""
    print(f"{model} at {params_text(params)}: kicks of {', '.join(result.coords)}, size sqrt(sum (Δ_i / w_i)²) with "
          f"box widths w = {', '.join(f'{w:.4g}' for w in result.widths)}; {result.stats['directions']} directions, "
          f"sizes up to {max_size:g}")
    columns = sorted({t for row in result.rows for t in row.to} | {row.source for row in result.rows})
    width = max(8, *(len(result.names[t]) for t in columns))
    landed = max(8, *(len(row.fatal.lands_in or "-") for row in result.rows))
    size = lambda kick: "-" if kick is None or kick.size is None else f"{kick.size:.4f}"  # noqa: E731
    print(f"{'from':<{width}} {'fatal':>8}  {'lands in':<{landed}} " + " ".join(f"{result.names[t]:>{width}}"
                                                                           for t in columns))
    for row in result.rows:
        cells = ["·" if t == row.source else size(row.to.get(t)) for t in columns]
        print(f"{row.name:<{width}} {size(row.fatal):>8}  {row.fatal.lands_in or '-':<{landed}} "
              + " ".join(f"{c:>{width}}" for c in cells))
    for row in result.rows:
        f = row.fatal
        if f.size is None:
            continue
        kick = ", ".join(f"{name} {f.kick[i]:+.4g}" for name, i in zip(result.coords, result.kicked))
        where = "" if row.attractor.kind == "fixpoint" else f" at phase {f.phase:.3f} of the period"
        print(f"{row.name}: fatal kick {kick} (size ± {f.tolerance:.1g}){where}, applied to the state "
              f"{', '.join(f'{v:.4g}' for v in f.state)}")
