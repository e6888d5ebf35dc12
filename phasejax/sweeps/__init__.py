"""Sweeps: phase diagrams over parameter grids and basin maps over slices of
initial conditions, computed tile by tile into resumable zarr stores."""

from .basins import run_basins
from .phase_diagram import run_phase_diagram
from .store import export_netcdf, open_dataset

__all__ = ["export_netcdf", "open_dataset", "run_basins", "run_job", "run_phase_diagram"]


def run_job(job, directory, *, log=print, progress=None):
    """Run (or resume) a validated job into `directory`; returns (dataset, summary).

    `progress(done, total, trajectories_per_s, eta_s)`, if given, is called after every tile
    (cells of a phase diagram, pixels of a basin map) instead of logging a line per tile."""
    runner = run_phase_diagram if job.kind == "phase_diagram" else run_basins
    return runner(job, directory, log=log, progress=progress)
