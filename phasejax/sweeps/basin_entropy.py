"""How uncertain a basin map is: basin entropy, boundary basin entropy and the uncertainty exponent.

Pure numpy, on a 2-D array of integer labels (one outcome per grid cell, as a
basin job's `label`); everything is measured in cells, so neither the grid's
spacing nor its units enter (docs/robustness.md).

**Basin entropy** (Daza, Wagemakers, Georgeot, Guéry-Odelin and Sanjuán,
Sci. Rep. 6, 31416 (2016)). The map is cut into N boxes of ε × ε cells, from
the first row and column on (the rows and columns left over at the far edges,
fewer than ε, belong to no box). In box i the outcomes j occur with fractions
p_ij, and its Gibbs entropy is

    S_i = Σ_j p_ij log(1/p_ij)          (natural log; 0 in a box of one outcome)

The basin entropy S_b is the mean of S_i over all N boxes, the boundary basin
entropy S_bb the mean over the N_b boxes that hold more than one outcome, so
S_b = (N_b / N) S_bb. A box cut by a smooth boundary between two basins has
S_i ≤ log 2; S_bb > log 2 is the paper's sufficient condition for a fractal
boundary (resolved at the box scale; it says nothing where S_bb ≤ log 2).
Their standard errors are the spread of S_i over the boxes averaged,
std(S_i) / √(boxes): the error of a mean over boxes drawn independently,
which neighbouring boxes are not quite, so it is a lower estimate.

**Uncertainty exponent** (Grebogi, McDonald, Ott and Yorke, Phys. Lett. A 99,
415 (1983)), on the grid: a cell is ε-uncertain when one of the four cells ε
rows or columns away has another label. The cells tested are the same at
every ε, those at least max(ε) cells from every edge, and their uncertain
fraction f(ε) scales as ε^α; α is the least-squares slope of log f against
log ε, with the slope's standard error from the residuals. α = 1 for a smooth
boundary, α < 1 for a fractal one, whose box-counting dimension is D = 2 − α.

**Unsettled cells.** Every distinct integer is an outcome of its own, negative
ones too (Attractors.jl's -1, "did not settle", counts so as well): a cell
that did not settle makes the map as uncertain as a cell of another basin.
In a basin job every pixel has a class, and `unresolved` and `diverged` (the
ball off its rod) are classes among the others; its fill value -1 occurs only
in tiles not computed yet, and a finished map has none.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

#: the box of `basin_entropy` and of the basin jobs: 5 × 5 cells
BOX_SIZE = 5
#: the default ε of the uncertainty exponent reach this fraction of the map's shorter side
MAX_EPS_FRACTION = 0.1


@dataclasses.dataclass(frozen=True)
class BasinEntropy:
    """`basin_entropy`'s result: S_b and S_bb (nats) with their standard errors,
    over `n_boxes` boxes of `box_size` × `box_size` cells, `n_boundary_boxes` of
    them holding more than one of the map's `n_outcomes` outcomes. S_bb is NaN
    where no box does (no boundary), an error NaN where fewer than two boxes
    were averaged."""

    box_size: int
    n_boxes: int
    n_boundary_boxes: int
    n_outcomes: int
    basin_entropy: float
    basin_entropy_stderr: float
    boundary_basin_entropy: float
    boundary_basin_entropy_stderr: float

    @property
    def fractal_boundary(self) -> bool:
        """S_bb > log 2: the sufficient condition for a fractal boundary (False says nothing)."""
        return bool(self.boundary_basin_entropy > math.log(2))


@dataclasses.dataclass(frozen=True)
class UncertaintyExponent:
    """`uncertainty_exponent`'s result: the slope `alpha` of log f(ε) against log ε and its
    standard error, the `eps` (cells) and uncertain `fraction` f(ε) it was fitted to, and
    `n_cells`, the cells tested at every ε. `alpha` is NaN where fewer than two ε have
    f > 0 (no boundary), its error NaN with fewer than three."""

    alpha: float
    alpha_stderr: float
    eps: tuple[int, ...]
    fraction: tuple[float, ...]
    n_cells: int

    @property
    def boundary_dimension(self) -> float:
        """D = 2 − α, the box-counting dimension of the boundary."""
        return 2.0 - self.alpha


def _labels(labels) -> np.ndarray:
    arr = np.asarray(labels)
    if arr.ndim != 2 or arr.size == 0:
        raise ValueError(f"labels of shape {arr.shape} are not allowed: a non-empty 2-D array of labels")
    if not (np.issubdtype(arr.dtype, np.integer) or arr.dtype == bool):
        raise ValueError(f"labels of dtype {arr.dtype} are not allowed: integers (one label per outcome)")
    return arr


def _mean_and_stderr(values: np.ndarray) -> tuple[float, float]:
    if values.size == 0:
        return math.nan, math.nan
    stderr = float(values.std(ddof=1) / math.sqrt(values.size)) if values.size > 1 else math.nan
    return float(values.mean()), stderr


def box_entropies(labels, box_size: int = BOX_SIZE) -> np.ndarray:
    """The Gibbs entropy S_i of every ε × ε box (ε = `box_size` cells), an array of
    (rows // ε, columns // ε) boxes."""
    arr = _labels(labels)
    ny, nx = arr.shape
    if not (isinstance(box_size, (int, np.integer)) and 1 <= box_size <= min(ny, nx)):
        raise ValueError(f"box_size = {box_size!r} is not allowed: an integer from 1 to {min(ny, nx)} "
                         f"(the shorter side of the {ny} x {nx} map)")
    by, bx = ny // box_size, nx // box_size
    _, outcome = np.unique(arr[:by * box_size, :bx * box_size], return_inverse=True)
    outcome = outcome.reshape(by, box_size, bx, box_size)
    n_outcomes = int(outcome.max()) + 1
    box = np.arange(by * bx).reshape(by, 1, bx, 1)
    counts = np.bincount((box * n_outcomes + outcome).ravel(), minlength=by * bx * n_outcomes)
    p = counts.reshape(by, bx, n_outcomes) / box_size**2
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(p > 0, -p * np.log(p), 0.0).sum(axis=-1)


def basin_entropy(labels, box_size: int = BOX_SIZE) -> BasinEntropy:
    """S_b and S_bb of a 2-D label map over boxes of `box_size` × `box_size` cells (module docstring)."""
    arr = _labels(labels)
    s = box_entropies(arr, box_size).ravel()
    # a box of one outcome has S_i = 0 exactly, one of several S_i > 0: no tolerance is needed
    boundary = s[s > 0]
    s_b, s_b_err = _mean_and_stderr(s)
    s_bb, s_bb_err = _mean_and_stderr(boundary)
    return BasinEntropy(int(box_size), s.size, boundary.size, len(np.unique(arr)), s_b, s_b_err, s_bb, s_bb_err)


def default_eps(shape) -> list[int]:
    """ε from 1 cell to a tenth of the map's shorter side, about evenly spaced in log ε
    (1, 2, 3, 4, 6, 8 on an 80 × 120 map); just [1] on a map under 20 cells a side, none
    under 3 (no cell has neighbours on both sides)."""
    if min(shape) < 3:
        return []
    largest = max(1, int(min(shape) * MAX_EPS_FRACTION))
    return sorted({int(round(e)) for e in np.geomspace(1, largest, 8)})


def uncertain_fraction(labels, eps) -> tuple[np.ndarray, int]:
    """f(ε) for each ε of `eps` (cells): the fraction of the cells at least max(ε) from every
    edge whose label differs from that of a cell ε rows or columns away; and their number."""
    arr = _labels(labels)
    ny, nx = arr.shape
    steps = np.asarray(eps)
    if steps.ndim != 1 or steps.size == 0 or not np.issubdtype(steps.dtype, np.integer) or steps.min() < 1 \
            or np.unique(steps).size != steps.size:
        raise ValueError(f"eps = {eps!r} is not allowed: a non-empty list of distinct integers >= 1 (cells)")
    m = int(steps.max())
    if 2 * m >= min(ny, nx):
        raise ValueError(f"eps = {eps!r} is not allowed: the largest must be under half the shorter side "
                         f"of the {ny} x {nx} map, below {(min(ny, nx) + 1) // 2}")
    core = arr[m:ny - m, m:nx - m]
    fractions = []
    for e in steps:
        e = int(e)
        moved = (arr[m - e:ny - m - e, m:nx - m], arr[m + e:ny - m + e, m:nx - m],
                 arr[m:ny - m, m - e:nx - m - e], arr[m:ny - m, m + e:nx - m + e])
        fractions.append(np.logical_or.reduce([core != other for other in moved]).mean())
    return np.array(fractions), core.size


def uncertainty_exponent(labels, eps=None) -> UncertaintyExponent:
    """α from f(ε) ∝ ε^α over `eps` (cells; default `default_eps`), fitted where f > 0 (module docstring)."""
    arr = _labels(labels)
    steps = default_eps(arr.shape) if eps is None else eps
    if len(steps) == 0 and eps is None:
        return UncertaintyExponent(math.nan, math.nan, (), (), 0)
    fraction, n_cells = uncertain_fraction(arr, steps)
    used = fraction > 0
    x, y = np.log(np.asarray(steps, float)[used]), np.log(fraction[used])
    alpha = stderr = math.nan
    if x.size >= 2:
        dx = x - x.mean()
        alpha = float((dx * (y - y.mean())).sum() / (dx**2).sum())
        if x.size >= 3:
            residual = y - y.mean() - alpha * dx
            stderr = float(math.sqrt((residual**2).sum() / (x.size - 2) / (dx**2).sum()))
    return UncertaintyExponent(alpha, stderr, tuple(int(e) for e in steps), tuple(float(f) for f in fraction),
                               n_cells)
