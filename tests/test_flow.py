"""Batched integration against conserved quantities, symmetries and itself
(chunked vs unchunked), and its per-trajectory statuses."""

import math
import subprocess
import sys
from typing import ClassVar

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from phasejax import Solver, Status, integrate
from phasejax.models import AbstractModel, AbstractParams, BarrelParams, FixedRodParams, ParameterError
from helpers import random_states

TIGHT = Solver(method="tsit5", rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("name", ["barrel1", "barrel2"])
def test_energy_is_conserved_without_dissipation(name, request):
    """Ψ = Γ = ε = 0: T + V + Σ m U(x_k) is a constant of motion (docs/model.md, "Energy").

    Tsit5 keeps each step's local error below 1e-10 relative to the state; E is
    of order 10³ J here (the actuator potential dominates), so ~10³ steps of
    such errors move E by ~1e-7 J (measured: 8e-8 J for one rod, 1.2e-7 J for
    two); we allow 1e-6 J. A sign error in any force term changes E at order 1
    within a second, and the same run with Ψ = 0.3 must lose energy."""
    model = request.getfixturevalue(name)
    # At a = 1.9 the undamped actuator is soft near its centre (stiffness
    # Ω²(1 − aR/2)) and gravity throws the ball off the rod; a = 0.5 keeps it on.
    params = BarrelParams(psi=0.0, gamma=0.0, eps=0.0, a=0.5)
    y0 = random_states(model, 6, seed=5, scale=0.3)
    y0[:, 1] = np.linspace(-2.0, 2.0, 6)  # rolling, so that the Coriolis and centrifugal terms matter
    result = integrate(model, params, y0, t1=20.0, window=20.0, save_dt=0.5, solver=TIGHT)
    assert np.all(result.status == Status.OK)
    energy = jax.vmap(jax.vmap(lambda y: model.energy(y, params)))(result.window)
    drift = np.max(np.abs(energy - energy[:, :1]))
    assert drift < 1e-6, drift
    # the same flow with dissipation on loses energy: the check can fail
    lossy = integrate(model, params.replace(psi=0.3), y0, t1=20.0, window=20.0, save_dt=0.5, solver=TIGHT)
    lossy_energy = jax.vmap(jax.vmap(lambda y: model.energy(y, params)))(lossy.window)
    assert np.all(lossy_energy[:, -1] < lossy_energy[:, 0] - 1e-3)


def _map_batch(state_map, ys):
    return np.asarray(jax.vmap(state_map)(jnp.asarray(ys)))


@pytest.mark.parametrize("name,maps", [("barrel1", ["rod_flip", "mirror"]),
                                       ("barrel2", ["mirror", "relabel_rods"])])
def test_symmetries_map_solutions_onto_solutions(name, maps, request):
    """Integrate y0 and S(y0) side by side: S(y(t)) must equal the solution from S(y0)."""
    model = request.getfixturevalue(name)
    params = model.default_params()
    y0 = random_states(model, 4, seed=6)
    batch = np.concatenate([y0] + [_map_batch(getattr(model, m), y0) for m in maps])
    result = integrate(model, params, batch, t1=5.0, solver=TIGHT)
    assert np.all(result.status == Status.OK)
    final = result.final_state.reshape(len(maps) + 1, len(y0), model.dim)
    for k, m in enumerate(maps, start=1):
        np.testing.assert_allclose(final[k], _map_batch(getattr(model, m), final[0]), atol=1e-7, err_msg=m)


def test_fixed_rod_gravity_shift(fixed_rod):
    """If (x, v, b) solves φ0 = 0, then (x − δ, v, b − δ) solves φ0, δ = g sin φ0 / Ω²."""
    phi0 = 0.7
    delta = 9.81 * math.sin(phi0) / 200.0
    y0 = np.array([[0.1, 0.5, -0.05], [0.3, -1.0, 0.2]])
    shifted = y0 - np.array([delta, 0.0, delta])
    params = FixedRodParams(phi0=np.array([[0.0], [phi0]]))  # batch (2 angles, 2 states)
    result = integrate(fixed_rod, params, np.stack([y0, shifted]), t1=30.0, solver=TIGHT)
    assert np.all(result.status == Status.OK)
    np.testing.assert_allclose(result.final_state[1], result.final_state[0] - [delta, 0.0, delta], atol=1e-7)
    # without the shift the tilted rod ends elsewhere
    assert np.max(np.abs(result.final_state[1] - result.final_state[0])) > 0.5 * delta


def test_chunked_equals_unchunked_and_broadcasting(barrel1):
    a = np.array([1.5, 1.9, 2.3])[:, None, None]
    eps = np.array([0.1, 0.25])[None, :, None]
    y0 = random_states(barrel1, 5, seed=7)
    params = barrel1.default_params().replace(a=a, eps=eps)
    kwargs = dict(t1=8.0, window=2.0, save_dt=0.5)
    whole = integrate(barrel1, params, y0, chunk_size=1000, **kwargs)
    chunked = integrate(barrel1, params, y0, chunk_size=10, **kwargs)
    assert whole.batch_shape == (3, 2, 5) and whole.window.shape == (3, 2, 5, 5, 5)
    np.testing.assert_array_equal(whole.status, chunked.status)
    np.testing.assert_array_equal(whole.n_steps, chunked.n_steps)
    # Different chunk shapes compile to different vector code, whose round-off
    # (~1e-14 per step) the step-size control amplifies to ~1e-8 by t = 8 on
    # these transients: equal to 1e-7, not bitwise. A mix-up of trajectories
    # between chunks would differ at order 1.
    np.testing.assert_allclose(whole.final_state, chunked.final_state, rtol=0, atol=1e-7)
    np.testing.assert_allclose(whole.window, chunked.window, rtol=0, atol=1e-7)
    # With the same chunk size, a chunk computed alone is bitwise the same as
    # inside the big batch, and a rerun is bitwise the same (determinism).
    first = integrate(barrel1, params.replace(a=1.5, eps=np.array([[0.1], [0.25]])), y0, chunk_size=10, **kwargs)
    np.testing.assert_array_equal(first.final_state, chunked.final_state[0])
    again = integrate(barrel1, params, y0, chunk_size=10, **kwargs)
    np.testing.assert_array_equal(again.final_state, chunked.final_state)
    # one element of the grid equals the same trajectory run alone
    alone = integrate(barrel1, params.replace(a=1.9, eps=0.1), y0[3], **kwargs)
    np.testing.assert_allclose(alone.final_state, whole.final_state[1, 0, 3], rtol=0, atol=1e-7)
    np.testing.assert_allclose(alone.window_t, [6.0, 6.5, 7.0, 7.5, 8.0])


class _BlowupParams(AbstractParams):
    c: float = 1.0


class _Blowup(AbstractModel):
    """du/dt = c u²: from u(0) = 1 the solution 1/(1 − ct) blows up at t = 1/c."""

    name: ClassVar[str] = "blowup"

    @property
    def state_names(self):
        return ("u",)

    def default_params(self):
        return _BlowupParams()

    def vector_field(self, t, y, p):
        return p.c * y**2


@pytest.mark.parametrize("solver,time_tol", [(Solver(), 0.0101), (Solver(method="tsit5"), 1e-3)],
                         ids=["rk4", "tsit5"])
def test_statuses_blowup_off_rod_ok(barrel1, solver, time_tol):
    """Both engines stop a blow-up (at the singularity, to within a step) and a
    ball leaving its rod, flag them, and leave the others alone."""
    blowup = integrate(_Blowup(), _BlowupParams(c=np.array([1.0, -1.0])), np.array([1.0]), t1=2.0, solver=solver)
    assert blowup.status.tolist() == [Status.NON_FINITE, Status.OK]
    assert abs(blowup.t_final[0] - 1.0) < time_tol and blowup.t_final[1] == 2.0
    np.testing.assert_allclose(blowup.final_state[1], 1.0 / 3.0, rtol=1e-7)  # 1 / (1 + t)

    y0 = np.array([[0.0, 0.0, 0.0, 40.0, 0.0],   # thrown along the rod: leaves it
                   [0.0, 1.0, 0.1, 0.0, 0.0]])   # an ordinary start
    result = integrate(barrel1, barrel1.default_params(), y0, t1=5.0, window=1.0, save_dt=0.25, solver=solver)
    assert result.status.tolist() == [Status.OUTSIDE_DOMAIN, Status.OK]
    assert result.t_final[0] < 0.1 and 1.0 < abs(result.final_state[0, 2]) < 1.1
    assert np.all(np.isnan(result.window[0])) and np.all(np.isfinite(result.window[1]))
    assert result.status_counts() == {"ok": 1, "max_steps": 0, "non_finite": 0, "off_rod": 1, "solver_failed": 0}


class _Drift(_Blowup):
    """du/dt = c on the interval |u| <= 1: from u(0) = 0 it leaves the domain at t = 1/|c|."""

    name: ClassVar[str] = "drift"

    def vector_field(self, t, y, p):
        return p.c + 0.0 * y  # the shape of y

    def outside_domain(self, y, params):
        return jnp.abs(y[0]) > 1.0


def test_a_model_of_its_own_domain_is_stopped_where_it_leaves_it():
    """`outside_domain` of any model (not only a ball off its rod) stops a trajectory with
    Status.OUTSIDE_DOMAIN, which files and tables name "off_rod" (a stored format)."""
    result = integrate(_Drift(), _BlowupParams(c=np.array([2.0, -4.0, 0.25])), np.array([0.0]), t1=2.0)
    assert result.status.tolist() == [Status.OUTSIDE_DOMAIN, Status.OUTSIDE_DOMAIN, Status.OK]
    np.testing.assert_allclose(result.t_final, [0.5, 0.25, 2.0], atol=0.0101)  # t = 1/|c|, to within a step
    np.testing.assert_allclose(result.final_state[2], [0.5], rtol=1e-12)
    assert Status.OFF_ROD is Status.OUTSIDE_DOMAIN and Status["OFF_ROD"] is Status.OUTSIDE_DOMAIN
    assert list(result.status_names) == ["off_rod", "off_rod", "ok"]
    assert [s.label for s in Status] == ["ok", "max_steps", "non_finite", "off_rod", "solver_failed"]


@pytest.mark.parametrize("solver", [Solver(), Solver(method="tsit5")], ids=["rk4", "tsit5"])
def test_window_of_a_trajectory_stopped_inside_it(solver):
    """y' = y², y(0) = 1 blows up at t = 1, inside the window [0.5, 2]: the samples up to
    the stop are the states 1/(1 − t), every later one NaN, the other trajectory's all finite."""
    result = integrate(_Blowup(), _BlowupParams(c=np.array([1.0, -1.0])), np.array([1.0]), t1=2.0, window=1.5,
                       save_dt=0.25, solver=solver)
    t, w = result.window_t, result.window[0, :, 0]
    before = t <= result.t_final[0]
    # 0.5, 0.75 and 1.0: the discrete solution overshoots the bound just after t = 1, so the
    # sample at 1.0 is still a (large) state, and the next one is not
    assert result.status[0] == Status.NON_FINITE and before.sum() == 3 and 1.0 <= result.t_final[0] < 1.25
    np.testing.assert_allclose(w[before][:2], 1.0 / (1.0 - t[before][:2]), rtol=1e-6)
    assert np.all(np.isnan(w[~before])) and np.all(np.isfinite(result.window[1]))


def test_adaptive_solver_reports_max_steps(barrel1):
    short = integrate(barrel1, barrel1.default_params(), np.array([0.0, 1.0, 0.1, 0.0, 0.0]), t1=5.0,
                      solver=Solver(method="tsit5", max_steps=10))
    assert short.status == Status.MAX_STEPS and short.t_final < 5.0


def test_fixed_step_rk4_agrees_with_adaptive(barrel1):
    y0 = random_states(barrel1, 3, seed=8)
    params = barrel1.default_params()
    ref = integrate(barrel1, params, y0, t1=4.0, solver=TIGHT)
    rk4 = integrate(barrel1, params, y0, t1=4.0, solver=Solver(method="rk4", dt=0.005))
    assert np.all(rk4.n_steps == 800)
    np.testing.assert_allclose(rk4.final_state, ref.final_state, atol=1e-6)


def test_float32_is_a_per_call_choice(barrel1):
    y0 = random_states(barrel1, 2, seed=9)
    params = barrel1.default_params()
    r64 = integrate(barrel1, params, y0, t1=3.0)
    for solver in (Solver(), Solver(method="tsit5", rtol=1e-5, atol=1e-6)):
        r32 = integrate(barrel1, params, y0, t1=3.0, dtype=jnp.float32, solver=solver)
        assert r64.final_state.dtype == np.float64 and r32.final_state.dtype == np.float32
        np.testing.assert_allclose(r32.final_state, r64.final_state, atol=1e-3)


def test_bad_input_is_refused_by_name(barrel1):
    p = barrel1.default_params()
    cases = [
        (dict(y0=np.zeros(4), t1=1.0), "y0"),
        (dict(y0=np.array([0, np.inf, 0, 0, 0.0]), t1=1.0), "y0 = inf"),
        (dict(y0=np.zeros(5), t1=0.0), "t1 = 0.0"),
        (dict(y0=np.zeros(5), t1=1.0, window=2.0), "window = 2.0"),
        (dict(y0=np.zeros(5), t1=1.0, chunk_size=0), "chunk_size"),
    ]
    for kwargs, message in cases:
        with pytest.raises(ParameterError, match=message.replace("(", r"\(")):
            integrate(barrel1, p, **kwargs)
    with pytest.raises(ParameterError, match="eps = -1.0"):
        integrate(barrel1, p.replace(eps=-1.0), np.zeros(5), 1.0)
    with pytest.raises(ParameterError, match="method = 'rk5'"):
        Solver(method="rk5")
    with pytest.raises(ParameterError, match="rtol"):
        Solver(rtol=0.0)


# VmHWM, not getrusage's ru_maxrss: Linux carries ru_maxrss over fork and exec,
# so a child of a big pytest process would report the parent's peak.
_MEMORY_SCRIPT = """
import numpy as np, phasejax
from phasejax.models import get_model
m = get_model("barrel1")
rng = np.random.default_rng(0)
y0 = rng.uniform(-0.4, 0.4, size=(100_000, 5))
r = phasejax.integrate(m, m.default_params(), y0, t1=2.0)
assert r.final_state.shape == (100_000, 5)
peak_kb = next(int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmHWM"))
print(peak_kb // 1024, r.status_counts()["ok"])
"""


@pytest.mark.slow  # 10^5 trajectories integrated
def test_100k_trajectories_fit_in_2gb():
    """The batch is chunked: peak resident memory stays far below 2 GB."""
    out = subprocess.run([sys.executable, "-c", _MEMORY_SCRIPT], capture_output=True, text=True, check=True)
    peak_mb, n_ok = map(int, out.stdout.split())
    assert n_ok == 100_000
    assert peak_mb < 2048, peak_mb


def test_rk4_split_over_devices_equals_one_device(barrel1):
    """shard_map over the host devices gives bitwise the result of one device."""
    from phasejax import flow

    if len(flow.host_devices()) < 2:
        pytest.skip("one host device only")
    y0 = random_states(barrel1, 8, seed=10)
    params = barrel1.default_params().replace(a=np.linspace(1.6, 2.2, 8)).broadcast((8,))
    args = (params, jnp.asarray(y0.T), jnp.asarray(0.01), jnp.int32(300), jnp.int32(1))
    split = flow.RungeKutta().compiled(barrel1, 0, 2)(*args)
    single = flow.RungeKutta().compiled(barrel1, 0, 1)(*args)
    np.testing.assert_array_equal(np.asarray(split[0]), np.asarray(single[0]))
    np.testing.assert_array_equal(np.asarray(split[1]), np.asarray(single[1]))


def test_cos_sin_formulation_matches_natural_state(barrel2):
    """The barrel's integration coordinates (cos φ, sin φ carried) give the same
    vector field as the natural state, and renormalisation keeps them on the circle."""
    y = jnp.asarray(random_states(barrel2, 16, seed=11).T)  # (dim, batch)
    p = barrel2.default_params()
    u = barrel2.to_integration(y)
    du = jnp.stack(barrel2.integration_rates(tuple(u), p))
    np.testing.assert_allclose(du[:barrel2.dim], barrel2.vector_field(0.0, y, p), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(du[-2:], jnp.stack([-jnp.sin(y[0]) * y[1], jnp.cos(y[0]) * y[1]]), atol=1e-14)
    stretched = u.at[-2:].multiply(1.01)
    np.testing.assert_allclose(barrel2.renormalise(stretched), u, atol=1e-14)


# -- engines: Butcher tableaus and user-chosen diffrax solvers ------------------------

class _RotationParams(AbstractParams):
    decay: float = 0.3
    omega: float = 2.0


class _DampedRotation(AbstractModel):
    """x' = −d x − ω y, y' = ω x − d y: (x, y)(t) = e^{−dt} R(ωt) (x0, y0), a linear
    ODE with a closed form to measure convergence orders against."""

    name: ClassVar[str] = "damped_rotation"

    @property
    def state_names(self):
        return ("x", "y")

    def default_params(self):
        return _RotationParams()

    def vector_field(self, t, s, p):
        return jnp.stack([-p.decay * s[0] - p.omega * s[1], p.omega * s[0] - p.decay * s[1]])


def _rotation_exact(y0, t, p=_RotationParams()):
    c, s = math.cos(p.omega * t), math.sin(p.omega * t)
    return math.exp(-p.decay * t) * np.array([c * y0[0] - s * y0[1], s * y0[0] + c * y0[1]])


ROTATION_Y0 = np.array([1.0, 0.5])


@pytest.mark.parametrize("name", ["rk4", "rk3", "heun", "midpoint", "ralston"])
def test_tableau_engines_converge_at_their_order(name):
    """Halving dt divides the error at t = 2 by 2^order, in `integrate` and in the flow map."""
    from phasejax.flow import TABLEAUS, RungeKutta, flow_map

    tableau = TABLEAUS[name]
    model, p = _DampedRotation(), _RotationParams()
    exact = _rotation_exact(ROTATION_Y0, 2.0)
    errors, map_errors = [], []
    for dt in (0.1, 0.05, 0.025):
        engine = RungeKutta(tableau=tableau, dt=dt)
        result = integrate(model, p, ROTATION_Y0, t1=2.0, solver=engine)
        assert result.n_steps == round(2.0 / dt)
        errors.append(np.max(np.abs(result.final_state - exact)))
        map_errors.append(np.max(np.abs(np.asarray(flow_map(model, p, jnp.asarray(ROTATION_Y0), 2.0,
                                                            engine=engine)) - exact)))
    for errs in (errors, map_errors):
        orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
        np.testing.assert_allclose(orders, tableau.order, atol=0.15)


def _riccati_rates(rows):
    """t' = 1, u' = u² cos t: a nonlinear system (not a scalar equation, whose order
    conditions coincide beyond order 4) with the closed form 1/u(t) = 1/u(t0) − sin t + sin t0."""
    t, u = rows
    return (jnp.ones_like(t), u * u * jnp.cos(t))


def _riccati_exact(u0, t0, t):
    """u(t) from u(t0) = u0."""
    return 1.0 / (1.0 / u0 - math.sin(t) + math.sin(t0))


def test_dopri5_pair_local_errors_have_the_orders_of_its_two_solutions():
    """One step from the exact solution: the pair's solution is off by O(h^6) (order 5),
    the embedded one, y − e, by O(h^5) (order 4): halving h divides the errors by 2^6 and
    2^5 (at a point where the h^6 term's coefficient is not near zero: from (0.3, 0.8) it
    changes sign between h = 0.1 and 0.05). The last stage is f at the new state (FSAL),
    which the next step reuses."""
    from phasejax.flow import DOPRI5, EMBEDDED_PAIRS, embedded_step

    assert EMBEDDED_PAIRS["dopri5"] is DOPRI5 and DOPRI5.fsal
    t0, u0 = 2.0, 0.5
    y = (jnp.asarray([t0]), jnp.asarray([u0]))
    main, embedded = [], []
    for h in (0.2, 0.1, 0.05):
        new, error, last = embedded_step(_riccati_rates, y, h, DOPRI5)
        exact = _riccati_exact(u0, t0, t0 + h)
        main.append(abs(float(new[1][0]) - exact))
        embedded.append(abs(float(new[1][0] - error[1][0]) - exact))
        np.testing.assert_allclose([float(v[0]) for v in last], [float(v[0]) for v in _riccati_rates(new)],
                                   rtol=1e-15)
    for errs, order in ((main, DOPRI5.order), (embedded, DOPRI5.embedded_order)):
        observed = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
        np.testing.assert_allclose(observed, order + 1, atol=0.3)


def test_embedded_pairs_are_checked_like_tableaus():
    from phasejax.flow import DOPRI5, EmbeddedPair

    fields = dict(a=DOPRI5.a, b=DOPRI5.b, c=DOPRI5.c, order=5, embedded_order=4, fsal=True)
    with pytest.raises(ParameterError, match="b_hat summing to 1"):
        EmbeddedPair("bad", b_hat=(1.0,) + DOPRI5.b_hat[1:], **fields)
    with pytest.raises(ParameterError, match="as many embedded weights"):
        EmbeddedPair("bad", b_hat=DOPRI5.b_hat[:-1], **fields)
    with pytest.raises(ParameterError, match="last stage row equal to b"):
        EmbeddedPair("bad", **{**fields, "b": DOPRI5.b_hat, "b_hat": DOPRI5.b})


def test_rk4_tableau_engine_is_the_hand_written_rk4_step(barrel1):
    """The default engine reproduces the classical RK4 formula as the kernel wrote it before
    tableaus (k1 + 2 (k2 + k3) + k4, a step of dt/6, in the model's integration rows)."""
    from phasejax.flow import RK4, RungeKutta

    assert RungeKutta().tableau == RK4 and integrate.__kwdefaults__["solver"] == RungeKutta()
    y0 = random_states(barrel1, 8, seed=12)
    params = barrel1.default_params().replace(a=np.linspace(1.6, 2.2, 8))
    rows_params = params.broadcast((8,))
    dt, n = 0.01, 300  # fewer steps than `renorm_every`: one renormalisation, at the end

    @jax.jit
    def reference(u):
        def f(u):
            return barrel1.integration_rates(u, rows_params)

        def step(_, u):
            k1 = f(u)
            k2 = f(tuple(y + (0.5 * dt) * k for y, k in zip(u, k1)))
            k3 = f(tuple(y + (0.5 * dt) * k for y, k in zip(u, k2)))
            k4 = f(tuple(y + dt * k for y, k in zip(u, k3)))
            return tuple(y + (dt / 6.0) * (a + 2.0 * (b + c) + d) for y, a, b, c, d in zip(u, k1, k2, k3, k4))

        u = jax.lax.fori_loop(0, n, step, u)
        return barrel1.from_integration(barrel1.renormalise(jnp.stack(u)))

    expected = np.asarray(reference(tuple(barrel1.to_integration(jnp.asarray(y0.T))))).T
    result = integrate(barrel1, params, y0, t1=n * dt)
    assert np.all(result.status == Status.OK) and np.all(result.n_steps == n)
    np.testing.assert_allclose(result.final_state, expected, rtol=0, atol=1e-12)


def test_diffrax_engine_takes_any_solver_and_controller():
    """diffrax's Heun at a constant step is the Heun tableau at that step (two implementations
    of one method); Bosh3 under a PID controller meets its tolerance against the closed form."""
    import diffrax

    from phasejax.flow import HEUN, Diffrax, RungeKutta, flow_map

    model, p = _DampedRotation(), _RotationParams()
    constant = Diffrax(solver=diffrax.Heun(), controller=diffrax.ConstantStepSize(), dt=0.05)
    assert constant.adaptive and constant.method == "heun"
    by_diffrax = integrate(model, p, ROTATION_Y0, t1=2.0, solver=constant)
    by_tableau = integrate(model, p, ROTATION_Y0, t1=2.0, solver=RungeKutta(tableau=HEUN, dt=0.05))
    assert by_diffrax.n_steps == by_tableau.n_steps == 40
    np.testing.assert_allclose(by_diffrax.final_state, by_tableau.final_state, rtol=0, atol=1e-13)
    assert np.max(np.abs(by_tableau.final_state - _rotation_exact(ROTATION_Y0, 2.0))) > 1e-4  # not exact

    adaptive = Diffrax(solver=diffrax.Bosh3(), controller=diffrax.PIDController(rtol=1e-9, atol=1e-9))
    result = integrate(model, p, ROTATION_Y0, t1=2.0, solver=adaptive)
    assert result.status == Status.OK
    np.testing.assert_allclose(result.final_state, _rotation_exact(ROTATION_Y0, 2.0), rtol=0, atol=1e-7)
    mapped = flow_map(model, p, jnp.asarray(ROTATION_Y0), 2.0, engine=adaptive)
    np.testing.assert_allclose(np.asarray(mapped), _rotation_exact(ROTATION_Y0, 2.0), rtol=0, atol=1e-7)


def test_method_names_map_onto_engines_as_job_files_name_them():
    import diffrax

    from phasejax.config import ADAPTIVE_METHODS, FIXED_STEP_METHODS, SEARCH_PAIRS, ConfigError, parse_job
    from phasejax.flow import DIFFRAX_SOLVERS, EMBEDDED_PAIRS, RK3, TABLEAUS, ButcherTableau, Diffrax, RungeKutta
    from phasejax.sweeps.phase_diagram import mapping_options

    assert FIXED_STEP_METHODS == tuple(TABLEAUS) and ADAPTIVE_METHODS == tuple(DIFFRAX_SOLVERS)
    assert SEARCH_PAIRS == tuple(EMBEDDED_PAIRS) and set(SEARCH_PAIRS) <= set(ADAPTIVE_METHODS)

    def engine(solver):
        job = {"kind": "phase_diagram", "name": "j", "model": "barrel1", "grid": {"a": {"values": [1.9]}},
               "mapping": {"solver": solver}}
        return mapping_options(parse_job(job)).solver

    assert engine({"dt": 0.02}) == RungeKutta(dt=0.02) == Solver(dt=0.02)
    assert engine({"method": "rk3"}) == RungeKutta(tableau=RK3, dt=0.01)
    assert Solver("dopri8", rtol=1e-9, atol=1e-7) == Diffrax(
        solver=diffrax.Dopri8(), controller=diffrax.PIDController(rtol=1e-9, atol=1e-7), dt=0.01)
    with pytest.raises(ConfigError, match="fixed-step.*dopri5"):  # the search: a tableau or its own pair
        engine({"method": "dopri8"})
    assert engine({"method": "dopri5", "rtol": 1e-6, "atol": 1e-7}) == Solver("dopri5", rtol=1e-6, atol=1e-7)
    with pytest.raises(ParameterError, match="tableau"):
        ButcherTableau("bad", a=((), (0.5,)), b=(0.5, 0.4), c=(0.0, 0.5), order=2)
    with pytest.raises(ParameterError, match="tableau"):
        ButcherTableau("bad", a=((), (0.5,)), b=(0.5, 0.5), c=(0.0, 1.0), order=2)


def test_chunk_spans_cover_the_batch_in_few_shapes_with_little_padding():
    """Every trajectory in exactly one call, in order; sizes are the chunk size or powers of
    two (a few compiled shapes); a batch pads by fewer than MIN_CHUNK trajectories, and
    never beyond the chunk size."""
    from phasejax.flow import MIN_CHUNK, chunk_spans

    for n, chunk_size in [(1, 4096), (63, 4096), (300, 4096), (3600, 4096), (4096, 4096), (9000, 4096),
                          (517, 100), (5, 10)]:
        spans = chunk_spans(n, chunk_size)
        assert [s for s, _, _ in spans] == [0] + [e for _, e, _ in spans[:-1]] and spans[-1][1] == n
        sizes = [size for _, _, size in spans]
        assert all(size == chunk_size or size & (size - 1) == 0 for size in sizes)
        assert all(e - s <= size <= chunk_size for s, e, size in spans)
        assert sum(sizes) - n < MIN_CHUNK
    assert chunk_spans(3600, 4096) == [(0, 2048, 2048), (2048, 3072, 1024), (3072, 3584, 512), (3584, 3600, 64)]


def test_padded_take_pads_to_a_power_of_two_by_repeating_the_last_row():
    from phasejax.flow import padded_size, padded_take

    assert [padded_size(n) for n in (1, 63, 64, 65, 1000, 1024, 1025)] == [64, 64, 64, 128, 1024, 1024, 2048]
    take = padded_take(70)
    assert len(take) == 128 and list(take[:70]) == list(range(70)) and set(take[70:]) == {69}
    with pytest.raises(ValueError, match="n = 0"):
        padded_take(0)
