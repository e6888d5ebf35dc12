"""Phase-diagram snapshots: a small job's result as JSON, and the comparison CI makes.

The rule: n_r and the set of attractor classes present must match exactly in
every cell that neither the stored nor the recomputed run flags
`near_boundary` (some random initial condition unresolved, or some attractor
reached by at most `phase_diagram.FEW` of them: whether such an attractor is
found depends on sampling and on round-off, which differs between CPUs).
Flagged cells are reported, not compared.
"""

from __future__ import annotations

import numpy as np
import xarray as xr


def snapshot(ds: xr.Dataset) -> dict:
    """The comparable content of a finished phase-diagram dataset."""
    names = [str(n) for n in ds["class"].values]
    row, col = ds.attrs["grid_dims"]
    cells = []
    for i, a in enumerate(ds[row].values):
        for j, b in enumerate(ds[col].values):
            found = ds["found"].values[i, j]
            cells.append({row: float(a), col: float(b), "n_r": int(ds["n_r"].values[i, j]),
                          "classes": sorted(n for n, f in zip(names, found) if f),
                          "near_boundary": bool(ds["near_boundary"].values[i, j]),
                          "labels": [names[k] for k in ds["label"].values[i, j]]})
    return {"job": ds.attrs["job_name"], "grid_dims": [row, col], "cells": cells}


def compare(stored: dict, fresh: dict) -> tuple[list[str], int]:
    """Differences in the cells not flagged near a boundary, and how many cells were compared."""
    problems, compared = [], 0
    if len(stored["cells"]) != len(fresh["cells"]):
        return [f"grid changed: {len(stored['cells'])} stored cells, {len(fresh['cells'])} now"], 0
    row, col = stored["grid_dims"]
    for old, new in zip(stored["cells"], fresh["cells"]):
        where = f"cell {row} = {old[row]:g}, {col} = {old[col]:g}"
        if not (np.isclose(old[row], new[row]) and np.isclose(old[col], new[col])):
            problems.append(f"{where}: grid point moved to ({new[row]:g}, {new[col]:g})")
            continue
        if old["near_boundary"] or new["near_boundary"]:
            continue
        compared += 1
        if old["n_r"] != new["n_r"]:
            problems.append(f"{where}: n_r {old['n_r']} -> {new['n_r']}")
        if old["classes"] != new["classes"]:
            lost = sorted(set(old["classes"]) - set(new["classes"]))
            gained = sorted(set(new["classes"]) - set(old["classes"]))
            problems.append(f"{where}: classes lost {lost}, gained {gained}")
    return problems, compared


def label_agreement(stored: dict, fresh: dict) -> float:
    """Fraction of initial conditions that reach the same class, in the cells compared
    (basin boundaries may still move an initial condition or two)."""
    same = total = 0
    for old, new in zip(stored["cells"], fresh["cells"]):
        if old["near_boundary"] or new["near_boundary"]:
            continue
        same += sum(a == b for a, b in zip(old["labels"], new["labels"]))
        total += len(old["labels"])
    return same / max(total, 1)
