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
adds K i φ'²/2 back: the kinetic energy is exactly the reduced model's T.

With `RigidOptions.solid_balls` the sphere is the ball's own extent: the
barrel body carries I_B, so the balls' spin adds K i to it. A sphere on a
slide joint turns with the barrel (angular velocity φ' about the axis, none
relative to its rod), so its kinetic energy is m |v_centre|²/2 + i φ'²/2:
the point ball's plus i φ'²/2, with the same centre of mass and so the same
potential energy. The barrel with solid balls is the reduced model's with
I_B + K i (`equivalent_params`), as long as no sphere reaches the barrel's
wall: its centre then stops at ±(R − r), where the point ball stops at ±R. The
rods are geoms of the barrel body without mass: massless, as in the reduced
model. About the other two axes the barrel's inertia (I_B) is never used: the
joints allow no turn about them.

With `RigidOptions.rod_mass` > 0 each rod is also a body of its own, fixed to
the barrel (no joint): a uniform solid cylinder of mass m_rod, length 2R and
the drawn rod's radius r_rod = 0.01 R along the rod, centred on the axis. It
adds m_rod to the barrel's mass and m_rod (R²/3 + r_rod²/4) to its inertia
about the axis (`rod_axis_inertia`), and as its centre is on the axis it
changes nothing else: the barrel with such rods is the reduced model's with
M and I_B increased by those sums (`equivalent_params`). At 0 no rod body is
written: the model is the one without the option.

Each ball is a body of mass m on a slide joint `ball{k}` along rod k through
the axis, x_k its position, with end stops at x_k = ±R (±(R − r) for solid
balls; a joint limit as stiff as the contact). Two actuators act on it: `drive{k}`, a motor whose control is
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
    """i = (2/5) m r², the spin inertia of one ball's sphere (drawn, or solid with `solid_balls`)."""
    return 0.4 * params["m"] * options.ball_radius**2


def barrel_axis_inertia(model, params: dict[str, float], options) -> float:
    """I_B − K i: what the barrel body itself must carry about its axis (I_B with `solid_balls`, whose inertia
    is added to the barrel's)."""
    carried = 0.0 if options.solid_balls else len(rod_angles(model)) * ball_inertia(params, options)
    inertia = params["inertia_factor"] * params["M"] * params["R"] ** 2 - carried
    if inertia < MIN_INERTIA:
        need = (carried + MIN_INERTIA) / (params["M"] * params["R"] ** 2)
        why = ("a body with joints must have some inertia" if options.solid_balls else
               f"its balls' drawn spheres, radius {options.ball_radius:g} m, already carry that much of the "
               "barrel's inertia")
        raise ParameterError("inertia_factor", params["inertia_factor"], f">= {need:.3g} in the MuJoCo model ({why})")
    return inertia


#: the radius of the drawn rods, and of the rods' bodies where they have mass, as a fraction of R
ROD_RADIUS = 0.01


def rod_axis_inertia(params: dict[str, float], options) -> float:
    """One rod's inertia about the barrel's axis: a solid cylinder of mass `rod_mass`, length 2R and radius
    r_rod = `ROD_RADIUS` R about a diameter through its centre, m_rod ((2R)²/12 + r_rod²/4)."""
    R = params["R"]
    return options.rod_mass * ((2 * R) ** 2 / 12 + (ROD_RADIUS * R) ** 2 / 4)


def ball_stop(params: dict[str, float], options) -> float:
    """Where a ball's centre stops on its rod: R for a point ball, R − r for a solid ball of radius r (its
    sphere then touches the barrel's wall)."""
    return params["R"] - options.ball_radius if options.solid_balls else params["R"]


def equivalent_params(model, params, options):
    """The reduced model's parameters that describe the MuJoCo barrel with `options.rod_mass` and
    `options.solid_balls`: M + K m_rod and inertia_factor = (I_B + K I_rod + K i) / ((M + K m_rod) R²), with
    i = (2/5) m r² where the balls are solid, else 0 (the rods' centres are on the axis, so they only add mass
    and inertia to the barrel; a solid ball adds its spin inertia, module docstring). `params` itself where
    neither is set; array fields stay arrays (a batch of reduced barrels)."""
    if options.rod_mass == 0 and not options.solid_balls:
        return params
    K = len(rod_angles(model))
    M, R = np.asarray(params.M, dtype=float), np.asarray(params.R, dtype=float)
    mass = M + K * options.rod_mass
    inertia = np.asarray(params.inertia_factor, dtype=float) * M * R**2 + K * rod_axis_inertia({"R": R}, options)
    if options.solid_balls:
        inertia = inertia + K * ball_inertia({"m": np.asarray(params.m, dtype=float)}, options)
    return params.replace(M=mass, inertia_factor=inertia / (mass * R**2))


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
    if options.solid_balls and 2 * options.ball_radius > options.barrel_length:
        raise ParameterError("ball_radius", options.ball_radius,
                             f"<= barrel_length / 2 = {options.barrel_length / 2:g} m for solid balls (the sphere "
                             "must fit inside the barrel along its axis)")
    stop = ball_stop(p, options)
    i_axis = barrel_axis_inertia(model, p, options)
    i_ball = ball_inertia(p, options)
    I_B = p["inertia_factor"] * p["M"] * R**2
    stiff = f'solref="{_vec(options.contact_timeconst, options.dampratio)}" solimp="{_vec(*options.impedance)}"'
    mu = options.friction

    balls, rods, rod_bodies, actuators = [], [], [], []
    for k, alpha in enumerate(angles, start=1):
        c, s = math.cos(alpha), math.sin(alpha)
        rods.append(f'      <geom name="rod{k}" type="capsule" fromto="{_vec(-R * c, 0, -R * s, R * c, 0, R * s)}" '
                    f'size="{_num(ROD_RADIUS * R)}" rgba="0.3 0.3 0.3 1"/>')
        if options.rod_mass > 0:  # its body's z axis along the rod: about z the cylinder's m r²/2
            along = options.rod_mass * (ROD_RADIUS * R) ** 2 / 2
            across = rod_axis_inertia(p, options)
            rod_bodies.append(f'      <body name="rod{k}" zaxis="{_vec(c, 0, s)}">\n'
                              f'        <inertial pos="0 0 0" mass="{_num(options.rod_mass)}" '
                              f'diaginertia="{_vec(across, across, along)}"/>\n'
                              f'      </body>')
        balls.append(
            f'      <body name="ball{k}">\n'
            f'        <joint name="ball{k}" type="slide" axis="{_vec(c, 0, s)}" limited="true" '
            f'range="{_vec(-stop, stop)}" solreflimit="{_vec(options.contact_timeconst, options.dampratio)}" '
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
{chr(10).join(balls + rod_bodies)}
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
