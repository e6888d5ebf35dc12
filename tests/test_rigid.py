"""The barrel in MuJoCo (phasejax.rigid) against the reduced model it stands beside.

The references are independent of MuJoCo: the reduced ODE (its vector field,
and trajectories by phasejax's adaptive solver at tolerance 1e-10), the
certified cycles' ⟨v_b⟩ (`phasejax cycle`), energy conservation, the
ground's force from Newton's law on the reduced model, and the axis's travel.
Why each tolerance is what it is: docs/rigid.md, "Validation".
"""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

import phasejax
from phasejax.models import ParameterError, get_model

NEEDS_MUJOCO = "phasejax.rigid needs MuJoCo: pip install 'phasejax[rigid]'"


def _mujoco():
    return pytest.importorskip("mujoco", reason=NEEDS_MUJOCO)


#: states on the certified cycles of the one-rod barrel at a = 1.9, ε = 0.25 (`phasejax attractors
#: --a 1.9 --eps 0.25 --json`), their periods and ⟨v_b⟩ (`phasejax cycle`)
MODES = {
    "1:1": ([2.827460309594275, 2.0162488438709314, 0.048863813911905356, 3.1766116135950746,
             -0.06969874865421394], 1.8923508824217845, 3.3203066965776027),
    "1:3": ([4.160390633942435, 1.8625970578966347, 0.2524554022417584, 1.4757524941400826,
             0.0030595025977591395], 3.1758623603310476, 1.9784186448573402),
    "0:1": ([4.71238898038469, 0.0, 0.11030537698722792, 2.390659930284386, 0.015720628470162624],
            1.155557850260864, 0.0),
}
#: the two-rod barrel's 1:3 at a = 1.9, ε = 0.5 (docs/figures/modes.json)
TWO_ROD_1TO3 = [1.300945, 2.081016, -5e-06, 3.270546, -0.094929, 0.524047, 1.095392, -0.055727]


def reduced_trajectory(model, params, y0, t1, save_dt=0.01):
    """Times (n,) and states (..., n, dim) from y0 (..., dim) by tsit5 at tolerance 1e-10."""
    solver = phasejax.Solver(method="tsit5", rtol=1e-10, atol=1e-10)
    result = phasejax.integrate(model, params, np.asarray(y0), t1, window=t1, save_dt=save_dt, solver=solver)
    return np.asarray(result.window_t), np.asarray(result.window)


# -- without MuJoCo ----------------------------------------------------------------------------

HIDE_MUJOCO = """
import sys
class NoMuJoCo:
    def find_spec(self, name, path=None, target=None):
        if name == "mujoco" or name.startswith("mujoco."):
            raise ModuleNotFoundError("No module named 'mujoco'")
sys.meta_path.insert(0, NoMuJoCo())
"""


