"""The vector fields against independent references: the Lagrangian by
autodiff, the symmetries of docs/model.md, and parameter validation."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from phasejax.models import MODEL_NAMES, Barrel, BarrelParams, FixedRodParams, ParameterError, get_model, spec

from helpers import random_states


@pytest.mark.parametrize("name", ["barrel1", "barrel2"])
def test_closed_form_matches_lagrangian(name):
    model = get_model(name)
    ys = jnp.asarray(random_states(model, 64, seed=1, scale=0.9)) * jnp.where(
        jnp.arange(model.dim) == 1, 3.0, 1.0)  # faster rotation too
    rng = np.random.default_rng(2)
    params = BarrelParams(a=rng.uniform(0.5, 3, 64), eps=rng.uniform(0, 1.5, 64), psi=rng.uniform(0, 1, 64),
                          M=rng.uniform(0.5, 2, 64), inertia_factor=rng.uniform(0, 1, 64)).broadcast((64,))
    # jitted: one program each, not one dispatch (and compilation) per operation of the derivation
    closed = jax.jit(jax.vmap(lambda y, p: model.vector_field(0.0, y, p)))(ys, params)
    derived = jax.jit(jax.vmap(lambda y, p: model.lagrangian_vector_field(0.0, y, p)))(ys, params)
    np.testing.assert_allclose(closed, derived, rtol=1e-12, atol=1e-11)


def test_other_rod_angles_match_lagrangian():
    model = Barrel(rod_angles=(0.0, 1.0, 2.5))
    ys = jnp.asarray(random_states(model, 16, seed=3))
    p = model.default_params()
    closed = jax.jit(jax.vmap(lambda y: model.vector_field(0.0, y, p)))(ys)
    derived = jax.jit(jax.vmap(lambda y: model.lagrangian_vector_field(0.0, y, p)))(ys)
    np.testing.assert_allclose(closed, derived, rtol=1e-12, atol=1e-11)


def _equivariance_error(model, state_map, n=32):
    """max |f(S y) − DS f(y)|: S maps solutions onto solutions iff it is zero."""
    p = model.default_params()
    ys = jnp.asarray(random_states(model, n, seed=4))
    f = lambda y: model.vector_field(0.0, y, p)  # noqa: E731
    lhs = jax.vmap(lambda y: f(state_map(y)))(ys)
    rhs = jax.vmap(lambda y: jax.jvp(state_map, (y,), (f(y),))[1])(ys)
    return float(jnp.max(jnp.abs(lhs - rhs)))


@pytest.mark.parametrize("name,maps", [("barrel1", ["rod_flip", "mirror"]),
                                       ("barrel2", ["rod_flip", "mirror", "relabel_rods"])])
def test_symmetries_are_equivariances_of_the_vector_field(name, maps):
    model = get_model(name)
    for m in maps:
        assert _equivariance_error(model, getattr(model, m)) < 1e-12, m


def test_symmetry_sets_declared(barrel1, barrel2):
    assert barrel1.same_motion_maps() == (barrel1.rod_flip,)
    assert barrel2.same_motion_maps() == (barrel2.relabel_rods,)
    assert len(barrel1.mirror_maps()) == len(barrel2.mirror_maps()) == 1
    # relabelling twice is the rod flip for two perpendicular rods
    y = jnp.asarray(random_states(barrel2, 1)[0])
    np.testing.assert_allclose(barrel2.relabel_rods(barrel2.relabel_rods(y)), barrel2.rod_flip(y), atol=1e-15)
    # the mirror is an involution up to φ → φ (exactly) and flips v_b
    np.testing.assert_allclose(barrel2.mirror(barrel2.mirror(y)), y, atol=1e-15)
    p = barrel2.default_params()
    assert float(barrel2.velocity(barrel2.mirror(y), p)) == -float(barrel2.velocity(y, p))


def test_a_non_symmetric_rod_geometry_has_no_mirror():
    model = Barrel(rod_angles=(0.0, 1.0))
    assert model.mirror_maps() == ()
    assert model.same_motion_maps() == (model.rod_flip,)
    with pytest.raises(ValueError, match="not a symmetry"):
        model.mirror(jnp.zeros(model.dim))
    assert _equivariance_error(model, model.rod_flip) < 1e-12


def test_off_mode_equilibria():
    """Fixed rod: x = b = −g sin φ0 / Ω², v = 0 is a fixpoint. Barrel: rod vertical,
    ball below the axis at the same sag, is a fixpoint."""
    rod = get_model("fixed_rod")
    p = FixedRodParams(phi0=0.7)
    d = float(rod.gravity_shift(p))
    np.testing.assert_allclose(rod.vector_field(0, jnp.array([-d, 0.0, -d]), p), 0.0, atol=1e-14)
    barrel = get_model("barrel1")
    q = barrel.default_params()
    sag = q.g / q.omega2
    np.testing.assert_allclose(barrel.vector_field(0, jnp.array([math.pi / 2, 0, -sag, 0, -sag]), q), 0, atol=1e-13)


def test_parameter_validation_names_field_value_and_range():
    with pytest.raises(ParameterError, match=r"a = -1.0 is not allowed: a must be finite and > 0"):
        BarrelParams(a=-1.0).validate()
    with pytest.raises(ParameterError, match=r"eps = nan"):
        BarrelParams(eps=float("nan")).validate()
    with pytest.raises(ParameterError, match="psi"):
        BarrelParams(psi=np.array([0.1, -0.2])).validate()
    with pytest.raises(ParameterError, match="one of a, eps"):
        BarrelParams().replace(alpha=1.0)
    with pytest.raises(ParameterError, match="model = 'barrel3'"):
        get_model("barrel3")
    with pytest.raises(ValueError, match="rod_angles"):
        Barrel(rod_angles=(0.5,))
    assert BarrelParams().validate().as_dict()["gamma"] == pytest.approx(2 * math.sqrt(200))


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_the_registry_describes_the_model_it_builds(name):
    """`spec` (what validate and the CLI read without JAX) answers from the registry's entry; the model
    `get_model` builds from the same entry has that name and those state names, and its parameters are
    the table's, in its order, each field with its own default (not a neighbour's)."""
    model = get_model(name)
    params = model.default_params()
    assert model.name == name
    assert spec.state_names(name) == model.state_names
    assert spec.parameter_names(name) == params.field_names()
    assert spec.default_values(name) == params.as_dict()
    assert set(type(params).constraints) == set(type(params).units) == set(params.field_names())


def test_the_barrels_package_exports_its_classes_on_first_use():
    import phasejax.models
    from phasejax.models.barrel import Barrel, FixedRodParams

    assert Barrel is phasejax.models.Barrel and FixedRodParams is phasejax.models.FixedRodParams
    assert Barrel().n_rods == 1 and FixedRodParams().phi0 == 0.0
    with pytest.raises(AttributeError, match="no attribute 'Barrel3'"):
        phasejax.models.barrel.Barrel3


def test_params_repr_shows_values():
    p = BarrelParams()
    text = repr(p)
    assert text.startswith("BarrelParams(a=1.9, eps=0.25, omega2=200,") and "psi=0.3" in text
    assert "array(11,) 1 .. 2" in repr(p.replace(a=np.linspace(1, 2, 11)))
    html = p._repr_html_()
    assert html.startswith("<table>") and "<td>inertia_factor</td><td>0.5</td>" in html


# -- batches of parameter points: stack, take, with_value --------------------------------


def _points(model, rng):
    """Five parameter points of `model`, every field moved off its default."""
    base = model.default_params()
    return [base.replace(**{k: float(v) * rng.uniform(0.5, 1.5) for k, v in base.as_dict().items()})
            for _ in range(5)]


@pytest.mark.parametrize("name", ["barrel2", "stuart_landau"])
def test_stack_and_take_are_inverse(name):
    from toy_models import StuartLandau

    model = StuartLandau() if name == "stuart_landau" else get_model(name)
    points = _points(model, np.random.default_rng(0))
    Params = type(points[0])
    batch = Params.stack(points)
    assert type(batch) is Params and batch.batch_shape() == (5,)
    assert all(np.asarray(getattr(batch, k)).dtype == np.float64 for k in Params.field_names())
    for i, p in enumerate(points):
        assert batch.take(i).as_dict() == p.as_dict()
    picked = batch.take(np.array([3, 0, 3]))  # a smaller batch, repeats included (padding)
    assert picked.as_dict() == Params.stack([points[3], points[0], points[3]]).as_dict()
    assert Params.stack(batch.take(i) for i in range(5)).as_dict() == batch.as_dict()
    # the batch, vmapped, is each point alone
    y = jnp.asarray(random_states(model, 5, seed=4))
    alone = np.stack([model.vector_field(0.0, y[i], p) for i, p in enumerate(points)])
    np.testing.assert_allclose(jax.vmap(lambda y, p: model.vector_field(0.0, y, p))(y, batch), alone, rtol=1e-12)


def test_take_broadcasts_the_fields_and_indexes_a_grid():
    grid = BarrelParams(a=np.array([1.0, 2.0, 3.0])[:, None], eps=np.array([0.1, 0.2]))  # (3, 2), the rest scalars
    cell = grid.take((2, 1))
    assert (float(cell.a), float(cell.eps), float(cell.psi)) == (3.0, 0.2, 0.3)
    assert np.shape(cell.a) == () and isinstance(cell.a, np.floating)  # traced by compiled code, not static
    row = grid.take(0)
    np.testing.assert_array_equal(row.eps, [0.1, 0.2])
    np.testing.assert_array_equal(row.a, [1.0, 1.0])


def test_with_value_is_replace_for_one_field():
    from toy_models import OscillatorParams

    for p, name, value in [(BarrelParams(), "eps", 0.7), (OscillatorParams(), "omega", -3.0)]:
        q = p.with_value(name, value)
        assert type(q) is type(p) and q.as_dict() == p.replace(**{name: value}).as_dict()
        assert getattr(p, name) != value  # the original is kept
        traced = jax.jit(lambda v, p=p, name=name: getattr(p.with_value(name, v), name) * 2.0)(value)
        assert float(traced) == 2.0 * value
    with pytest.raises(ParameterError, match="nope = 1.0 is not allowed: nope must be one of a, eps"):
        BarrelParams().with_value("nope", 1.0)


def test_stack_refuses_no_points_and_mixed_classes():
    from toy_models import OscillatorParams

    with pytest.raises(ParameterError, match="points = '\\[\\]' is not allowed: points must be one or more"):
        BarrelParams.stack([])
    with pytest.raises(ParameterError, match="BarrelParams, OscillatorParams"):
        BarrelParams.stack([BarrelParams(), OscillatorParams()])
    with pytest.raises(ParameterError, match="one BarrelParams class"):
        BarrelParams.stack([OscillatorParams()])
