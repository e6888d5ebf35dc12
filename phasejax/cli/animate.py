"""`phasejax animate`: a GIF (or MP4) of the barrel rolling in one of its modes."""

from __future__ import annotations

import json
import sys

import click

from ..models import MODEL_NAMES
from ._app import OPTION_OF_FIELD, CliError, OutputPath, app, model_and_params
from ._states import parse_state

OPTION_OF_FIELD.update({"fps": "--fps", "frames": "--frames", "settle": "--settle", "out": "--out"})

#: Starts that settle onto a rolling mode at the default parameters (a = 1.9,
#: ε = 0.25), both onto a 1:1 mode: one rod's at ⟨v_b⟩ = 3.320 m/s (docs/model.md,
#: "Modes"), two rods' at 3.549 m/s, period 1.770 s (docs/modes.md, "The animation").
DEFAULT_START = {"barrel1": "0,4,0,0,0", "barrel2": "0,4,0,0,0,0,0,0"}
DEFAULT_SETTLE = 200.0


@app.command()
@click.option("--model", required=True, help=f"Model: {', '.join(n for n in MODEL_NAMES if n != 'fixed_rod')}.")
@click.option("--a", type=float, default=None, help="Neuron gain a (default 1.9).")
@click.option("--eps", type=float, default=None, help="Adaption rate ε (default 0.25).")
@click.option("--y0", default=None, help="Initial state, comma-separated, in the model's order (barrel1: "
              "phi,dphi,x,dx,b; barrel2: phi,dphi,x1,dx1,b1,x2,dx2,b2). Default: "
              + "; ".join(f"{k} {v}" for k, v in DEFAULT_START.items()) + ".")
@click.option("--settle", type=float, default=None,
              help=f"Seconds integrated from --y0 before the clip starts, not drawn "
                   f"(default {DEFAULT_SETTLE:g} without --y0, 0 with it).")
@click.option("--t1", type=float, default=10.0, show_default=True, help="Model time the clip covers (s).")
@click.option("--fps", type=float, default=20.0, show_default=True, help="Frames per second of playing time.")
@click.option("--frames", type=int, default=None,
              help="Number of frames, evenly spaced over the clip (default t1 · fps + 1: plays in model time).")
@click.option("--set", "set_", multiple=True, metavar="NAME=VALUE", help="Any other parameter (repeatable).")
@click.option("--out", required=True, type=OutputPath(),
              help="Output file: .gif, or .mp4 (needs ffmpeg).")
@click.option("--json", "json_output", is_flag=True, help="Print one JSON object on stdout.")
def animate(model, a, eps, y0, settle, t1, fps, frames, set_, out, json_output):
    """Draw the barrel rolling along the ground, its rods turning and its balls moving, into a GIF or MP4."""
    if model == "fixed_rod":
        raise CliError("--model = 'fixed_rod' is not allowed: only the rolling barrels (barrel1, barrel2) "
                       "can be animated")
    import math

    from ..plotting.animation import AnimationError, animate_barrel, check_output

    try:  # before any work: a bad --out costs nothing
        check_output(out)
    except AnimationError as err:
        raise CliError(f"--out = {err}") from None
    m, params = model_and_params(model, a, eps, set_)
    if y0 is None:
        y0 = DEFAULT_START[m.name]
        settle = DEFAULT_SETTLE if settle is None else settle
    state = parse_state("--y0", y0, m)
    settle = 0.0 if settle is None else settle
    if not (math.isfinite(settle) and settle >= 0):
        raise CliError(f"--settle = {settle!r} is not allowed: it must be finite and >= 0")
    if not (math.isfinite(t1) and t1 > 0):
        raise CliError(f"--t1 = {t1!r} is not allowed: it must be finite and > 0")
    if not (math.isfinite(fps) and fps > 0):
        raise CliError(f"--fps = {fps!r} is not allowed: it must be finite and > 0")
    if frames is not None and frames < 2:
        raise CliError(f"--frames = {frames!r} is not allowed: it must be an integer >= 2")
    try:
        result = animate_barrel(m, params, state, t1, out, fps=fps, frames=frames, settle=settle)
    except AnimationError as err:
        raise CliError(f"--out = {err}") from None
    except ValueError as err:  # the trajectory left the rod or failed: nothing to draw
        raise CliError(f"--y0 = {y0!r} is not allowed: {err}") from None
    print(f"wrote {out}", file=sys.stderr)
    summary = {"model": m.name, "params": params.as_dict(), "y0": state, "settle": settle, "out": str(out),
               "frames": result.frames, "fps": result.fps, "duration": result.duration,
               "t_start": result.t_start, "t_end": result.t_end, "mean_velocity": result.mean_velocity}
    if json_output:
        print(json.dumps(summary))
    else:
        print(f"{out}: {result.frames} frames at {result.fps:g} fps ({result.duration:.2f} s), model time "
              f"[{result.t_start:g}, {result.t_end:g}] s, <v_b> = {result.mean_velocity:.4f} m/s")
