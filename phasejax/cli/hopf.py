"""`phasejax hopf`: Hopf points of the off mode along a cut, or the whole Hopf curve."""

from __future__ import annotations

import json
import math
import sys

import click

from ..models.loading import is_model_spec

from ._app import OPTION_OF_FIELD, CliError, OutputPath, app, figure_file, model_and_params

MODELS = ("fixed_rod", "barrel1")
OPTION_OF_FIELD.update({"a_range": "--a-range", "eps_range": "--eps-range", "n_scan": "--n-scan"})


def _range(option: str, value, lower_allowed: str):
    lo, hi = value
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        raise CliError(f"{option} = {lo:g} {hi:g} is not allowed: it must be two finite numbers "
                       f"{lower_allowed} lo < hi")
    return float(lo), float(hi)


def _nulls(values):
    return [float(v) if math.isfinite(v) else None for v in values]


@app.command()
@click.option("--model", required=True, help=f"Model: {', '.join(MODELS)} (the barrel's off mode), or a model class "
              "with parameters a and eps as package.module:ClassName or path/to/file.py:ClassName (docs/models.md; "
              "its equilibrium_guess starts Newton).")
@click.option("--a", type=float, default=None, help="Fix the gain a and scan ε.")
@click.option("--eps", type=float, default=None, help="Fix the adaption rate ε and scan a.")
@click.option("--curve", is_flag=True, help="Trace the whole Hopf curve in the (a, ε) box instead.")
@click.option("--a-range", type=(float, float), default=(0.1, 4.0), show_default=True,
              help="Range of a scanned (with --eps) or the box of --curve.")
@click.option("--eps-range", type=(float, float), default=(0.001, 3.0), show_default=True,
              help="Range of ε scanned (with --a) or the box of --curve.")
@click.option("--n-scan", type=int, default=201, show_default=True, help="Scan points along a cut.")
@click.option("--set", "set_", multiple=True, metavar="NAME=VALUE", help="Any other parameter (repeatable).")
@click.option("--plot", type=OutputPath(dir_okay=False), default=None,
              help="Draw the Hopf curve in the box (and the points of a cut) into this PNG.")
@click.option("--json", "json_output", is_flag=True, help="Print one JSON object on stdout.")
def hopf(model, a, eps, curve, a_range, eps_range, n_scan, set_, plot, json_output):
    """Hopf points of the off mode along a cut (--a or --eps), or its Hopf curve (--curve)."""
    if model not in MODELS and not is_model_spec(model):
        raise CliError(f"--model = {model!r} is not allowed: it must be one of {', '.join(MODELS)}, or a model "
                       "class as package.module:ClassName or path/to/file.py:ClassName")
    if not curve and (a is None) == (eps is None):
        raise CliError(f"--a / --eps = {a} / {eps} is not allowed: give exactly one of --a (scan ε) "
                       "or --eps (scan a), or --curve")
    from ..bifurcations.hopf import MAX_SCAN

    if not 2 <= n_scan <= MAX_SCAN:
        raise CliError(f"--n-scan = {n_scan} is not allowed: it must be between 2 and {MAX_SCAN}")
    a_range = _range("--a-range", a_range, "0 <")
    eps_range = _range("--eps-range", eps_range, "0 <")
    m, params = model_and_params(model, a, eps, set_)
    from ..bifurcations import hopf_curve, hopf_points
    if plot is not None:
        figure_file("--plot", plot)

    points, out = [], {"model": model}
    traced = None
    if curve:
        traced = hopf_curve(m, params, ranges={"a": a_range, "eps": eps_range})
        out["curve"] = {**{name: _nulls(traced.values[name]) for name in traced.params},
                        "omega": _nulls(traced.omega), "lyapunov": _nulls(traced.lyapunov)}
        out["turning_points"] = [{**dict(zip(traced.params, map(float, p))), "extremal": w}
                                 for p, w in zip(traced.turning_points, traced.turns_in)]
    else:
        param, fixed, (lo, hi) = ("eps", "a", eps_range) if a is not None else ("a", "eps", a_range)
        points = hopf_points(m, params, param, lo, hi, n_scan=n_scan)
        out[fixed] = float(getattr(params, fixed))
        out[param] = [p.value for p in points]
        out["omega"] = [p.omega for p in points]
        out["lyapunov"] = [p.lyapunov for p in points]
    if plot is not None:
        from ..plotting.hopf import plot_hopf_curve

        traced = traced or hopf_curve(m, params, ranges={"a": a_range, "eps": eps_range})
        plot_hopf_curve({model: traced}, points=points, path=plot, title=f"Hopf curve of the off mode, {model}")
        print(f"wrote {plot}", file=sys.stderr)
    if json_output:
        print(json.dumps(out))
        return
    if curve:
        print(f"{model}: Hopf curve with {len(traced)} points in a ∈ [{a_range[0]:g}, {a_range[1]:g}], "
              f"ε ∈ [{eps_range[0]:g}, {eps_range[1]:g}]")
        for p in out["turning_points"]:
            print(f"  turns back at a = {p['a']:.8f}, ε = {p['eps']:.8f} ({p['extremal']} extremal)")
        return
    scanned = "ε" if a is not None else "a"
    print(f"{model}: {len(points)} Hopf point(s), {scanned} scanned at "
          + (f"a = {params.a:g}" if a is not None else f"ε = {params.eps:g}"))
    print(f"{scanned:>14} {'ω (1/s)':>12} {'period (s)':>11} {'l1':>12}  kind")
    for p in points:
        print(f"{p.value:14.10f} {p.omega:12.6f} {p.period:11.5f} {p.lyapunov:12.6g}  {p.kind}")
