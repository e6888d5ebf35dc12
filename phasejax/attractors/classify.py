"""From features to a kind (`kinds.Kind`: the vocabulary of docs/model.md, "Modes")."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..flow import Status
from .detect import VELOCITY_TOL, Features
from .kinds import Kind


@dataclasses.dataclass
class Outcome:
    """Where one initial condition went."""

    kind: Kind
    features: Features
    p: int | None = None
    q: int | None = None
    direction: int = 0
    status: int = 0  # how its integration ended (flow.Status: 0 ok, 1 max_steps, 2 non_finite, 3 off_rod, ...)

    def __post_init__(self):
        self.kind = Kind(self.kind)

    @property
    def label(self) -> str | None:
        return None if self.p is None else f"{abs(self.p)}:{self.q}"


def from_status(status: int, features: Features) -> Outcome:
    kind = Kind.DIVERGED if status in (Status.NON_FINITE, Status.OUTSIDE_DOMAIN) else Kind.UNRESOLVED
    return Outcome(kind, features, status=int(status))


def classify_settled(f: Features) -> Outcome:
    """Kind, p, q, direction of a trajectory whose window was a fixpoint or periodic."""
    if f.kind == "fixpoint":
        return Outcome(Kind.FIXPOINT, f, p=0, q=0)
    direction = int(np.sign(f.p))
    if f.p == 0:
        kind = Kind.BACKFORTH_STATIONARY if f.v_changes_sign else Kind.CYCLE
    else:
        kind = Kind.BACKFORTH_DRIFTING if f.v_changes_sign else Kind.ROLLING
    return Outcome(kind, f, p=f.p, q=f.q, direction=direction)


def classify_unsettled(f: Features, lyapunov: float, lyapunov_tol: float) -> Outcome:
    """A trajectory still not periodic at the end of the budget.

    Chaotic if its largest Lyapunov exponent exceeds `lyapunov_tol`; else
    quasi-periodic if its Poincaré returns have stopped converging (the
    earlier half of the window recurs no worse than twice as badly as the
    later half: a torus, not a slow approach to a cycle); else unresolved."""
    direction = int(np.sign(f.mean_velocity)) if abs(f.mean_velocity) > VELOCITY_TOL else 0
    if not math.isfinite(lyapunov):
        return Outcome(Kind.UNRESOLVED, f)
    if lyapunov > lyapunov_tol:
        return Outcome(Kind.CHAOTIC, f, direction=direction)
    if math.isfinite(f.return_error) and f.return_error_early < 2.0 * f.return_error:
        return Outcome(Kind.QUASIPERIODIC, f, direction=direction)
    return Outcome(Kind.UNRESOLVED, f)
