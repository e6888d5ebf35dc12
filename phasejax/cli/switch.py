"""`phasejax switch`: the direction-switching experiment (docs/switching.md)."""

from __future__ import annotations

import json
import sys

import click
import numpy as np

from ._app import MODEL_HELP, OPTION_OF_FIELD, CliError, OutputPath, app, figure_file, model_and_params, parse_floats

OPTION_OF_FIELD.update({"t_switch": "--t-switch", "settle": "--settle"})

#: A state on the stationary back-and-forth cycle of the one-rod barrel at
#: a = 1.9, ε = 0.017 (period 17.448 s; from `phasejax attractors`, docs/switching.md).
BACKFORTH_START = {"barrel1": "0.5756,-0.2513,0,0.0749,-0.0289"}


class _Greedy(click.Option):
    """An option that takes every value after it up to the next option, so that
    ``--t-switch 45 53`` works as well as ``--t-switch 45 --t-switch 53``."""

    def add_to_parser(self, parser, ctx):
        super().add_to_parser(parser, ctx)
        for name in self.opts:
            opt = parser._long_opt.get(name) or parser._short_opt.get(name)
            if opt is None:
                continue
            original = opt.process

            def process(value, state, original=original):
                values = [value]
                while state.rargs and not _is_option(state.rargs[0]):
                    values.append(state.rargs.pop(0))
                for v in values:
                    original(v, state)

            opt.process = process


def _is_option(arg: str) -> bool:
    if not arg.startswith("-"):
        return False
    try:
        float(arg)
        return False  # a negative number
    except ValueError:
        return True


#: switch times one command runs at most (each a trajectory settled for --settle s)
MAX_SWITCHES = 10_000

@app.command()
@click.option("--model", required=True, help=MODEL_HELP)
@click.option("--a", type=float, default=None, help="Neuron gain a (default 1.9).")
@click.option("--eps-before", type=float, required=True, help="Adaption rate ε before the switch.")
@click.option("--eps-after", type=float, required=True, help="Adaption rate ε after the switch.")
@click.option("--t-switch", "t_switch", cls=_Greedy, type=float, multiple=True, metavar="T [T ...]",
              help="Switch times, s after the settling (one run each).")
@click.option("--sweep", type=(float, float, int), default=None, metavar="T0 T1 N",
              help="N switch times evenly spaced in [T0, T1]; adds each run's phase.")
@click.option("--y0", default=None, help="Initial state, comma-separated, in the model's order (barrel1 default: "
              "a state on the stationary back-and-forth cycle at a = 1.9, eps = 0.017).")
@click.option("--settle", type=float, default=300.0, show_default=True,
              help="Seconds at eps-before from --y0 before the switch times are counted.")
@click.option("--set", "set_", multiple=True, metavar="NAME=VALUE", help="Any other parameter (repeatable).")
@click.option("--plot", type=OutputPath(dir_okay=False), default=None,
              help="PNG: v_b(t) of the runs superimposed; with --sweep the direction against the phase.")
@click.option("--json", "json_output", is_flag=True, help="Print one JSON object on stdout.")
def switch(model, a, eps_before, eps_after, t_switch, sweep, y0, settle, set_, plot, json_output):
    """Step eps from --eps-before to --eps-after at each switch time; report where each run settles."""
    from ..experiments import switching_experiment

    m, params = model_and_params(model, a, None, set_)
    if plot is not None:
        figure_file("--plot", plot)
    if sweep is not None and t_switch:
        raise CliError("--sweep is not allowed with --t-switch: give the switch times one way")
    if sweep is None and not t_switch:
        raise CliError("--t-switch = None is not allowed: give switch times (--t-switch T [T ...]) or --sweep T0 T1 N")
    if sweep is not None:
        t0, t1, n = sweep
        if not (n >= 1 and 0 <= t0 <= t1):
            raise CliError(f"--sweep = {t0!r} {t1!r} {n!r} is not allowed: it must be 0 <= T0 <= T1 and N >= 1")
        if n > MAX_SWITCHES:  # every switch time is a run of its own
            raise CliError(f"--sweep = {t0!r} {t1!r} {n!r} is not allowed: N must be at most {MAX_SWITCHES}")
        times = np.linspace(t0, t1, n)
    else:
        times = np.asarray(t_switch, dtype=float)
    if y0 is None:
        if model not in BACKFORTH_START:
            raise CliError(f"--y0 = None is not allowed: {model} has no default start, give --y0")
        y0 = BACKFORTH_START[model]
    state = parse_floats("--y0", y0)
    if len(state) != m.dim:
        raise CliError(f"--y0 = {y0!r} is not allowed: {model} needs {m.dim} numbers ({','.join(m.state_names)})")

    result = switching_experiment(m, params, state, {"eps": eps_before}, {"eps": eps_after}, times, settle=settle,
                                  with_phase=sweep is not None, trace=None if sweep is not None else 60.0)
    out = {"model": model, "params": params.replace(eps=eps_before).as_dict(), "y0": state, **result.as_dict()}
    if sweep is None:
        for run in out["runs"]:
            del run["phase"]
    if plot is not None:
        from ..plotting.switching import plot_switch_phase_map, plot_switch_traces

        title = (f"{model}, a = {float(params.a):g}: ε {eps_before:g} → {eps_after:g} after {settle:g} s of settling "
                 f"on the {result.start.kind} {result.start.label or ''} mode")
        if sweep is not None:
            plot_switch_phase_map(result, title=title, path=plot)
        elif result.trace_t is not None:
            plot_switch_traces(result, title=title, path=plot)
        else:
            raise CliError("--plot is not allowed with --settle 0: the trace starts at the end of the settling")
        print(f"wrote {plot}", file=sys.stderr)
    if json_output:
        print(json.dumps(out))
        return
    start = result.start
    print(f"{model} a = {float(params.a):g}: settled {settle:g} s at eps = {eps_before:g} on {start.kind} "
          f"{start.label or ''}" + ("" if start.period is None else f" (period {start.period:.4f} s)"))
    print(f"{'t_switch s':>10} {'kind':<21} {'label':>6} {'dir':>4} {m.velocity_quantity.heading():>10}"
          + (f" {'phase':>6}" if sweep is not None else ""))
    for run in result.runs:
        v = "-" if run.mean_velocity is None else f"{run.mean_velocity:.4f}"
        print(f"{run.t_switch:>10.3f} {run.kind:<21} {run.label or '-':>6} {run.direction:>4} {v:>10}"
              + (f" {run.phase:>6.3f}" if sweep is not None and run.phase is not None else ""))
