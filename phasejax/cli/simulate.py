"""`phasejax simulate`: one trajectory, its final state and mean velocity."""

from __future__ import annotations

import json
import math
import sys

import click

from ._app import (MODEL_HELP, CliError, OutputPath, app, figure_file, model_and_params, params_text, parse_floats,
                   trajectory_options)


@app.command()
@click.option("--model", required=True, help=MODEL_HELP)
@click.option("--y0", required=True, help="Initial state, comma-separated, in the model's order "
              "(fixed_rod: x,v,b; barrel1: phi,dphi,x,dx,b; barrel2: phi,dphi,x1,dx1,b1,x2,dx2,b2).")
@trajectory_options
@click.option("--rtol", type=float, default=1e-8, show_default=True, help="Relative tolerance of the adaptive solver.")
@click.option("--atol", type=float, default=1e-8, show_default=True, help="Absolute tolerance of the adaptive solver.")
@click.option("--set", "set_", multiple=True, metavar="NAME=VALUE",
              help="Any other parameter (repeatable), e.g. --set psi=0.2.")
@click.option("--plot", type=OutputPath(dir_okay=False), default=None,
              help="Write x(t), v_b(t) and the (x, v_b) phase plane to this PNG.")
@click.option("--json", "json_output", is_flag=True, help="Print one JSON object on stdout.")
def simulate(model, y0, a, eps, t1, window, save_dt, rtol, atol, set_, plot, json_output):
    """Integrate one trajectory and report its final state and mean velocity."""
    from .. import flow
    from ..plotting import plot_window

    m, params = model_and_params(model, a, eps, set_)
    if plot is not None:
        figure_file("--plot", plot)
    state = parse_floats("--y0", y0)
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
        "units": {"mean_velocity": m.velocity_quantity.units if m.rolls else None, "state": list(m.state_units)},
    }
    if plot is not None:
        title = f"{model}: {params_text(params)}, window [{t1 - window:g}, {t1:g}] s"
        if mean_velocity is not None:
            title += ", " + m.velocity_quantity.mean_text(f"{mean_velocity:.4f}")
        plot_window(m, params, result.window_t, result.window, title=title, path=plot)
        print(f"wrote {plot}", file=sys.stderr)
    if json_output:
        print(json.dumps(out))
    else:
        print(f"model {model}, status {status}, t_final {out['t_final']:g}")
        print("final state: " + ", ".join(f"{n}={v:.6g}" for n, v in zip(m.state_names, out["final_state"])))
        if mean_velocity is not None:
            print(f"mean {m.velocity_quantity.name} over the last {window:g} s: "
                  + m.velocity_quantity.mean_text(f"{mean_velocity:.6g}"))
