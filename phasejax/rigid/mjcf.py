"""The barrel as an MJCF model (MuJoCo's XML), generated from `BarrelParams`.

World axes: x along the ground, z up, y along the barrel's axis. The barrel
body carries three joints, applied in this order:

- `barrel_x`, a slide along x: the axis's horizontal position X;
- `barrel_z`, a slide along z: the axis's height above R (0 when the cylinder
  just touches the ground; the contact holds it there, up to its softness);
- `barrel_phi`, a hinge about −y: the rolling angle φ. About −y a positive angle
  turns the body's x axis towards +z, so a rod at α_k in the body's (x, z) plane
  points along (cos θ_k, 0, sin θ_k) with θ_k = φ + α_k, counter-clockwise in
  the (x, z) plane as in docs/model.md. Rolling then moves the axis at
  X' = −R φ' (X = −Rφ), v_b = R φ'.

Nothing holds X to −Rφ but the ground: the cylinder (radius R) rolls on a
plane through one contact pair with Coulomb friction μ, so slip and lift-off
are physical. The hinge's damping Ψ is the viscous rolling friction: the
generalised force −Ψ φ' on φ, as Q_φ of the reduced model. (MuJoCo's own
rolling friction, condim 6, is a dry friction bounded by μ_roll N, not
viscous: docs/rigid.md.)

Masses and inertias are set explicitly (`inertiafromgeom="false"`): the
barrel body has mass M and, about the axis, I_B − K i, where
I_B = inertia_factor · M R² and i = (2/5) m r² is the inertia of each ball's
drawn sphere of radius r. Each ball turns with the barrel, so its own spin
adds K i φ'²/2 back: the kinetic energy is exactly the reduced model's T. The
rods are geoms of the barrel body without mass: massless, as in the reduced
model. About the other two axes the barrel's inertia (I_B) is never used: the
joints allow no turn about them.

Each ball is a body of mass m on a slide joint `ball{k}` along rod k through
the axis, x_k its position, with end stops at x_k = ±R (a joint limit as stiff
as the contact). Two actuators act on it: `drive{k}`, a motor whose control is
the actuator force F_act,k, and `neuron{k}`, of zero gain, whose activation
(dynamics "integrator": act' = ctrl) is the threshold b_k. Both controls are
set from the state at every evaluation of the dynamics (`controller.py`), so
MuJoCo's RK4 integrates b_k with the rest.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError

#: MuJoCo's inertias must stay well above its mjMINVAL (1e-15); the barrel's
#: inertia about its axis after the balls' spin is taken out must be at least this
MIN_INERTIA = 1e-9


def scalar_params(params) -> dict[str, float]:
    """Every field of `params` as a float; an array field is refused (one barrel at a time)."""
    out = {}
    for name in params.field_names():
        value = np.asarray(getattr(params, name), dtype=float)
        if value.ndim != 0:
            raise ParameterError(name, value.tolist(), "one number: the MuJoCo model is built for one barrel")
        out[name] = float(value)
    return out


def rod_angles(model) -> tuple[float, ...]:
    """The rod angles α_k of a `Barrel`; any other model is refused."""
    angles = getattr(model, "rod_angles", None)
    if angles is None or not getattr(model, "rolls", False):
        name = getattr(model, "name", type(model).__name__)
        raise ParameterError("model", name, "a rolling barrel (barrel1, barrel2, or a Barrel with other rod angles)")
    return tuple(float(a) for a in angles)


def ball_inertia(params: dict[str, float], options) -> float:
    """i = (2/5) m r², the spin inertia of one ball's drawn sphere."""
    return 0.4 * params["m"] * options.ball_radius**2


def barrel_axis_inertia(model, params: dict[str, float], options) -> float:
    """I_B − K i: what the barrel body itself must carry about its axis."""
    inertia = params["inertia_factor"] * params["M"] * params["R"] ** 2 - len(rod_angles(model)) * ball_inertia(
        params, options)
    if inertia < MIN_INERTIA:
        need = (len(rod_angles(model)) * ball_inertia(params, options) + MIN_INERTIA) / (params["M"] * params["R"] ** 2)
        raise ParameterError("inertia_factor", params["inertia_factor"],
                             f">= {need:.3g} in the MuJoCo model (its balls' drawn spheres, radius "
                             f"{options.ball_radius:g} m, already carry that much of the barrel's inertia)")
    return inertia


