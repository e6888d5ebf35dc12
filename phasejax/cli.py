"""The `phasejax` command line: a thin layer over the Python API.

Every command that computes has ``--json``: one JSON object on stdout and
nothing else there; messages go to stderr. Bad input exits with code 2 and a
one-line message naming the argument, the value and what is allowed.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import click

from .models import MODEL_NAMES, ParameterError, get_model

@click.group(context_settings={"help_option_names": ["-h", "--help"]})
def app():
    """Phase diagrams, attractors and limit cycles of sensorimotor barrel robots."""

# ParameterError fields that are set by an option of their own; the rest by --set.
_OPTION_OF_FIELD = {"a": "--a", "eps": "--eps", "y0": "--y0", "t1": "--t1", "window": "--window",
                    "save_dt": "--save-dt", "model": "--model", "rtol": "--rtol", "atol": "--atol",
                    "n_ic": "--n-ic", "t_transient": "--t-transient", "max_time": "--max-time"}


class CliError(Exception):
    """Bad command-line input: printed as one line, exit code 2."""


def _parse_floats(option: str, text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise CliError(f"{option} = {text!r} is not allowed: it must be comma-separated numbers") from None
    return values


def _parse_settings(settings: list[str]) -> dict[str, float]:
    out = {}
    for item in settings:
        name, sep, value = item.partition("=")
        if not sep:
            raise CliError(f"--set = {item!r} is not allowed: it must be NAME=VALUE")
        out[name.strip()] = _parse_floats(f"--set {name}", value)[0]
    return out


@app.command()
@click.option("--model", required=True, help=f"Model: {', '.join(MODEL_NAMES)}.")
@click.option("--y0", required=True, help="Initial state, comma-separated, in the model's order "
              "(fixed_rod: x,v,b; barrel1: phi,dphi,x,dx,b; barrel2: phi,dphi,x1,dx1,b1,x2,dx2,b2).")
@click.option("--a", type=float, default=None, help="Neuron gain a (default 1.9).")
@click.option("--eps", type=float, default=None, help="Adaption rate ε (default 0.25).")
@click.option("--t1", type=float, default=600.0, show_default=True, help="End time (s).")
@click.option("--window", type=float, default=100.0, show_default=True,
              help="Length of the recorded window [t1 - window, t1] (s).")
@click.option("--save-dt", type=float, default=0.05, show_default=True, help="Sampling interval of the window (s).")
@click.option("--rtol", type=float, default=1e-8, show_default=True, help="Relative tolerance of the adaptive solver.")
@click.option("--atol", type=float, default=1e-8, show_default=True, help="Absolute tolerance of the adaptive solver.")
@click.option("--set", "set_", multiple=True, metavar="NAME=VALUE",
              help="Any other parameter (repeatable), e.g. --set psi=0.2.")
@click.option("--plot", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Write x(t), v_b(t) and the (x, v_b) phase plane to this PNG.")
@click.option("--json", "json_output", is_flag=True, help="Print one JSON object on stdout.")
def simulate(model, y0, a, eps, t1, window, save_dt, rtol, atol, set_, plot, json_output):
    """Integrate one trajectory and report its final state and mean velocity."""
    from . import flow
    from .plotting import plot_window

    m, params = _model_and_params(model, a, eps, set_)
    state = _parse_floats("--y0", y0)
    if len(state) != m.dim:
        raise CliError(f"--y0 = {y0!r} is not allowed: {model} needs {m.dim} numbers ({','.join(m.state_names)})")
    solver = flow.Solver(method="tsit5", rtol=rtol, atol=atol)
    result = flow.integrate(m, params, state, t1, window=window, save_dt=save_dt, solver=solver)

    status = flow.Status(int(result.status)).label
    mean_velocity = None
    if m.rolls and status == "ok":
        duration = result.window_t[-1] - result.window_t[0]
        mean_velocity = float(m.mean_velocity(result.window[0], result.window[-1], duration, params))
    out = {
        "model": model,
        "params": params.as_dict(),
        "t1": t1,
        # a trajectory stopped as non_finite may hold inf/nan: JSON gets null there
        "final_state": [float(v) if math.isfinite(v) else None for v in result.final_state],
        "status": status,
        "mean_velocity": mean_velocity,
        "window": window,
        "t_final": float(result.t_final),
        "state_names": list(m.state_names),
    }
    if plot is not None:
        title = f"{model}: a = {params.a:g}, ε = {params.eps:g}, window [{t1 - window:g}, {t1:g}] s"
        if mean_velocity is not None:
            title += f", ⟨v_b⟩ = {mean_velocity:.4f} m/s"
        plot_window(m, params, result.window_t, result.window, title=title, path=plot)
        print(f"wrote {plot}", file=sys.stderr)
    if json_output:
        print(json.dumps(out))
    else:
        print(f"model {model}, status {status}, t_final {out['t_final']:g}")
        print("final state: " + ", ".join(f"{n}={v:.6g}" for n, v in zip(m.state_names, out["final_state"])))
        if mean_velocity is not None:
            print(f"mean velocity over the last {window:g} s: {mean_velocity:.6g} m/s")


def _model_and_params(model: str, a, eps, set_):
    m = get_model(model)
    changes = _parse_settings(set_)
    changes.update({k: v for k, v in (("a", a), ("eps", eps)) if v is not None})
    return m, m.default_params().replace(**changes).validate()


@app.command()
@click.option("--model", required=True, help=f"Model: {', '.join(MODEL_NAMES)}.")
@click.option("--a", type=float, default=None, help="Neuron gain a (default 1.9).")
@click.option("--eps", type=float, default=None, help="Adaption rate ε (default 0.25).")
@click.option("--n-ic", type=int, default=256, show_default=True,
              help="Initial conditions sampled from the default box.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the initial-condition sampler.")
@click.option("--t-transient", type=float, default=300.0, show_default=True,
              help="Integration time before each recorded window (s).")
@click.option("--window", type=float, default=100.0, show_default=True, help="Recorded window per round (s).")
@click.option("--max-time", type=float, default=1600.0, show_default=True,
              help="Integration budget per trajectory (s); unsettled ones are integrated up to it.")
@click.option("--set", "set_", multiple=True, metavar="NAME=VALUE", help="Any other parameter (repeatable).")
@click.option("--json", "json_output", is_flag=True, help="Print one JSON object on stdout.")
def attractors(model, a, eps, n_ic, seed, t_transient, window, max_time, set_, json_output):
    """Catalogue every attractor reached from random initial conditions at one (a, ε)."""
    from .attractors import MappingOptions, catalogue

    m, params = _model_and_params(model, a, eps, set_)
    options = MappingOptions(t_transient=t_transient, window=window, max_time=max_time)
    cat = catalogue(m, params, n_ic=n_ic, seed=seed, options=options)
    out = cat.as_dict()
    out["model"] = model
    stats = out["stats"]
    print(f"{stats['rounds']} round(s), {stats['wall_s']:.1f} s; early stopping saved "
          f"{100 * stats['early_stop_saving']:.0f} % of the integration budget", file=sys.stderr)
    if json_output:
        print(json.dumps(out))
        return
    print(f"{model} at a = {params.a:g}, eps = {params.eps:g}: {n_ic} initial conditions, seed {seed}")
    print(f"n_r = {out['n_r']}  n_backforth = {out['n_backforth']}  n_nonrolling = {out['n_nonrolling']}  "
          f"unresolved = {out['n_unresolved']}  diverged = {out['n_diverged']}")
    print(f"{'class':>5} {'kind':<21} {'label':>6} {'dir':>4} {'<v_b> m/s':>10} {'period s':>9} {'ampl m':>7} "
          f"{'basin':>14}")
    fmt = lambda v, spec: "-" if v is None else format(v, spec)  # noqa: E731
    for att in out["attractors"]:
        basin = f"{att['basin_fraction']:.3f} ± {att['basin_fraction_se']:.3f}"
        print(f"{att['symmetry_class']:>5} {att['kind']:<21} {fmt(att['label'], '>6')} {att['direction']:>4} "
              f"{fmt(att['mean_velocity'], '>10.4f')} {fmt(att['period'], '>9.3f')} {fmt(att['amplitude'], '>7.3f')} "
              f"{basin:>14}")


@app.command()
@click.option("--quick", is_flag=True, help="512 trajectories to t = 60 s instead of 4096 to t = 600 s.")
@click.option("--json", "json_output", is_flag=True, help="Print one JSON object on stdout.")
def bench(quick, json_output):
    """Workload W1 by phasejax, vmapped diffrax, numba RK4 (two formulations) and scipy DOP853."""
    from .bench import run_benchmark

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


def _one_line(prog: str, message: str) -> None:
    print(f"{prog}: error: {' '.join(message.split())}", file=sys.stderr)


def main(argv: list[str] | None = None) -> None:
    """Entry point; turns every input error into one line on stderr and exit code 2."""
    prog = "phasejax"
    try:
        code = app.main(args=argv, prog_name=prog, standalone_mode=False)
    except click.exceptions.UsageError as err:
        _one_line(prog, err.format_message())
        sys.exit(2)
    except ParameterError as err:
        option = _OPTION_OF_FIELD.get(err.field, f"--set {err.field}")
        _one_line(prog, f"{option} = {err.value!r} is not allowed: {err.field} must be {err.allowed}")
        sys.exit(2)
    except CliError as err:
        _one_line(prog, str(err))
        sys.exit(2)
    except click.exceptions.Abort:
        sys.exit(1)
    sys.exit(code if isinstance(code, int) else 0)


if __name__ == "__main__":  # pragma: no cover
    main()
