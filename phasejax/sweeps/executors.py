"""Where a tile's catalogues are computed.

An executor maps the cells of one tile (their parameter points and initial
conditions) to their catalogues; the sweep does the rest (classes, storage,
seeding) in the calling process. Tiles run one after the other either way:
a row is seeded from the row before.

- `LocalExecutor`: every cell of the tile in one batch, in this process,
  over all cores (one XLA host device per core).
- `DaskExecutor`: the tile's cells cut into one contiguous part per worker of
  a Dask distributed cluster, each part one batch on its worker. Results equal
  the local executor's up to round-off: a trajectory's arithmetic depends on
  the batch it is padded into, and initial conditions on a basin boundary may
  then go either way (such cells are flagged near_boundary).
"""

from __future__ import annotations

import abc
import contextlib

import numpy as np

from ..attractors import catalogue_cells


def _remote_catalogues(*args, **kwargs):
    """`catalogue_cells` as a Dask task (with the worker-loss test hook of `faults`)."""
    from . import faults

    faults.worker_task()
    return catalogue_cells(*args, **kwargs)


class AbstractExecutor(abc.ABC):
    @abc.abstractmethod
    def catalogues(self, model, cell_params: list, cell_y0: list, *, seed, options, certify=True) -> list:
        """One `Catalogue` per cell (certified unless `certify` is false)."""

    def close(self) -> None:
        """Release what the executor holds (workers, connections)."""


class LocalExecutor(AbstractExecutor):
    def catalogues(self, model, cell_params, cell_y0, *, seed, options, certify=True):
        return catalogue_cells(model, cell_params, cell_y0, seed=seed, options=options, certify=certify)


class DaskExecutor(AbstractExecutor):
    """`address` of a running scheduler, or None for a local cluster of
    `n_workers` (`processes=False`: threads in this process, for tests)."""

    def __init__(self, address: str | None = None, n_workers: int = 2, processes: bool = True):
        try:
            from distributed import Client, LocalCluster
        except ImportError as err:
            from ..config import ConfigError

            raise ConfigError('executor.kind = \'dask\' needs Dask distributed: pip install ".[dask]" '
                              f"({err})") from None
        if address is None:
            self._cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=processes,
                                         dashboard_address=None)
            self.client = Client(self._cluster)
        else:
            self._cluster = None
            self.client = Client(address)

    def catalogues(self, model, cell_params, cell_y0, *, seed, options, certify=True):
        workers = max(1, len(self.client.scheduler_info()["workers"]))
        parts = [p for p in np.array_split(np.arange(len(cell_params)), workers) if len(p)]
        futures = [self.client.submit(_remote_catalogues, model, [cell_params[c] for c in part],
                                      [cell_y0[c] for c in part], seed=seed, options=options, certify=certify,
                                      pure=False)
                   for part in parts]
        return [cat for part in self.client.gather(futures) for cat in part]

    def close(self) -> None:
        if self._cluster is not None:
            self.client.shutdown()  # scheduler and workers first, then this client: no dangling comms
            self._cluster.close(timeout=30)
        else:
            self.client.close(timeout=30)


@contextlib.contextmanager
def executor_for(config, needed: bool = True):
    """The executor a job's `executor` section names, closed on leaving; None
    if `needed` is false (every tile already done: no cluster is started)."""
    executor = make_executor(config) if needed else None
    try:
        yield executor
    finally:
        if executor is not None:
            executor.close()


def make_executor(config) -> AbstractExecutor:
    """The executor a job's `executor` section names."""
    if config.kind == "local":
        return LocalExecutor()
    return DaskExecutor(config.address, config.n_workers, config.processes)
