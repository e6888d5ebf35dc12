"""The tile loop both sweep kinds run: a phase diagram (`phase_diagram.py`) and a
basin map (`basins.py`) are each a `TiledSweep`, which says what a tile is and
what it stores; `run_tiles` does the rest, the same for both (docs/jobs.md,
"Resuming"):

- open the job's zarr store, or resume it (`store.TileStore`: the template is
  written once, each finished tile together with the class registry as it
  stands in one attribute write);
- skip the tiles the store has, compute the others in order on the job's
  executor (one is started only if a tile is left), checking for a lost
  Ctrl-C before each (`phasejax/interrupt.py`);
- report each tile: a `progress(done, total, trajectories/s, ETA s)` call, or a
  log line;
- finish the store (the sweep's derived variables) and time the run.

Counts are in the sweep's *cells*: grid cells of a phase diagram, pixels of a
basin map; a tile is a block of whole rows of `row_size` cells.
"""

from __future__ import annotations

import abc
import dataclasses
import math
import time
from pathlib import Path

import xarray as xr

from ..interrupt import check as check_interrupt
from .classes import ClassRegistry
from .executors import executor_for
from .store import TileStore, remove_store, store_lock


class TiledSweep(abc.ABC):
    """What one sweep kind contributes to `run_tiles`.

    `job`: the validated job; `tiles`: the row ranges of each tile, in order;
    `row_size`: cells per row; `tiled_dim`: the dataset dimension of rows;
    `fold_mirror`: whether its class registry folds mirror images."""

    job: object
    tiles: list[range]
    row_size: int
    tiled_dim: str
    fold_mirror: bool

    @abc.abstractmethod
    def template(self) -> xr.Dataset:
        """The dataset as first written: every variable at its fill value."""

    @abc.abstractmethod
    def compute(self, rows: range, executor, registry: ClassRegistry, store: TileStore) -> tuple[dict, int]:
        """The tile's stored arrays (rows first) and the number of trajectories integrated."""

    def skipped(self, rows: range) -> None:
        """Called for a tile the store already has (a resumed run)."""

    @abc.abstractmethod
    def finish(self, stored: xr.Dataset, registry: ClassRegistry, log) -> xr.Dataset:
        """What is added to the store once every tile is in."""

    @abc.abstractmethod
    def tile_line(self, tile: int, cells_done: int, total: int, computed_now: int, rate: float, eta: float) -> str:
        """The log line after tile `tile` (from 0)."""


@dataclasses.dataclass
class TileRun:
    """What `run_tiles` did: the store's `path`, the tiles computed in this run
    (`tiles_computed_now`), the trajectories it integrated, and its wall time
    (from the opened store, template written, to the finished dataset)."""

    path: Path
    tiles_computed_now: int
    trajectories: int
    wall: float


def run_tiles(sweep: TiledSweep, directory, *, log=print, progress=None, restart=False) -> tuple[xr.Dataset, TileRun]:
    """Compute (or resume) `sweep` into `directory`/<job name>.zarr; the finished dataset and the run.
    The store is locked for the run (a second run into it refuses); `restart` removes it first."""
    path = Path(directory) / f"{sweep.job.name}.zarr"
    with store_lock(path):
        if restart:
            remove_store(path)
        return _run_tiles(sweep, path, log, progress)


def _run_tiles(sweep: TiledSweep, path: Path, log, progress) -> tuple[xr.Dataset, TileRun]:
    from ..config import resolved
    from .provenance import resume_fingerprint

    job, tiles, row_size = sweep.job, sweep.tiles, sweep.row_size
    store = TileStore.open_or_create(path, sweep.template, sweep.tiled_dim, len(tiles), resolved(job),
                                     ClassRegistry(fold_mirror=sweep.fold_mirror).as_dict(),
                                     tile_size=len(tiles[0]),  # rows per tile (the store clamps it to the rows)
                                     fingerprint=resume_fingerprint(job))
    registry = ClassRegistry.from_dict(store.registry)
    done = store.tiles_done
    total = sum(len(rows) for rows in tiles) * row_size
    start, trajectories, computed = time.perf_counter(), 0, 0  # the clock starts once the store is open
    if progress is not None:
        progress(sum(len(tiles[k]) for k in range(len(tiles)) if done[k]) * row_size, total, math.nan, math.nan)
    with executor_for(job.executor, needed=not all(done)) as executor:
        for t, rows in enumerate(tiles):
            check_interrupt()  # a Ctrl-C whose exception was lost (phasejax/interrupt.py)
            if done[t]:
                sweep.skipped(rows)
                continue
            arrays, n_trajectories = sweep.compute(rows, executor, registry, store)
            store.write_tile(t, slice(rows[0], rows[-1] + 1), arrays, registry.as_dict())
            trajectories += n_trajectories
            computed += len(rows) * row_size
            elapsed = time.perf_counter() - start
            left = sum(len(tiles[k]) for k in range(t + 1, len(tiles)) if not done[k]) * row_size
            eta = elapsed / computed * left
            if progress is not None:
                progress(total - left, total, trajectories / elapsed, eta)
            else:
                log(sweep.tile_line(t, total - left, total, computed, trajectories / elapsed, eta))
    ds = store.result(lambda stored: sweep.finish(stored, registry, log))
    return ds, TileRun(path, sum(1 for d in done if not d), trajectories, time.perf_counter() - start)
