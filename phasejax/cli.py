"""The `phasejax` command line: a thin layer over the Python API.

Every command that computes has ``--json``: one JSON object on stdout and
nothing else there; messages go to stderr. Bad input exits with code 2 and a
one-line message naming the argument, the value and what is allowed.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from .models import MODEL_NAMES, ParameterError, get_model

@click.group(context_settings={"help_option_names": ["-h", "--help"]})
def app():
    """Phase diagrams, attractors and limit cycles of sensorimotor barrel robots."""

# ParameterError fields that are set by an option of their own; the rest by --set.
_OPTION_OF_FIELD = {"a": "--a", "eps": "--eps", "y0": "--y0", "t1": "--t1", "window": "--window",
                    "save_dt": "--save-dt", "model": "--model", "rtol": "--rtol", "atol": "--atol"}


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

    m = get_model(model)
    state = _parse_floats("--y0", y0)
    if len(state) != m.dim:
        raise CliError(f"--y0 = {y0!r} is not allowed: {model} needs {m.dim} numbers ({','.join(m.state_names)})")
    changes = _parse_settings(set_)
    changes.update({k: v for k, v in (("a", a), ("eps", eps)) if v is not None})
    params = m.default_params().replace(**changes).validate()
    solver = flow.Solver(rtol=rtol, atol=atol)
    result = flow.integrate(m, params, state, t1, window=window, save_dt=save_dt, solver=solver)

    status = flow.Status(int(result.status)).label
    mean_velocity = None
    if m.rolls and status == "ok":
        mean_velocity = float(m.mean_velocity(result.window[0], result.window[-1], window, params))
    out = {
        "model": model,
        "params": params.as_dict(),
        "t1": t1,
        "final_state": [float(v) for v in result.final_state],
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