def resting_depth(options, g: float) -> float:
    """How deep MuJoCo's soft contact lets a body at rest sink into the ground (m).

    MuJoCo's constraint keeps a_1 + d (b v + k r) = (1 − d) a_0 (a_0, a_1: the
    acceleration along the normal without and with the contact, r the overlap,
    v its rate) with k = 1 / (d_max τ ζ)² (τ = timeconst, ζ = dampratio) and
    d = d_min at r = 0. At rest a_1 = v = 0 and a_0 = −g, so

        r = (1 − d_min) g (d_max τ ζ)² / d_min,

    whatever the mass: starting there, the contact holds the barrel from the first step."""
    d_min, d_max, _ = options.impedance
    return (1.0 - d_min) * g * (d_max * options.contact_timeconst * options.dampratio) ** 2 / d_min


def _num(value: float) -> str:
    return repr(float(value))


def _vec(*values: float) -> str:
    return " ".join(_num(v) for v in values)


def barrel_mjcf(model, params, options) -> str:
    """The MJCF text of the barrel `model` (a `Barrel`) with `params` (scalars) and `options`."""
    options = options.validate()
    p = scalar_params(params.validate())
    angles = rod_angles(model)
    R, m = p["R"], p["m"]
    if options.ball_radius >= R:
        raise ParameterError("ball_radius", options.ball_radius, f"< R = {R:g} m")
    i_axis = barrel_axis_inertia(model, p, options)
    i_ball = ball_inertia(p, options)
    I_B = p["inertia_factor"] * p["M"] * R**2
    stiff = f'solref="{_vec(options.contact_timeconst, options.dampratio)}" solimp="{_vec(*options.impedance)}"'
    mu = options.friction

    balls, rods, actuators = [], [], []
    for k, alpha in enumerate(angles, start=1):
        c, s = math.cos(alpha), math.sin(alpha)
        rods.append(f'      <geom name="rod{k}" type="capsule" fromto="{_vec(-R * c, 0, -R * s, R * c, 0, R * s)}" '
                    f'size="{_num(0.01 * R)}" rgba="0.3 0.3 0.3 1"/>')
        balls.append(
            f'      <body name="ball{k}">\n'
            f'        <joint name="ball{k}" type="slide" axis="{_vec(c, 0, s)}" limited="true" '
            f'range="{_vec(-R, R)}" solreflimit="{_vec(options.contact_timeconst, options.dampratio)}" '
            f'solimplimit="{_vec(*options.impedance)}"/>\n'
            f'        <inertial pos="0 0 0" mass="{_num(m)}" diaginertia="{_vec(i_ball, i_ball, i_ball)}"/>\n'
            f'        <geom name="ball{k}" type="sphere" size="{_num(options.ball_radius)}" rgba="0.8 0.2 0.1 1"/>\n'
            f'      </body>')
        actuators.append(f'    <motor name="drive{k}" joint="ball{k}" gear="1" ctrllimited="false"/>')
        actuators.append(f'    <general name="neuron{k}" joint="ball{k}" dyntype="integrator" gaintype="fixed" '
                         f'gainprm="0" biastype="none" ctrllimited="false" actlimited="false"/>')

    return f"""<mujoco model="{model.name}">
  <compiler inertiafromgeom="false" angle="radian"/>
  <option timestep="{_num(options.timestep)}" integrator="{options.integrator}" cone="{options.cone}"
          noslip_iterations="{options.noslip_iterations}" gravity="{_vec(0, 0, -p['g'])}"/>
  <default>
    <geom contype="0" conaffinity="0"/>
  </default>
  <worldbody>
    <geom name="ground" type="plane" size="0 0 1" rgba="0.85 0.85 0.8 1"/>
    <body name="barrel" pos="{_vec(0, 0, R)}">
      <joint name="barrel_x" type="slide" axis="1 0 0"/>
      <joint name="barrel_z" type="slide" axis="0 0 1"/>
      <joint name="barrel_phi" type="hinge" axis="0 -1 0" damping="{_num(p['psi'])}"/>
      <inertial pos="0 0 0" mass="{_num(p['M'])}" diaginertia="{_vec(I_B, i_axis, I_B)}"/>
      <geom name="shell" type="cylinder" size="{_vec(R, options.barrel_length / 2)}" zaxis="0 1 0"
            rgba="0.6 0.7 0.9 0.4"/>
{chr(10).join(rods)}
{chr(10).join(balls)}
    </body>
  </worldbody>
  <contact>
    <pair geom1="ground" geom2="shell" condim="3" friction="{_vec(mu, mu, 0, 0, 0)}" {stiff}/>
  </contact>
  <actuator>
{chr(10).join(actuators)}
  </actuator>
</mujoco>
"""
