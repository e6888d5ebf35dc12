"""The certified map as the border tracer reads it: numpy arrays over (row, column, slot).

A `CertifiedMap` holds what `trace.trace_borders` needs of a finished phase
diagram, and nothing of a store: the two swept parameters (rows first, the
second parameter of the border curves; columns the first, continued along
the branches) and whether each is log-spaced; per cell and slot the class
index (−1 in an empty slot), whether the entry is certified stable, its
direction (±1), basin fraction, refined state and period; and the classes as
records (`sweeps.classes.AttractorClass`). `dataset.map_from_dataset` builds one
from a stored dataset; a notebook builds one from its own arrays.

Its queries are the tracer's: where branches may start (`candidates`), the
label of a cell's stable rolling cycle of a given period (`label_at`), and the
modes the map holds in enough cells (`auto_modes`).
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np

from ...attractors.kinds import Kind
from ...errors import ParameterError
from ..classes import AttractorClass


class Candidate(NamedTuple):
    """A certified stable entry to start a branch from: cell (`row`, `col`), its `slot`, its
    mode's p:q `label`, and whether it rolls (`rolls` False: a winding back-and-forth
    drifting entry, the same family of cycles where v_b changes sign)."""

    row: int
    col: int
    slot: int
    label: str
    rolls: bool


@dataclasses.dataclass(frozen=True, eq=False)
class CertifiedMap:
    """A certified phase diagram in memory (module docstring). `rows`, `cols`: the swept
    parameters' names; `row_values`, `col_values`: their axes; `logspace`: (rows, cols) whether
    each axis is log-spaced. Per (row, col, slot): `attractor_class` (int, −1 empty),
    `stable` (bool: certified stable), `direction` (±1), `fraction` (basin fraction),
    `period` (s); `state` (row, col, slot, coordinate). `classes[k]` is class k."""

    rows: str
    cols: str
    row_values: np.ndarray
    col_values: np.ndarray
    attractor_class: np.ndarray
    stable: np.ndarray
    direction: np.ndarray
    fraction: np.ndarray
    period: np.ndarray
    state: np.ndarray
    classes: tuple[AttractorClass, ...]
    logspace: tuple[bool, bool] = (False, False)

    def __post_init__(self):
        put = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731  (a frozen record)
        for name in ("row_values", "col_values"):
            axis = np.asarray(getattr(self, name), dtype=float)
            if axis.ndim != 1 or not axis.size or not np.all(np.isfinite(axis)):
                raise ParameterError(name, getattr(self, name), "a non-empty 1-D array of finite numbers")
            put(name, axis)
        shape = (self.row_values.size, self.col_values.size)
        cls = np.asarray(self.attractor_class)
        if cls.ndim != 3 or cls.shape[:2] != shape or not np.issubdtype(cls.dtype, np.integer):
            raise ParameterError("attractor_class", f"array of {cls.dtype} {cls.shape}",
                                 f"an integer array of shape ({shape[0]}, {shape[1]}, slots)")
        put("attractor_class", cls)
        for name, dtype in (("stable", bool), ("direction", None), ("fraction", float), ("period", float)):
            value = np.asarray(getattr(self, name), dtype=dtype)
            if value.shape != cls.shape:
                raise ParameterError(name, f"array of shape {value.shape}", f"of attractor_class's shape {cls.shape}")
            put(name, value)
        state = np.asarray(self.state, dtype=float)
        if state.ndim != 4 or state.shape[:3] != cls.shape:
            raise ParameterError("state", f"array of shape {state.shape}",
                                 f"of shape {cls.shape + ('coordinate',)}")
        put("state", state)
        classes = tuple(self.classes)
        if not all(isinstance(c, AttractorClass) for c in classes):
            raise ParameterError("classes", classes, "a sequence of sweeps.classes.AttractorClass records")
        if cls.size and int(cls.max()) >= len(classes):
            raise ParameterError("attractor_class", int(cls.max()), f"< {len(classes)} (the number of classes)")
        put("classes", classes)
        logspace = tuple(bool(v) for v in self.logspace)
        if len(logspace) != 2:
            raise ParameterError("logspace", self.logspace, "two booleans, (rows, cols)")
        put("logspace", logspace)

    @property
    def axes(self) -> dict[str, np.ndarray]:
        """Parameter name → axis, rows first."""
        return {self.rows: self.row_values, self.cols: self.col_values}

    def candidates(self, labels, start: dict | None = None) -> list[Candidate]:
        """Entries to start branches from: the certified stable entries (direction +1) of the
        modes `labels` that wind, rolling or back-and-forth drifting (rolls False: the same
        cycles where v_b changes sign, whose branch meets the rolling region at a reversal),
        largest basin first, or, with `start` (parameter name → value), nearest that point first
        (distance in each axis's range)."""
        unknown = sorted(set(start or ()) - set(self.axes))
        if unknown:
            raise ParameterError("start", start, f"a point of the map's parameters ({self.rows}, {self.cols}) only, "
                                                 f"not {', '.join(unknown)}")
        classes = self.classes
        label_of = {k: c.label for k, c in enumerate(classes)
                    if c.kind in (Kind.ROLLING, Kind.BACKFORTH_DRIFTING) and c.rank == 1 and not c.direction
                    and c.label in labels}
        cls = self.attractor_class
        ok = np.isin(cls, list(label_of)) & self.stable & (self.direction > 0)
        hits = np.argwhere(ok)
        if start:
            key = sum(((axis[hits[:, k]] - start[name]) / np.ptp(axis)) ** 2
                      for k, (name, axis) in enumerate(self.axes.items()) if name in start)
        else:
            key = -self.fraction[ok]
        order = hits[np.argsort(key, kind="stable")]
        return [Candidate(int(i), int(j), int(s_), label_of[int(cls[i, j, s_])],
                          classes[int(cls[i, j, s_])].kind is Kind.ROLLING)
                for i, j, s_ in order]

    def label_at(self, row: int, col: int, period: float, tol: float = 0.02) -> str | None:
        """The p:q of the cell's certified stable rolling entry whose period is `period` (to `tol`
        relative), or None."""
        for s_, c in enumerate(self.attractor_class[row, col]):
            if c >= 0 and self.classes[c].kind is Kind.ROLLING and self.stable[row, col, s_] \
                    and abs(float(self.period[row, col, s_]) - period) <= tol * period:
                return self.classes[c].label
        return None

    def auto_modes(self, min_cells: int) -> list[str]:
        """The 1:M rolling modes certified stable in at least `min_cells` cells, by M."""
        out = []
        for k, c in enumerate(self.classes):
            if c.kind is not Kind.ROLLING or c.p != 1 or c.rank != 1 or c.direction:
                continue
            if int(((self.attractor_class == k) & self.stable).any(axis=-1).sum()) >= min_cells:
                out.append(c.label)
        return sorted(set(out), key=lambda lab: int(lab.split(":")[1]))

