"""Borders of the n_r regions of a phase diagram, computed by continuation, and the cells' agreement with them.

Three pieces, each usable alone:

- `predict` (numpy only, no JAX): stable segments and border curves in, the
  n_r they predict per cell out (`predict_n_r`, `predicted_regions`,
  `segment_intervals`, `reversing_side`); its module docstring lists the few
  attributes a curve needs, so curves held in memory will do;
- `trace`: a `CertifiedMap` (module `certified_map`: the map's arrays and the
  queries the tracer asks of them) and `BordersOptions` in, a `BordersResult`
  (curves, stable segments, branch starts) out: `trace_borders`;
- `dataset`: a phase-diagram job's store and config to those inputs
  (`map_from_dataset`, `options_from_job`), and the results to the store's
  ``border_*`` variables (`compute_borders`, `borders_dataset`,
  `agreement_summary`).

The names below load on first use, so that ``import phasejax.sweeps.borders.predict``
does not start JAX. The method and its limits: docs/jobs.md, "Borders"; docs/cycles.md, section 5.
"""

import importlib

_NAMES = {
    "StableSegment": ".predict", "is_duplicate": ".predict", "predict_n_r": ".predict",
    "predicted_regions": ".predict", "reversing_side": ".predict", "segment_intervals": ".predict",
    "stability_passed_on": ".predict", "stable_segments": ".predict",
    "Candidate": ".certified_map", "CertifiedMap": ".certified_map",
    "BordersOptions": ".trace", "BordersResult": ".trace", "label_from_map": ".trace",
    "reversal_labelled": ".trace", "trace_borders": ".trace",
    "agreement_summary": ".dataset", "borders_dataset": ".dataset", "compute_borders": ".dataset",
    "map_from_dataset": ".dataset", "options_from_job": ".dataset",
}

__all__ = sorted(_NAMES)


def __getattr__(name):
    if name in _NAMES:
        return getattr(importlib.import_module(_NAMES[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_NAMES))
