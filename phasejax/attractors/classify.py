"""From features to a kind: the vocabulary of docs/model.md, "Modes".

Kinds: ``fixpoint``; ``cycle`` (p = 0, v_b ≡ 0, e.g. the 0:1 on mode);
``rolling`` (p ≠ 0, v_b never changes sign); ``backforth_stationary`` (p = 0,
v_b changes sign); ``backforth_drifting`` (p ≠ 0, v_b changes sign);
``quasiperiodic`` and ``chaotic`` (bounded, not periodic within the budget:
told apart by the largest Lyapunov exponent); ``unresolved`` (did not settle,
or the solver ran out of steps); ``diverged`` (non-finite, or a ball left
its rod).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..flow import Status
from .detect import VELOCITY_TOL, Features

KINDS = ("fixpoint", "cycle", "rolling", "backforth_stationary", "backforth_drifting",
         "quasiperiodic", "chaotic", "unresolved", "diverged")
PERIODIC_KINDS = ("fixpoint", "cycle", "rolling", "backforth_stationary", "backforth_drifting")


@dataclasses.dataclass
class Outcome:
    """Where one initial condition went."""

    kind: str
    features: Features
    p: int | None = None
    q: int | None = None
    direction: int = 0
    status: int = 0  # how its integration ended (flow.Status: 0 ok, 1 max_steps, 2 non_finite, 3 off_rod, ...)

    @property
    def label(self) -> str | None:
        return None if self.p is None else f"{abs(self.p)}:{self.q}"


def from_status(status: int, features: Features) -> Outcome:
    kind = "diverged" if status in (Status.NON_FINITE, Status.OFF_ROD) else "unresolved"
    return Outcome(kind, features, status=int(status))


def classify_settled(f: Features) -> Outcome:
    """Kind, p, q, direction of a trajectory whose window was a fixpoint or periodic."""
    if f.kind == "fixpoint":
        return Outcome("fixpoint", f, p=0, q=0)
    direction = int(np.sign(f.p))
    if f.p == 0:
        kind = "backforth_stationary" if f.v_changes_sign else "cycle"
    else:
        kind = "backforth_drifting" if f.v_changes_sign else "rolling"
    return Outcome(kind, f, p=f.p, q=f.q, direction=direction)


def classify_unsettled(f: Features, lyapunov: float, lyapunov_tol: float) -> Outcome:
    """A trajectory still not periodic at the end of the budget.

    Chaotic if its largest Lyapunov exponent exceeds `lyapunov_tol`; else
    quasi-periodic if its Poincaré returns have stopped converging (the
    earlier half of the window recurs no worse than twice as badly as the
    later half: a torus, not a slow approach to a cycle); else unresolved."""
    direction = int(np.sign(f.mean_velocity)) if abs(f.mean_velocity) > VELOCITY_TOL else 0
    if not math.isfinite(lyapunov):
        return Outcome("unresolved", f)
    if lyapunov > lyapunov_tol:
        return Outcome("chaotic", f, direction=direction)
    if math.isfinite(f.return_error) and f.return_error_early < 2.0 * f.return_error:
        return Outcome("quasiperiodic", f, direction=direction)
    return Outcome("unresolved", f)
