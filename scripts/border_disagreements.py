"""List the cells of a finished phase diagram whose certified n_r disagrees with the
n_r predicted from its border curves, each with the likeliest reason.

    python scripts/border_disagreements.py results/fig2_phase_diagram/fig2_phase_diagram.zarr \
        docs/figures/fig2_border_disagreements.json

Only cells not near a boundary are listed (those the agreement counts). The reasons:

- ``reversing``: predicted, but the mode's cycle is there as ``backforth_drifting`` (v_b
  changes sign): a reversal curve bounds it, not computed or not reaching this cell;
- ``no_border``: the cell holds a stable rolling mode whose family has no computed border;
- ``beyond``: predicted, but the map finds no such mode (a curve followed past where the
  region really ends: a curve stopping, or one meeting another border);
- ``short``: a continued mode's region not reached (its curves stop short of this row).
"""

from __future__ import annotations

import collections
import json
import sys

import numpy as np
import xarray as xr

REASONS = {
    "reversing": "predicted where the cycle is back-and-forth drifting (v_b changes sign): "
                 "the reversal curve bounding it is not computed or does not reach this cell",
    "no_border": "a stable mode whose family has no computed border",
    "beyond": "predicted where the map finds none: a curve followed past where the region ends",
    "short": "a continued mode's region not reached: its border curves stop short of this row",
}


def disagreements(ds: xr.Dataset) -> dict:
    names = [str(n) for n in ds["class"].values]
    cls, cert = ds["attractor_class"].values, ds["attractor_certified"].values
    computed = {s["label"] for s in json.loads(ds["border_curve"].attrs["segments"])}
    rows, cols = ds["n_r"].dims
    cells = []
    for i, j in np.argwhere((ds["border_agreement"].values == 0) & ~ds["near_boundary"].values):
        held = [names[c] for c, v in zip(cls[i, j], cert[i, j]) if c >= 0 and v == 1]
        rolling = sorted({n.split(" ")[1] for n in held if n.startswith("rolling ")})
        n_r, predicted = int(ds["n_r"].values[i, j]), int(ds["border_n_r"].values[i, j])
        if predicted > n_r:
            winding_backforth = any(n.startswith("backforth_drifting ") and not n.split(" ")[1].startswith("0:")
                                    for n in held)
            reason = "reversing" if winding_backforth else "beyond"
        else:
            missing = [m for m in rolling if m not in computed]
            reason = "no_border" if missing else "short"
        cells.append({rows: float(ds[rows].values[i]), cols: float(ds[cols].values[j]), "n_r": n_r,
                      "predicted": predicted, "modes": rolling, "reason": reason})
    calm = int((~ds["near_boundary"].values).sum())
    return {"compared": calm, "agree": calm - len(cells),
            "reasons": {REASONS[k]: v for k, v in collections.Counter(c["reason"] for c in cells).items()},
            "cells": cells}


if __name__ == "__main__":
    result = disagreements(xr.open_zarr(sys.argv[1]))
    result = {"dataset": sys.argv[1].split("/")[-1], **result}
    text = json.dumps(result, indent=1)
    if len(sys.argv) > 2:
        with open(sys.argv[2], "w") as f:
            f.write(text + "\n")
    print(json.dumps({k: v for k, v in result.items() if k != "cells"}, indent=1))
