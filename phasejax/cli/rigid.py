"""`phasejax rigid`: one trajectory of the barrel in MuJoCo, reported as `phasejax simulate`
reports the reduced model's, with what the contact measured (docs/rigid.md)."""

from __future__ import annotations

import json
import math

import click

from ._app import OPTION_OF_FIELD, CliError, app, model_and_params, parse_floats, trajectory_options

OPTION_OF_FIELD.update({"friction": "--friction", "timestep": "--timestep", "rod_mass": "--rod-mass",
                        "ball_radius": "--ball-radius"})

#: MuJoCo steps of the one-rod barrel per second of wall time on one core, measured
#: (docs/rigid.md, "Speed") and rounded down: the estimate behind the refusal of long runs
STEPS_PER_SECOND = 25_000
#: runs estimated past this many seconds need --yes
MAX_SECONDS = 30 * 60


def _floats(values) -> list:
    return [float(v) if math.isfinite(v) else None for v in values]


@app.command()
@click.option("--model", required=True, help="barrel1 or barrel2, or a Barrel of other rod angles as "
              "package.module:ClassName or path/to/file.py:ClassName (docs/models.md).")
@click.option("--y0", required=True, help="Initial state, comma-separated, in the model's order "
              "(barrel1: phi,dphi,x,dx,b; barrel2: phi,dphi,x1,dx1,b1,x2,dx2,b2): the barrel starts rolling "
              "without slip, resting on the ground.")
@trajectory_options
@click.option("--friction", type=float, default=2.0, show_default=True,
              help="Coulomb friction coefficient between barrel and ground.")
@click.option("--timestep", type=float, default=1e-3, show_default=True,
              help="MuJoCo's step (s), at most 0.01; the contact's time constant is twice it.")
@click.option("--rod-mass", type=float, default=0.0, show_default=True,
              help="Mass of each rod (kg), a thin cylinder through the axis; 0: massless, as in the reduced model.")
@click.option("--ball-radius", type=float, default=0.0, show_default=True,
              help="Radius of each ball (m), a solid sphere sliding on its rod without spinning relative to it, "
                   "its centre stopping at R minus the radius; 0: point balls, as in the reduced model.")
@click.option("--set", "set_", multiple=True, metavar="NAME=VALUE",
              help="Any other parameter (repeatable), e.g. --set psi=0.2.")
@click.option("--json", "json_output", is_flag=True, help="Print one JSON object on stdout.")
@click.option("--yes", is_flag=True, help=f"Run even if estimated beyond {MAX_SECONDS // 60} min.")
def rigid(model, y0, a, eps, t1, window, save_dt, friction, timestep, rod_mass, ball_radius, set_, json_output,
          yes):
    """Integrate one trajectory of the barrel in the 3-D rigid-body engine MuJoCo."""
    from ..rigid import MISSING, mujoco_available

    if not mujoco_available():
        raise CliError(MISSING)
    from ..rigid import RigidBarrel, RigidOptions
    import mujoco

    m, params = model_and_params(model, a, eps, set_)
    state = parse_floats("--y0", y0)
    if len(state) != m.dim:
        raise CliError(f"--y0 = {y0!r} is not allowed: {model} needs {m.dim} numbers ({','.join(m.state_names)})")
    if not (math.isfinite(ball_radius) and ball_radius >= 0):
        raise CliError(f"--ball-radius = {ball_radius!r} is not allowed: it must be finite and >= 0 (m; 0: point "
                       "balls, as in the reduced model)")
    solid = {"ball_radius": ball_radius, "solid_balls": True} if ball_radius > 0 else {}
    options = RigidOptions(friction=friction, timestep=timestep, rod_mass=rod_mass, **solid).validate()
    if math.isfinite(t1) and t1 > 0 and not yes:
        seconds = t1 / timestep / STEPS_PER_SECOND
        if seconds > MAX_SECONDS:
            raise CliError(f"--t1 = {t1!r} is not allowed without --yes: {t1 / timestep:.3g} MuJoCo steps, estimated "
                           f"at {seconds / 60:.0f} min: rerun with --yes to run it anyway, or make --t1 smaller")
    barrel = RigidBarrel(m, params, options)
    result = barrel.run(state, t1, window=window, save_dt=save_dt)
    R = float(params.R)
    mean_velocity = result.mean_velocity(R)
    out = {
        "model": model,
        "params": params.as_dict(),
        "t1": t1,
        "final_state": _floats(result.final_state),
        "status": result.status,
        "mean_velocity": mean_velocity,
        "window": window,
        "t_final": result.t_final,
        "state_names": list(m.state_names),
        "units": {"mean_velocity": m.velocity_quantity.units, "state": list(m.state_units), "slip": "m/s",
                  "penetration": "m", "time": "s"},
        "engine": f"mujoco {mujoco.__version__}",
        "options": options.as_dict(),
        "mean_axis_velocity": result.mean_axis_velocity(),
        "slip_max": result.slip.max,
        "slip_mean": result.slip.mean,
        "slip_window_max": result.slip_window.max,
        "slip_window_mean": result.slip_window.mean,
        "max_penetration": result.max_penetration,
        "airborne_time": result.airborne_time,
        "end_stop_time": result.end_stop_time,
        "wall_time": result.wall_time,
        "mujoco_warnings": result.warnings,
    }
    if json_output:
        print(json.dumps(out))
        return
    print(f"model {model} in {out['engine']}, status {result.status}, t_final {result.t_final:g}")
    for message in result.warnings:
        print(f"MuJoCo: {message}")
    print("final state: " + ", ".join(f"{n}={v:.6g}" for n, v in zip(m.state_names, result.final_state)))
    if mean_velocity is not None:
        print(f"mean {m.velocity_quantity.name} over the last {window:g} s: "
              + m.velocity_quantity.mean_text(f"{mean_velocity:.6g}")
              + f" (the axis: {out['mean_axis_velocity']:.6g} m/s)")
    slip_mean = "-" if result.slip.mean is None else f"{result.slip.mean:.3g}"
    window_mean = "-" if result.slip_window.mean is None else f"{result.slip_window.mean:.3g}"
    print(f"slip (contact point's speed): max {result.slip.max:.3g} m/s, mean {slip_mean} m/s over the run; "
          f"max {result.slip_window.max:.3g}, mean {window_mean} m/s over the window")
    print(f"deepest contact {result.max_penetration:.3g} m, in the air {result.airborne_time:g} s, "
          f"a ball at its rod's end {result.end_stop_time:g} s; {result.steps} steps in {result.wall_time:.1f} s")
