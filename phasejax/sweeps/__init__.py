"""Sweeps: phase diagrams over parameter grids and basin maps over slices of
initial conditions, computed tile by tile into resumable zarr stores.

The names load on first use, so that importing a light submodule (``sweeps.cost``
for ``phasejax validate``) does not start JAX."""

import importlib

_NAMES = {"run_basins": ".basins", "run_phase_diagram": ".phase_diagram", "export_netcdf": ".store",
          "open_dataset": ".store"}

__all__ = ["export_netcdf", "open_dataset", "run_basins", "run_job", "run_phase_diagram"]


def __getattr__(name):
    if name in _NAMES:
        return getattr(importlib.import_module(_NAMES[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def run_job(job, directory, *, log=print, progress=None, restart=False):
    """Run (or resume) a validated job into `directory`; returns (dataset, summary).

    `progress(done, total, trajectories_per_s, eta_s)`, if given, is called after every tile
    (cells of a phase diagram, pixels of a basin map) instead of logging a line per tile.
    `restart`: remove the job's store if there is one and compute it afresh (a resume is
    refused where the store was made by another phasejax version or model source)."""
    from .basins import run_basins
    from .phase_diagram import run_phase_diagram

    runner = run_phase_diagram if job.kind == "phase_diagram" else run_basins
    return runner(job, directory, log=log, progress=progress, restart=restart)
