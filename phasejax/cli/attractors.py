"""`phasejax attractors`: the attractor catalogue of one parameter point."""

from __future__ import annotations

import json
import sys

import click

from ._app import MODEL_HELP, app, guard_search, model_and_params, params_text
from ._progress import Bar, quiet_option


@app.command()
@click.option("--model", required=True, help=MODEL_HELP)
@click.option("--a", type=float, default=None, help="Neuron gain a (default 1.9).")
@click.option("--eps", type=float, default=None, help="Adaption rate ε (default 0.25).")
@click.option("--n-ic", type=int, default=256, show_default=True,
              help="Initial conditions sampled from the box (the model's default box, changed by --box).")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Seed of the initial-condition sampler.")
@click.option("--t-transient", type=float, default=10.0, show_default=True,
              help="No trajectory is called settled before this time (s).")
@click.option("--window", type=float, default=100.0, show_default=True,
              help="Twice the search's epoch (s): a fixpoint stays within the tolerance over window/2, a cycle does "
                   "not drift over it.")
@click.option("--dt", type=float, default=None, help="Step of the RK4 integrator (s; default 0.01).")
@click.option("--max-time", type=float, default=1600.0, show_default=True,
              help="Integration budget per trajectory (s); unsettled ones are integrated up to it.")
@click.option("--set", "set_", multiple=True, metavar="NAME=VALUE", help="Any other parameter (repeatable).")
@click.option("--box", "box_", multiple=True, metavar="NAME=LO,HI",
              help="Sampling range of one state coordinate, e.g. --box dphi=-7,7 (repeatable); the others keep "
                   "the default box's (docs/attractors.md).")
@click.option("--seed-state", "seed_states", multiple=True, metavar="STATE",
              help="A further initial condition, comma-separated in the model's order (repeatable): its attractor "
                   "is listed, basin fractions count the sampled states only.")
@click.option("--certify/--no-certify", default=True, show_default=True,
              help="Refine every fixpoint and cycle by Newton and decide its stability.")
@click.option("--json", "json_output", is_flag=True, help="Print one JSON object on stdout.")
@click.option("--yes", is_flag=True, help="Run even a search estimated beyond 30 min or half the machine's memory.")
@quiet_option
def attractors(model, a, eps, n_ic, seed, t_transient, window, dt, max_time, set_, box_, seed_states, certify,
               json_output, yes, quiet):
    """Catalogue every attractor reached from random initial conditions at one (a, ε)."""
    from ..attractors import MappingOptions, catalogue, default_box
    from ._states import parse_box, parse_states

    m, params = model_and_params(model, a, eps, set_)
    from ..flow import RungeKutta

    options = MappingOptions(t_transient=t_transient, window=window, max_time=max_time,
                             **({} if dt is None else {"solver": RungeKutta(dt=dt)}))
    guard_search("--n-ic", n_ic, model, m, options, yes)
    box = default_box(m, params) | parse_box(box_, m)
    seeds = parse_states("--seed-state", seed_states, m)
    with Bar("trajectories settled", n_ic + (0 if seeds is None else len(seeds)), quiet=quiet) as bar:
        def progress(stage, done, total):
            if stage == "integrating":
                bar.update(done, "")
            elif done == 0:
                bar.update(0, f"Newton on {total} entries", total=total, description="entries certified")
            else:
                bar.update(total, "")

        cat = catalogue(m, params, n_ic=n_ic, seed=seed, box=box, seeds=seeds, options=options, certify=certify,
                        progress=progress if bar.enabled else None)
    out = cat.as_dict()
    out["model"] = model
    out["box"] = {k: list(v) for k, v in box.items()}
    stats = out["stats"]
    print(f"{stats['wall_s']:.1f} s; median settling time {stats['settled_time_median']:g} s; "
          f"early stopping saved {100 * stats['early_stop_saving']:.0f} % of the integration budget"
          + (f"; certification {stats['certify_wall_s']:.1f} s, {stats['merged_entries']} entries merged"
             if cat.certified else ""), file=sys.stderr)
    if json_output:
        print(json.dumps(out))
        return
    print(f"{model} at {params_text(params)}: {n_ic} initial conditions, seed {seed}"
          + ("" if seeds is None else f", {len(seeds)} seed state(s)"))
    sampled = f" (sampled: {out['n_r_sampled']})" if cat.certified and out["n_r_sampled"] != out["n_r"] else ""
    print(f"n_r = {out['n_r']}{sampled}  n_backforth = {out['n_backforth']}  n_nonrolling = {out['n_nonrolling']}  "
          f"unresolved = {out['n_unresolved']}  diverged = {out['n_diverged']}")
    ampl = f"ampl {m.amplitude_units}".rstrip()
    print(f"{'class':>5} {'kind':<21} {'label':>6} {'dir':>4} {m.velocity_quantity.heading():>10} {'period s':>9} "
          f"{ampl:>7} "
          f"{'basin':>14}  {'certified':<13} {'max|mu|':>7}")
    fmt = lambda v, spec: "-" if v is None else format(v, spec)
    for att in out["attractors"]:
        basin = f"{att['basin_fraction']:.3f} ± {att['basin_fraction_se']:.3f}"
        print(f"{att['symmetry_class']:>5} {att['kind']:<21} {fmt(att['label'], '>6')} {att['direction']:>4} "
              f"{fmt(att['mean_velocity'], '>10.4f')} {fmt(att['period'], '>9.3f')} {fmt(att['amplitude'], '>7.3f')} "
              f"{basin:>14}  {fmt(att['certified'], '<13')} {fmt(att['max_multiplier'], '>7.4f')}")
        if att["note"]:
            print(f"{'':>5} note: {att['note']}")
