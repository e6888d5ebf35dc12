"""Basin entropy, boundary basin entropy and the uncertainty exponent (phasejax/sweeps/basin_entropy.py)
against maps whose values are known: by hand, in closed form, or from a boundary of known dimension."""

import dataclasses
import math
import re
import subprocess
import sys

import numpy as np
import pytest

from phasejax.sweeps.basin_entropy import (basin_entropy, box_entropies, default_eps, uncertain_fraction,
                                           uncertainty_exponent)


def gibbs(*p):
    return -sum(x * math.log(x) for x in p)


def newton_basins(n: int, half_width: float = 2.0, iterations: int = 40) -> np.ndarray:
    """The root of z³ = 1 that Newton's method reaches from each point of an n × n grid."""
    x = np.linspace(-half_width, half_width, n)
    z = x[None, :] + 1j * x[:, None]
    for _ in range(iterations):
        z = z - (z**3 - 1) / (3 * z**2)
    roots = np.exp(2j * np.pi * np.arange(3) / 3)
    return np.abs(z[..., None] - roots).argmin(axis=-1)


def weierstrass_basins(n: int, dimension: float, b: float = 2.0) -> np.ndarray:
    """Cells below / above the graph of W(x) = Σ_k b^{-(2-D)k} cos(2π b^k x), x in [0, 1): a
    boundary whose box-counting dimension is D (the terms with b^k >= n are constant on the grid)."""
    x = np.arange(n) / n
    w = sum(b ** (-(2 - dimension) * k) * np.cos(2 * np.pi * b**k * x) for k in range(int(math.log(n, b)) + 1))
    y = np.linspace(w.min(), w.max(), n)
    return (y[:, None] < w[None, :]).astype(int)


def test_one_basin_has_no_entropy_and_no_boundary():
    labels = np.full((30, 40), 7)
    result = basin_entropy(labels, 5)
    assert (result.n_boxes, result.n_boundary_boxes, result.n_outcomes) == (48, 0, 1)
    assert result.basin_entropy == 0 and result.basin_entropy_stderr == 0
    assert math.isnan(result.boundary_basin_entropy) and not result.fractal_boundary
    exponent = uncertainty_exponent(labels)
    assert exponent.fraction == (0.0,) * len(exponent.eps) and math.isnan(exponent.alpha)


def test_a_vertical_boundary_by_hand():
    # columns 0..8 one basin, 9.. the other: the boxes of columns 8..11 hold 1 cell of 4 per
    # row of the first, the others one basin
    labels = np.zeros((40, 60), int)
    labels[:, 9:] = 1
    result = basin_entropy(labels, 4)
    assert (result.n_boxes, result.n_boundary_boxes) == (150, 10)
    assert result.boundary_basin_entropy == pytest.approx(gibbs(1 / 4, 3 / 4), abs=1e-12)
    assert result.boundary_basin_entropy_stderr == 0 and not result.fractal_boundary
    assert result.basin_entropy == pytest.approx(10 / 150 * gibbs(1 / 4, 3 / 4), abs=1e-12)
    # 2ε uncertain columns of the 60 − 2·4 tested ones: f = 2ε/52 exactly, α = 1
    fraction, n_cells = uncertain_fraction(labels, [1, 2, 3, 4])
    np.testing.assert_allclose(fraction, 2 * np.arange(1, 5) / 52, rtol=1e-12)
    assert n_cells == 32 * 52
    exponent = uncertainty_exponent(labels, [1, 2, 3, 4])
    assert exponent.alpha == pytest.approx(1.0, abs=1e-12) and exponent.boundary_dimension == pytest.approx(1.0)


def test_a_diagonal_boundary_by_hand():
    # label 1 on and below the diagonal (row >= column): the boxes on it hold ε(ε+1)/2 cells of
    # 1 and ε(ε−1)/2 of 0 (10 and 6 at ε = 4), every other box one basin
    n = 120
    labels = (np.arange(n)[:, None] >= np.arange(n)[None, :]).astype(int)
    result = basin_entropy(labels, 4)
    assert (result.n_boxes, result.n_boundary_boxes) == (900, 30)
    assert result.boundary_basin_entropy == pytest.approx(gibbs(10 / 16, 6 / 16), abs=1e-12)
    # a line of slope 1/3 crossing the tested cells' left and right edges: a band of 2ε/√(1 + 1/9)
    # cells about it is uncertain, α = 1 (the diagonal runs through the tested square's corners,
    # where the band is cut short by ~ε² cells, and reads α = 0.977)
    i, j = np.indices((n, n))
    exponent = uncertainty_exponent((3 * i >= j + 111).astype(int))
    assert abs(exponent.alpha - 1) < 3 * exponent.alpha_stderr + 1e-3