def test_phasejax_works_without_mujoco_and_the_command_says_what_to_install():
    script = HIDE_MUJOCO + """
import phasejax, phasejax.rigid
from phasejax.rigid import RigidOptions, barrel_mjcf, required_friction, mujoco_available
from phasejax.models import get_model
model = get_model("barrel1")
assert not mujoco_available()
assert "<mujoco" in barrel_mjcf(model, model.default_params(), RigidOptions())
try:
    phasejax.rigid.RigidBarrel
except ImportError as err:
    print("IMPORT", err)
from phasejax.cli import main
try:
    main(["rigid", "--model", "barrel1", "--y0", "0,4,0,0,0", "--t1", "1"])
except SystemExit as err:
    print("EXIT", err.code)
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert f"IMPORT {NEEDS_MUJOCO.replace('phasejax.rigid', 'phasejax rigid')}" in done.stdout, done.stderr
    assert "EXIT 2" in done.stdout, done.stderr
    assert done.stderr == "phasejax: error: phasejax rigid needs MuJoCo: pip install 'phasejax[rigid]'\n"


@pytest.mark.parametrize("change,field", [
    ({"friction": 0.0}, "friction"), ({"timestep": -1e-3}, "timestep"), ({"timeconst": 1e-3}, "timeconst"),
    ({"impedance": (0.9, 1.0, 0.001)}, "impedance"), ({"cone": "round"}, "cone"),
    ({"integrator": "leapfrog"}, "integrator"), ({"noslip_iterations": -1}, "noslip_iterations"),
    ({"rod_mass": -0.1}, "rod_mass"), ({"rod_mass": math.nan}, "rod_mass"), ({"rod_mass": "0.2"}, "rod_mass"),
    ({"solid_balls": "yes"}, "solid_balls"), ({"solid_balls": True, "ball_radius": 0.25}, "ball_radius"),
    ({"solid_balls": True, "ball_radius": 1.0}, "ball_radius"),
])
def test_bad_options_are_refused_naming_the_field(change, field):
    from phasejax.rigid import RigidOptions, barrel_mjcf

    model = get_model("barrel1")
    with pytest.raises(ParameterError) as err:
        barrel_mjcf(model, model.default_params(), RigidOptions(**change))
    assert err.value.field == field and f"{field} = " in str(err.value)


def test_what_the_mujoco_model_cannot_be_is_refused():
    from phasejax.rigid import RigidOptions, barrel_mjcf

    barrel = get_model("barrel1")
    with pytest.raises(ParameterError, match="model = 'fixed_rod' is not allowed: model must be a rolling barrel"):
        barrel_mjcf(get_model("fixed_rod"), get_model("fixed_rod").default_params(), RigidOptions())
    with pytest.raises(ParameterError, match="a = .* one number"):
        barrel_mjcf(barrel, barrel.default_params().replace(a=np.array([1.0, 2.0])), RigidOptions())
    # the balls' drawn spheres carry 2 (2/5) m r² of the barrel's inertia: less is refused
    with pytest.raises(ParameterError, match="inertia_factor = 0.0 is not allowed: inertia_factor must be >= 0.001"):
        barrel_mjcf(barrel, barrel.default_params().replace(inertia_factor=0.0), RigidOptions())


def test_ground_force_at_rest_is_its_closed_form():
    """The barrel at rest with the rod horizontal (φ = 0) and the ball held at x with b = x (so the neuron
    sits at y = ½, its target at the axis, and the actuator pulls with −m Ω² x): by docs/model.md's
    closed form φ'' = (r_φ + c r_x / m) / (A − c² / m), x'' = (r_x + c φ'') / m with r_φ = −m g x,
    r_x = −m Ω² x, c = m R, A = (1 + f) M R² + m (R² + x²); the ball's height does not change yet, so
    N = (M + m) g + m x φ'' and F_t = −(M + m) R φ'' + m x''."""
    from phasejax.rigid import ground_reaction

    model = get_model("barrel1")
    params = model.default_params()
    x = 0.3
    normal, tangential = ground_reaction(model, params, np.array([[0.0, 0.0, x, 0.0, x]]))
    m, M, R, g = params.m, params.M, params.R, params.g
    force = -m * params.omega2 * x
    A = (1 + params.inertia_factor) * M * R**2 + m * (R**2 + x**2)
    c = m * R
    ddphi = (-m * g * x + c * force / m) / (A - c * c / m)
    ddx = (force + c * ddphi) / m
    assert normal[0] == pytest.approx((M + m) * g + m * x * ddphi, rel=1e-12)
    assert tangential[0] == pytest.approx(-(M + m) * R * ddphi + m * ddx, rel=1e-12)


# -- with MuJoCo ---------------------------------------------------------------------------------

@pytest.mark.parametrize("rod_angles", [(0.0,), (0.0, math.pi / 2), (0.0, math.pi / 3, 2 * math.pi / 3)],
                         ids=["one rod", "two rods", "three rods"])
def test_the_mujoco_model_has_the_reduced_equations_of_motion(rod_angles):
    """Restricted to rolling without slip (X' = −R φ', Z' = 0), MuJoCo's dynamics are the reduced
    model's: J^T M J q'' = J^T f with MuJoCo's mass matrix M and its forces f (gravity, Coriolis,
    centrifugal, the hinge's damping, the actuator), J the rolling map (φ', x') ↦ qvel. Exact up to
    rounding at random states, and the thresholds' rate (MuJoCo's act_dot) is db/dt."""
    mujoco = _mujoco()
    import jax.numpy as jnp

    from phasejax.models import Barrel
    from phasejax.rigid import RigidBarrel

    model = Barrel(rod_angles=rod_angles)
    params = model.default_params()
    barrel = RigidBarrel(model, params)
    data, mj_model, smap = barrel.data, barrel.mj_model, barrel.map
    nv, K = mj_model.nv, model.n_rods
    J = np.zeros((nv, 1 + K))
    J[smap.x_vel, 0], J[smap.phi_vel, 0] = -params.R, 1.0
    for k, dof in enumerate(smap.ball_vel):
        J[dof, 1 + k] = 1.0
    rng = np.random.default_rng(7)
    scale = np.r_[3.0, 4.0, [0.8, 2.0, 0.5] * K]
    for y in rng.uniform(-1, 1, (10, model.dim)) * scale:
        barrel.set_state(y)
        mass = np.zeros((nv, nv))
        for i in range(nv):  # M e_i, column by column (mj_fullM's arguments differ between MuJoCo 3 and 4)
            unit, column = np.zeros(nv), np.zeros(nv)
            unit[i] = 1.0
            mujoco.mj_mulM(mj_model, data, column, unit)
            mass[:, i] = column
        accelerations = np.linalg.solve(J.T @ mass @ J, J.T @ data.qfrc_smooth)
        rates = np.asarray(model.vector_field(0.0, jnp.asarray(y), params))
        np.testing.assert_allclose(accelerations, [rates[1]] + [rates[3 + 3 * k] for k in range(K)], atol=1e-10)
        np.testing.assert_allclose([data.act_dot[i] for i in smap.threshold], rates[4::3], atol=1e-12)


def _rolling_mass_matrix(barrel):
    """J^T M J at the barrel's current state: MuJoCo's mass matrix restricted to rolling without slip,
    J the rolling map (φ', x_k') ↦ qvel (X' = −R φ')."""
    mujoco = _mujoco()
    data, mj_model, smap = barrel.data, barrel.mj_model, barrel.map
    nv = mj_model.nv
    J = np.zeros((nv, 1 + barrel.n_rods))
    J[smap.x_vel, 0], J[smap.phi_vel, 0] = -barrel.params["R"], 1.0
    for k, dof in enumerate(smap.ball_vel):
        J[dof, 1 + k] = 1.0
    mass = np.zeros((nv, nv))
    for i in range(nv):
        unit, column = np.zeros(nv), np.zeros(nv)
        unit[i] = 1.0
        mujoco.mj_mulM(mj_model, data, column, unit)
        mass[:, i] = column
    return J.T @ mass @ J


@pytest.mark.parametrize("rod_angles", [(0.0,), (0.0, math.pi / 2)], ids=["one rod", "two rods"])
def test_a_rods_mass_adds_its_inertia_about_the_contact_line_by_the_parallel_axis_rule(rod_angles):
    """A rod of mass m_r (a uniform cylinder of length 2R and radius r = R/100 through the axis) adds,
    per rod, m_r to the barrel's mass and, rolling, m_r ((2R)²/12 + r²/4) + m_r R² to its inertia about
    the contact line (the parallel-axis rule: the rod's centre is on the axis, R above the ground);
    nothing to the balls' rows of the mass matrix."""
    _mujoco()
    from phasejax.models import Barrel
    from phasejax.rigid import RigidBarrel, RigidOptions

    model = Barrel(rod_angles=rod_angles)
    params = model.default_params()
    R, K, rod_mass = params.R, len(rod_angles), 0.2
    y = np.r_[0.7, 1.3, [0.31, -0.4, 0.05] * K]
    light, heavy = (RigidBarrel(model, params, RigidOptions(rod_mass=m)) for m in (0.0, rod_mass))
    for barrel in (light, heavy):
        barrel.set_state(y)
    difference = _rolling_mass_matrix(heavy) - _rolling_mass_matrix(light)
    expected = np.zeros_like(difference)
    expected[0, 0] = K * rod_mass * ((2 * R) ** 2 / 12 + (R / 100) ** 2 / 4 + R**2)
    np.testing.assert_allclose(difference, expected, atol=1e-12)
    barrel_id = heavy.mj_model.body("barrel").id
    assert heavy.mj_model.body_subtreemass[barrel_id] - light.mj_model.body_subtreemass[barrel_id] == (
        pytest.approx(K * rod_mass, rel=1e-12))


def test_massless_rods_are_the_model_without_rod_bodies_and_a_rods_mass_is_a_heavier_barrel():
    """rod_mass = 0 writes no rod body; rods of a vanishing mass (1e-12 kg, bodies written) follow the same
    trajectory to round-off; rods of 0.2 kg follow the massless model with M and inertia_factor as
    `equivalent_params` gives them (0.2 kg added to M, the rod's inertia to I_B), 2 s from a rolling start."""
    _mujoco()
    from phasejax.rigid import RigidBarrel, RigidOptions, equivalent_params

    model = get_model("barrel1")
    params = model.default_params()
    y0 = [0.0, 4.0, 0.0, 0.0, 0.0]
    massless = RigidBarrel(model, params, RigidOptions(rod_mass=0.0))
    assert '<body name="rod1"' not in massless.xml
    assert '<body name="rod1"' in RigidBarrel(model, params, RigidOptions(rod_mass=1e-12)).xml

    def states(barrel):
        return barrel.run(y0, 2.0, save_dt=0.01).window

    today = states(massless)
    np.testing.assert_allclose(states(RigidBarrel(model, params, RigidOptions(rod_mass=1e-12))), today,
                               rtol=0, atol=1e-9)
    heavy = RigidOptions(rod_mass=0.2)
    matched = equivalent_params(model, params, heavy)
    R = params.R
    assert matched.M == pytest.approx(params.M + 0.2)
    assert matched.inertia_factor * matched.M * R**2 == pytest.approx(
        params.inertia_factor * params.M * R**2 + 0.2 * ((2 * R) ** 2 / 12 + (R / 100) ** 2 / 4))
    with_rod = states(RigidBarrel(model, params, heavy))
    np.testing.assert_allclose(with_rod, states(RigidBarrel(model, matched)), rtol=0, atol=1e-8)
    assert np.max(np.abs(with_rod - today)) > 1e-2  # and the rod's mass does change the motion


@pytest.mark.parametrize("rod_angles", [(0.0,), (0.0, math.pi / 2)], ids=["one rod", "two rods"])
def test_a_solid_ball_adds_its_spheres_inertia_about_the_axis_and_stops_where_the_sphere_meets_the_wall(
        rod_angles):
    """A solid ball of radius r slides on its rod and turns with the barrel: against point balls it adds, per
    ball, its sphere's (2/5) m r² to the φ row of the rolling mass matrix (the spin it shares with the barrel)
    and nothing to the balls' rows; its joint stops at ±(R − r)."""
    _mujoco()
    from phasejax.models import Barrel
    from phasejax.rigid import RigidBarrel, RigidOptions

    model = Barrel(rod_angles=rod_angles)
    params = model.default_params()
    R, K, m, r = params.R, len(rod_angles), params.m, 0.1
    y = np.r_[0.7, 1.3, [0.31, -0.4, 0.05] * K]
    point, solid = (RigidBarrel(model, params, options)
                    for options in (RigidOptions(), RigidOptions(ball_radius=r, solid_balls=True)))
    for barrel in (point, solid):
        barrel.set_state(y)
    difference = _rolling_mass_matrix(solid) - _rolling_mass_matrix(point)
    expected = np.zeros_like(difference)
    expected[0, 0] = K * 0.4 * m * r**2
    np.testing.assert_allclose(difference, expected, atol=1e-12)
    for k in range(1, K + 1):
        np.testing.assert_allclose(solid.mj_model.joint(f"ball{k}").range, [-(R - r), R - r], rtol=1e-15)
        np.testing.assert_allclose(point.mj_model.joint(f"ball{k}").range, [-R, R], rtol=1e-15)


def test_solid_balls_are_the_reduced_barrel_with_their_spin_inertia_added():
    """Solid balls of radius 0.1 m follow, 2 s from a rolling start, the point-ball MuJoCo model with
    `equivalent_params` (M unchanged, I_B + (2/5) m r²), and not the point-ball barrel itself."""
    _mujoco()
    from phasejax.rigid import RigidBarrel, RigidOptions, equivalent_params

    model = get_model("barrel1")
    params = model.default_params()
    y0 = [0.0, 4.0, 0.0, 0.0, 0.0]
    solid = RigidOptions(ball_radius=0.1, solid_balls=True)
    matched = equivalent_params(model, params, solid)
    R = params.R
    assert matched.M == params.M
    assert matched.inertia_factor * matched.M * R**2 == pytest.approx(
        params.inertia_factor * params.M * R**2 + 0.4 * params.m * 0.1**2, rel=1e-14)
    assert equivalent_params(model, params, RigidOptions(ball_radius=0.1)) is params  # drawn only: point balls

    def run(barrel):
        result = barrel.run(y0, 2.0, save_dt=0.01)
        assert result.end_stop_time == 0
        return result.window

    with_extent = run(RigidBarrel(model, params, solid))
    np.testing.assert_allclose(with_extent, run(RigidBarrel(model, matched)), rtol=0, atol=1e-8)
    assert np.max(np.abs(with_extent - run(RigidBarrel(model, params)))) > 1e-3  # the extent changes the motion


def test_states_map_both_ways_with_the_sign_conventions_of_the_reduced_model():
    _mujoco()
    from phasejax.rigid import RigidBarrel

    model = get_model("barrel2")
    barrel = RigidBarrel(model, model.default_params().replace(R=0.7))
    y = np.array([0.4, 2.5, 0.1, -0.3, 0.05, -0.2, 0.6, -0.01])
    barrel.set_state(y)
    np.testing.assert_array_equal(barrel.state(), y)
    X, Z, dX, dZ = barrel.map.axis(barrel.data)
    assert (X, dX, dZ) == (-0.7 * 0.4, -0.7 * 2.5, 0.0)  # X = −Rφ: rolling with φ' > 0 moves the axis to −x
    assert -1e-6 < Z < 0  # resting in the soft ground
    # ball k at the axis + x_k (cos θ_k, sin θ_k) in the (x, z) plane, θ_k = φ + α_k
    for k, alpha in enumerate(model.rod_angles):
        ball = barrel.data.xpos[barrel.mj_model.body(f"ball{k + 1}").id]
        theta, x_k = y[0] + alpha, y[2 + 3 * k]
        np.testing.assert_allclose(ball, [X + x_k * math.cos(theta), 0.0, 0.7 + Z + x_k * math.sin(theta)],
                                   atol=1e-12)


@pytest.fixture(scope="module")
def one_rod_reference():
    """From the rolling start (0, 4, 0, 0, 0) and from the 1:1 cycle, 20 s each (one compiled solve)."""
    model = get_model("barrel1")
    t, states = reduced_trajectory(model, model.default_params(), [[0.0, 4.0, 0.0, 0.0, 0.0], MODES["1:1"][0]], 20.0)
    return (t, states[0]), (t, states[1])


@pytest.fixture(scope="module")
def two_rod_reference():
    model = get_model("barrel2")
    return reduced_trajectory(model, model.default_params().replace(eps=0.5), TWO_ROD_1TO3, 10.0)


@pytest.mark.parametrize("name", ["barrel1", "barrel2"])
def test_trajectory_follows_the_reduced_ode(name, one_rod_reference, two_rod_reference):
    """From the same state, 20 s (one rod, from rolling start 0,4,0,0,0) and 10 s (two rods, on their
    1:3 at ε = 0.5): within 1e-3 in every coordinate. Measured: 1.8e-4 (one rod) and 3.2e-5 (two rods),
    both in a ball's speed. The soft contact sets it: with its time constant halved the difference halves,
    with MuJoCo's noslip pass it is 7 times smaller (scripts/rigid_validation.py)."""
    _mujoco()
    from phasejax.rigid import RigidBarrel

    model = get_model(name)
    if name == "barrel1":
        params, y0, (t, reference) = model.default_params(), [0.0, 4.0, 0.0, 0.0, 0.0], one_rod_reference[0]
    else:
        params, y0, (t, reference) = model.default_params().replace(eps=0.5), TWO_ROD_1TO3, two_rod_reference
    result = RigidBarrel(model, params).run(y0, t[-1], save_dt=0.01)
    np.testing.assert_allclose(result.window_t, t, atol=1e-9)
    difference = np.max(np.abs(result.window - reference), axis=0)
    assert np.all(difference < 1e-3), difference
    assert result.status == "ok" and result.airborne_time == 0 and result.end_stop_time == 0


@pytest.mark.parametrize("label", list(MODES))
def test_the_modes_at_the_papers_point_keep_their_mean_velocity(label):
    """Started on each certified cycle of the reduced model at (1.9, 0.25), the MuJoCo barrel stays on
    it: ⟨v_b⟩ over whole periods (about 19 s) within 2e-4 m/s of the cycle's (measured: 3.7e-5 m/s for
    the 1:1, 5e-6 for the 1:3, 0 for the resting 0:1), and the axis travels as far as R φ turns:
    rolling without slipping, the slip 1e-4 m/s at most (measured 1.7e-5)."""
    _mujoco()
    from phasejax.rigid import RigidBarrel

    model = get_model("barrel1")
    y0, period, mean_velocity = MODES[label]
    periods = math.floor(19.0 / period)
    result = RigidBarrel(model, model.default_params()).run(y0, periods * period + 0.5, window=periods * period,
                                                             save_dt=1e-3)
    assert result.mean_velocity(1.0) == pytest.approx(mean_velocity, abs=2e-4)
    assert result.mean_axis_velocity() == pytest.approx(result.mean_velocity(1.0), abs=1e-5)
    assert result.slip.max < 1e-4


ROLLING_CYLINDER = """<mujoco><compiler inertiafromgeom="false"/>
<option timestep="0.001" integrator="RK4" cone="elliptic"/>
<default><geom contype="0" conaffinity="0"/></default>
<worldbody><geom name="ground" type="plane" size="0 0 1"/>
<body pos="0 0 1"><joint type="slide" axis="1 0 0"/><joint type="slide" axis="0 0 1"/>
<joint type="hinge" axis="0 -1 0"/><inertial pos="0 0 0" mass="1" diaginertia="0.5 0.5 0.5"/>
<geom name="shell" type="cylinder" size="1 0.2" zaxis="0 1 0"/></body></worldbody>
<contact><pair geom1="ground" geom2="shell" condim="6" friction="2 2 0 0.01 0.01" solref="0.002 1"
 solimp="0.99 0.999 0.001"/></contact></mujoco>"""


def test_mujocos_own_rolling_friction_is_dry_so_the_hinge_damping_stands_for_psi():
    """MuJoCo's rolling friction (condim 6, coefficient μ_r) brakes a rolling cylinder (M = 1 kg, R = 1 m,
    I = ½ M R²) by the constant torque μ_r N: φ' falls linearly at μ_r M g / (I + M R²) = 0.0654 rad/s²,
    whatever φ'. The reduced model's −Ψ φ' is viscous, so the MJCF uses the hinge's damping instead."""
    mujoco = _mujoco()
    model = mujoco.MjModel.from_xml_string(ROLLING_CYLINDER)
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = [0.0, -4e-7, 0.0], [-4.0, 0.0, 4.0]
    speeds = []
    for _ in range(4):
        for _ in range(2000):
            mujoco.mj_step(model, data)
        speeds.append(data.qvel[2])
    decelerations = -np.diff([4.0] + speeds) / 2.0
    np.testing.assert_allclose(decelerations, 0.01 * 9.81 / 1.5, rtol=2e-3)  # viscous: falling with φ'


def _energy_record(barrel, y0, steps):
    """E(t) − E(0) and the work W(t) the constraints (contact, end stops) did, ∫ qfrc_constraint · qvel dt
    by the trapezoid rule over the steps."""
    import mujoco

    from phasejax.rigid.controller import installed

    barrel.set_state(y0)
    data, dt = barrel.data, barrel.options.timestep
    start, work, power = barrel.energy(), 0.0, float(data.qfrc_constraint @ data.qvel)
    changes, works = [], []
    with installed(barrel.controller):
        for _ in range(steps):
            mujoco.mj_step(barrel.mj_model, data)
            mujoco.mj_forward(barrel.mj_model, data)
            now = float(data.qfrc_constraint @ data.qvel)
            work, power = work + 0.5 * (power + now) * dt, now
            changes.append(barrel.energy() - start)
            works.append(work)
    return np.array(changes), np.array(works)


@pytest.mark.parametrize("name,y0", [("barrel1", [0.3, 2.0, 0.2, 0.5, 0.0]),
                                     ("barrel2", [0.3, 2.0, 0.2, 0.5, 0.0, -0.1, 0.3, 0.05])])
def test_energy_is_conserved_but_for_what_the_contact_dissipates(name, y0):
    """Ψ = Γ = ε = 0: the actuator is a conservative spring (docs/model.md, "Energy"). Over 10 s
    E = T + V + Σ m U changes by 1e-4–3e-4 J (measured 8.6e-5 and 2.7e-4 J, against a kinetic energy
    swinging by tens of J); the constraints' work accounts for it to 1e-6 J (measured 9e-8 J): the rest
    is RK4's error. MuJoCo's E and the reduced model's differ by (M + K m) g (R − depth): MuJoCo's
    heights are above the ground, the reduced model's above the axis."""
    _mujoco()
    import jax.numpy as jnp

    from phasejax.rigid import RigidBarrel
    from phasejax.rigid.mjcf import resting_depth

    model = get_model(name)
    params = model.default_params().replace(psi=0.0, gamma=0.0, eps=0.0)
    barrel = RigidBarrel(model, params)
    barrel.set_state(y0)
    offset = (params.M + model.n_rods * params.m) * params.g * (params.R - resting_depth(barrel.options, params.g))
    assert barrel.energy() == pytest.approx(float(model.energy(jnp.asarray(y0), params)) + offset, abs=1e-9)
    changes, works = _energy_record(barrel, y0, 10_000)
    assert 1e-6 < np.max(np.abs(changes)) < 1e-3
    assert np.max(np.abs(changes - works)) < 1e-6


def test_energy_with_the_actuator_off_until_a_ball_reaches_its_rods_end():
    """No actuator force, Ψ = 0: the balls slide freely along their rods until the first reaches an end
    stop (at 0.495 s from this state). T + V falls by 5.6e-5 J in 0.48 s (the friction force, 14 N,
    times the soft contact's creep, 1e-5 m/s); the contact's work accounts for it to 1e-6 J (measured
    1.4e-7 J)."""
    _mujoco()
    from phasejax.rigid import RigidBarrel

    model = get_model("barrel2")
    barrel = RigidBarrel(model, model.default_params().replace(psi=0.0), drive=False)
    changes, works = _energy_record(barrel, [0.3, 2.0, 0.2, 0.5, 0.0, -0.1, 0.3, 0.05], 480)
    assert np.max(np.abs(barrel.state()[[2, 5]])) < model.default_params().R
    assert 1e-6 < np.max(np.abs(changes)) < 1e-4
    assert np.max(np.abs(changes - works)) < 1e-6


def test_ground_force_in_mujoco_is_newtons_law_on_the_reduced_model():
    """Along the 1:1 mode, MuJoCo's contact force (summed over the contact points) against the
    reduced model's N and F_t (`ground_reaction`) at the same state: within 0.1 N of N (3.8–27.7 N;
    measured 0.041 N, the soft contact's springing) and 0.01 N of F_t (measured 0.0018 N)."""
    mujoco = _mujoco()
    from phasejax.rigid import RigidBarrel, ground_reaction
    from phasejax.rigid.controller import installed

    model = get_model("barrel1")
    params = model.default_params()
    barrel = RigidBarrel(model, params)
    barrel.set_state(MODES["1:1"][0])
    data, force = barrel.data, np.zeros(6)
    measured, states = [], []
    with installed(barrel.controller):
        for step in range(2000):
            mujoco.mj_step(barrel.mj_model, data)
            if step % 20 == 0:
                mujoco.mj_forward(barrel.mj_model, data)
                total = np.zeros(3)
                for i in range(data.ncon):
                    mujoco.mj_contactForce(barrel.mj_model, data, i, force)
                    total += data.contact.frame[i].reshape(3, 3).T @ force[:3]  # contact frame → world
                measured.append(total)
                states.append(barrel.state())
    normal, tangential = ground_reaction(model, params, np.array(states))
    measured = np.array(measured)
    assert np.ptp(normal) > 20  # the test sees the normal force swing
    np.testing.assert_allclose(measured[:, 2], normal, atol=0.1)
    np.testing.assert_allclose(measured[:, 0], tangential, atol=0.01)


def test_slip_is_measured_where_friction_is_too_low(one_rod_reference):
    """The 1:1 mode needs |F_t|/N up to 1.50 (`required_friction`). With μ = 1.6 it rolls (slip below
    1e-4 m/s); with μ = 0.8 it slips, and the slip record adds up to what the axis gained on the rolling
    angle: ∫ v_c dt = ΔX + R Δφ (0.055 m here). The integral by the trapezoid rule over the steps is
    1.1e-3 of it off (the same for ∫ (X' + R φ') dt: the slip's velocity jumps by up to 0.1 m/s in one
    step at stick–slip transitions), so the tolerance is 2e-3. Slipping, the barrel also leaves the
    ground for moments (by 1e-8 m): there the lowest point's speed X' + (R + Z) φ' stands in."""
    mujoco = _mujoco()
    from phasejax.rigid import RigidBarrel, RigidOptions, required_friction
    from phasejax.rigid.controller import installed

    model = get_model("barrel1")
    params = model.default_params()
    y0, period, _ = MODES["1:1"]
    t, orbit = one_rod_reference[1]
    need, lowest_normal = required_friction(model, params, orbit[t <= period])
    assert need == pytest.approx(1.50, abs=0.01) and lowest_normal > 3.0

    enough = RigidBarrel(model, params, RigidOptions(friction=1.6)).run(y0, 2 * period)
    assert enough.slip.max < 1e-4

    barrel = RigidBarrel(model, params, RigidOptions(friction=0.8))
    barrel.set_state(y0)
    X0, phi0 = barrel.map.axis(barrel.data)[0], y0[0]
    speeds = [barrel.slip()]
    with installed(barrel.controller):
        for _ in range(round(2 * period / barrel.options.timestep)):
            mujoco.mj_step(barrel.mj_model, barrel.data)
            speed = barrel.slip()
            if speed is None:
                _, Z, dX, _ = barrel.map.axis(barrel.data)
                speed = dX + (params.R + Z) * barrel.data.qvel[barrel.map.phi_vel]
            speeds.append(speed)
    slid = np.trapezoid(speeds, dx=barrel.options.timestep)
    gained = barrel.map.axis(barrel.data)[0] - X0 + params.R * (barrel.state()[0] - phi0)
    assert np.max(np.abs(speeds)) > 0.1 and abs(gained) > 0.01
    assert slid == pytest.approx(gained, rel=2e-3)


def test_an_unstable_run_stops_as_non_finite_with_the_records_before_it(tmp_path, monkeypatch):
    """A stiffness MuJoCo's RK4 cannot follow at 10 ms (Ω² = 10⁶ s⁻²: ω dt = 10): MuJoCo warns within 30 ms;
    the run stops as non_finite with no state and no ⟨v_b⟩, its records those of before the blow-up, and
    MuJoCo's warning in the result, not in a MUJOCO_LOG.TXT in the working folder."""
    _mujoco()
    monkeypatch.chdir(tmp_path)
    from phasejax.rigid import RigidBarrel, RigidOptions

    model = get_model("barrel1")
    params = model.default_params().replace(omega2=1e6, gamma=0.0)
    result = RigidBarrel(model, params, RigidOptions(timestep=0.01)).run([0.0, 4.0, 0.1, 0.0, 0.0], 5.0, window=1.0)
    assert result.status == "non_finite" and result.t_final < 5.0
    assert np.all(np.isnan(result.final_state)) and result.mean_velocity(params.R) is None
    assert result.slip.max == 0.0 and result.airborne_time == 0.0  # nothing recorded from the blown-up steps
    assert len(result.warnings) == 1 and "unstable" in result.warnings[0]
    assert list(tmp_path.iterdir()) == []


# -- the command --------------------------------------------------------------------------------

def test_rigid_command_reports_as_simulate_does(capsys):
    """Same JSON keys as `phasejax simulate`, plus the slip; its final state within 1e-3 of simulate's."""
    _mujoco()
    from phasejax.cli import main

    def run(*args):
        with pytest.raises(SystemExit) as done:
            main(list(args))
        out, err = capsys.readouterr()
        assert done.value.code == 0, err
        return json.loads(out)

    common = ["--model", "barrel1", "--a", "1.9", "--eps", "0.25", "--y0", "0,4,0,0,0", "--t1", "5",
              "--window", "2", "--json"]
    rigid = run("rigid", *common)
    reduced = run("simulate", *common)
    assert set(rigid) >= set(reduced)
    assert {"slip_max", "slip_mean", "slip_window_max", "slip_window_mean", "mean_axis_velocity"} <= set(rigid)
    assert rigid["status"] == "ok" and rigid["params"] == reduced["params"] and rigid["t_final"] == 5.0
    np.testing.assert_allclose(rigid["final_state"], reduced["final_state"], atol=1e-3)
    assert rigid["mean_velocity"] == pytest.approx(reduced["mean_velocity"], abs=1e-4)
    assert 0 < rigid["slip_max"] < 1e-4


@pytest.mark.parametrize("args,named", [
    (["--model", "fixed_rod", "--y0", "0,0,0"], "--model = 'fixed_rod' is not allowed: model must be a rolling"),
    (["--model", "barrel2", "--y0", "0,4,0,0,0"], "--y0 = '0,4,0,0,0' is not allowed: barrel2 needs 8 numbers"),
    (["--model", "barrel1", "--y0", "0,4,0,0,0", "--friction", "0"], "--friction = 0.0 is not allowed"),
    (["--model", "barrel1", "--y0", "0,4,0,0,0", "--rod-mass", "-1"], "--rod-mass = -1.0 is not allowed: "
     "rod_mass must be finite and >= 0"),
    (["--model", "barrel1", "--y0", "0,4,0,0,0", "--ball-radius", "-0.1"], "--ball-radius = -0.1 is not "
     "allowed: it must be finite and >= 0"),
    (["--model", "barrel1", "--y0", "0,4,0,0,0", "--ball-radius", "0.3"], "--ball-radius = 0.3 is not allowed: "
     "ball_radius must be <= barrel_length / 2 = 0.2 m for solid balls"),
    (["--model", "barrel1", "--y0", "0,4,0,0,0", "--timestep", "0.5"], "--timestep = 0.5 is not allowed: "
     "timestep must be <= 0.01 s"),
    (["--model", "barrel1", "--y0", "0,4,0,0,0", "--t1", "-1"], "--t1 = -1.0 is not allowed"),
    (["--model", "barrel1", "--y0", "0,4,0,0,0", "--t1", "1e7"], "--t1 = 10000000.0 is not allowed without --yes"),
    (["--model", "barrel1", "--y0", "0,4,0,0,0", "--t1", "5", "--window", "10"], "--window = 10.0 is not allowed"),
    (["--model", "barrel1", "--y0", "0,4,nan,0,0", "--t1", "5", "--window", "1"],
     "--y0 = [0.0, 4.0, nan, 0.0, 0.0] is not allowed"),
])
def test_rigid_command_bad_input_exits_2_with_one_line(capsys, args, named):
    _mujoco()
    from phasejax.cli import main

    with pytest.raises(SystemExit) as done:
        main(["rigid", *args])
    out, err = capsys.readouterr()
    assert done.value.code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("phasejax: error: ") and named in err, err
