"""The kinds of outcome an initial condition can have: the vocabulary of docs/model.md, "Modes".

``fixpoint``; ``cycle`` (p = 0, v_b ≡ 0, e.g. the 0:1 on mode); ``rolling``
(p ≠ 0, v_b never changes sign); ``backforth_stationary`` (p = 0, v_b changes
sign); ``backforth_drifting`` (p ≠ 0, v_b changes sign); ``quasiperiodic`` and
``chaotic`` (bounded, not periodic within the budget: told apart by the
largest Lyapunov exponent); ``unresolved`` (did not settle, or the solver ran
out of steps); ``diverged`` (non-finite, or a ball left its rod).

`Kind` is a `str` enum: a kind compares equal to its name, and formats, is
stored (zarr, NetCDF) and written to JSON as that name, so datasets and
catalogues read the same as when kinds were plain strings. The groupings the
layers above ask about (which kinds are periodic orbits, which are no
attractor at all, ...) are its properties, so that each is defined once here.
This module imports nothing of phasejax: every layer may use it.
"""

from __future__ import annotations

import enum


class Kind(enum.StrEnum):
    FIXPOINT = "fixpoint"
    CYCLE = "cycle"
    ROLLING = "rolling"
    BACKFORTH_STATIONARY = "backforth_stationary"
    BACKFORTH_DRIFTING = "backforth_drifting"
    QUASIPERIODIC = "quasiperiodic"
    CHAOTIC = "chaotic"
    UNRESOLVED = "unresolved"
    DIVERGED = "diverged"

    @property
    def is_periodic(self) -> bool:
        """A periodic orbit (not a fixpoint): what shooting and Floquet multipliers apply to."""
        return self in _PERIODIC

    @property
    def is_settled(self) -> bool:
        """A fixpoint or a periodic orbit: the trajectory's window repeated, it has a p:q."""
        return self is Kind.FIXPOINT or self in _PERIODIC

    @property
    def is_irregular(self) -> bool:
        """Bounded but not periodic within the budget (quasi-periodic or chaotic)."""
        return self in (Kind.QUASIPERIODIC, Kind.CHAOTIC)

    @property
    def is_attractor(self) -> bool:
        """False for ``unresolved`` and ``diverged``: bins of initial conditions that reached none."""
        return self not in (Kind.UNRESOLVED, Kind.DIVERGED)

    @property
    def is_backforth(self) -> bool:
        """v_b changes sign over a period (counted in n_backforth)."""
        return self in (Kind.BACKFORTH_STATIONARY, Kind.BACKFORTH_DRIFTING)

    @property
    def is_nonrolling(self) -> bool:
        """At rest or swinging in place with v_b ≡ 0 (counted in n_nonrolling)."""
        return self in (Kind.FIXPOINT, Kind.CYCLE)


_PERIODIC = frozenset({Kind.CYCLE, Kind.ROLLING, Kind.BACKFORTH_STATIONARY, Kind.BACKFORTH_DRIFTING})