@pytest.mark.parametrize("size", [2, 4, 6])
def test_checkerboards_whose_boxes_hold_equal_shares(size):
    # at an even box size every box of a two-colour checkerboard is half and half, of a
    # four-colour one (row and column parity) a quarter each
    i, j = np.indices((24, 36))
    two = basin_entropy((i + j) % 2, size)
    assert two.basin_entropy == pytest.approx(math.log(2)) and two.boundary_basin_entropy == pytest.approx(math.log(2))
    assert two.n_boundary_boxes == two.n_boxes and two.basin_entropy_stderr == pytest.approx(0, abs=1e-15)
    four = basin_entropy(2 * (i % 2) + j % 2, size)
    assert four.boundary_basin_entropy == pytest.approx(math.log(4)) and four.fractal_boundary


def test_basin_entropy_is_the_boundary_boxes_share_of_the_boundary_entropy():
    rng = np.random.default_rng(1)
    labels = np.where(rng.random((53, 71)) < 0.97, 0, rng.integers(-1, 4, (53, 71)))
    for size in (3, 5, 8):
        result = basin_entropy(labels, size)
        assert result.n_boxes == (53 // size) * (71 // size)  # partial boxes at the far edges: none
        assert 0 < result.n_boundary_boxes < result.n_boxes
        assert result.basin_entropy == pytest.approx(
            result.n_boundary_boxes / result.n_boxes * result.boundary_basin_entropy, rel=1e-12)
        s = box_entropies(labels, size)
        assert result.basin_entropy_stderr == pytest.approx(s.std(ddof=1) / math.sqrt(s.size))


def test_labels_are_names_only_and_minus_one_is_an_outcome():
    rng = np.random.default_rng(2)
    labels = rng.integers(0, 3, (30, 30))
    renamed = np.array([-1, 40, 5])[labels]
    same = dataclasses.astuple(basin_entropy(labels, 5))
    assert dataclasses.astuple(basin_entropy(renamed, 5)) == pytest.approx(same)
    assert uncertainty_exponent(renamed) == uncertainty_exponent(labels)
    # a box of one basin with an unsettled cell (-1) in it is a mixed box
    one = np.zeros((10, 10), int)
    one[2, 3] = -1
    result = basin_entropy(one, 5)
    assert result.n_boundary_boxes == 1 and result.boundary_basin_entropy == pytest.approx(gibbs(1 / 25, 24 / 25))


def test_newtons_method_for_z_cubed_has_a_fractal_wada_boundary():
    # three basins meeting at every boundary point (Wada): many boxes on it hold all three, S_bb > log 2;
    # its Julia set has dimension ≈ 1.42–1.46, so α ≈ 0.55 (fitted α = 0.54 here)
    labels = newton_basins(400)
    result = basin_entropy(labels, 3)
    assert result.fractal_boundary
    assert result.boundary_basin_entropy - math.log(2) > 5 * result.boundary_basin_entropy_stderr
    exponent = uncertainty_exponent(labels)
    assert 0.45 < exponent.alpha < 0.65 and exponent.alpha_stderr < 0.02
    assert 1 - exponent.alpha > 20 * exponent.alpha_stderr


@pytest.mark.parametrize("dimension", [1.3, 1.5])
def test_the_exponent_of_a_weierstrass_boundary_is_two_minus_its_dimension(dimension):
    labels = weierstrass_basins(512, dimension)
    exponent = uncertainty_exponent(labels)
    assert exponent.alpha == pytest.approx(2 - dimension, abs=0.05)
    assert exponent.boundary_dimension == pytest.approx(dimension, abs=0.05)
    # two basins: no box exceeds log 2, whatever the boundary, so the criterion cannot fire
    result = basin_entropy(labels)
    assert result.boundary_basin_entropy <= math.log(2) and not result.fractal_boundary


def test_default_eps():
    assert default_eps((80, 120)) == [1, 2, 3, 4, 6, 8]
    assert default_eps((5, 6)) == [1] and default_eps((2, 50)) == []
    assert math.isnan(uncertainty_exponent(np.zeros((2, 50), int)).alpha)
    # on a small map one ε only: no exponent, no error
    exponent = uncertainty_exponent(newton_basins(12))
    assert exponent.eps == (1,) and math.isnan(exponent.alpha) and math.isnan(exponent.alpha_stderr)


@pytest.mark.parametrize("call, message", [
    (lambda: basin_entropy(np.zeros(10, int)), "labels of shape (10,) are not allowed"),
    (lambda: basin_entropy(np.zeros((4, 4))), "labels of dtype float64 are not allowed: integers"),
    (lambda: basin_entropy(np.zeros((4, 6), int), 5), "box_size = 5 is not allowed: an integer from 1 to 4"),
    (lambda: basin_entropy(np.zeros((4, 6), int), 0), "box_size = 0 is not allowed"),
    (lambda: uncertainty_exponent(np.zeros((20, 20), int), [0, 1]), "eps = [0, 1] is not allowed"),
    (lambda: uncertainty_exponent(np.zeros((20, 20), int), [2, 2]), "distinct integers"),
    (lambda: uncertainty_exponent(np.zeros((20, 30), int), [1, 10]), "under half the shorter side of the 20 x 30"),
])
def test_bad_input_is_refused_by_name(call, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        call()


def test_the_module_does_not_start_jax():
    code = "import sys, phasejax.sweeps.basin_entropy; assert 'jax' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)
