"""A zarr store written tile by tile, so that a killed job resumes.

The store is created once, whole, from a template dataset (every variable at
its final shape, filled with its fill value) and the resolved job config. Each
tile is then written into its region along the tile dimension, and only after
that is it marked done, together with the class registry as it stands, in the
store's attributes. A rerun of the same job opens the store, skips the tiles
marked done, restores the registry and goes on; a tile interrupted half-way
is simply computed again (the computation is deterministic). When every tile
is in, `finish` adds the variables derived from all tiles and marks the
dataset complete.

A store made by a different job config is never reused: that is an error,
not a silent overwrite.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import xarray as xr
import zarr

from ..config import ConfigError


# zarr format 2: its fixed-length string type (class names) is specified; format 3's is not yet
ZARR_FORMAT = 2


def _attrs(path: Path) -> dict:
    return dict(zarr.open_group(str(path), mode="r").attrs)


class TileStore:
    """One job's dataset on disk, `n_tiles` regions along `tile_dim`."""

    def __init__(self, path: Path, tile_dim: str, n_tiles: int):
        self.path = Path(path)
        self.tile_dim = tile_dim
        self.n_tiles = n_tiles

    @classmethod
    def open_or_create(cls, path: Path, make_template, tile_dim: str, n_tiles: int, config: dict,
                       registry: dict) -> TileStore:
        """Open the store of this config at `path`, or create it from
        `make_template()` (called only when the store has to be made)."""
        store = cls(path, tile_dim, n_tiles)
        config_json = json.dumps(config, sort_keys=True)
        if store.path.exists():
            try:
                attrs = _attrs(store.path)
            except Exception:  # noqa: BLE001  (an unreadable store is one that was never finished creating)
                attrs = {}
            if "config" not in attrs or "tiles_done" not in attrs:
                shutil.rmtree(store.path)  # creation itself was interrupted: nothing of value there
            elif attrs["config"] != config_json:
                raise ConfigError(f"{store.path} holds the result of a different job config: remove it, "
                                  "or write this job elsewhere with --out")
            else:
                return store
        template = make_template().copy()
        template.attrs.update(config=config_json, tiles_done=[False] * n_tiles,
                              registry=json.dumps(registry), complete=False)
        store.path.parent.mkdir(parents=True, exist_ok=True)
        template.to_zarr(store.path, mode="w", consolidated=False, zarr_format=ZARR_FORMAT)
        return store

    @property
    def attrs(self) -> dict:
        return _attrs(self.path)

    @property
    def tiles_done(self) -> list[bool]:
        return list(self.attrs["tiles_done"])

    @property
    def registry(self) -> dict:
        return json.loads(self.attrs["registry"])

    @property
    def complete(self) -> bool:
        return bool(self.attrs.get("complete", False))

    def _lazy(self) -> xr.Dataset:
        return xr.open_zarr(self.path, consolidated=False)

    def write_tile(self, tile: int, region: slice, data: dict[str, np.ndarray], registry: dict) -> None:
        """Write one tile's arrays (name -> values over the region, in the stored
        variable's dimensions) into their region, then mark the tile done."""
        stored = self._lazy()
        xr.Dataset({name: (stored[name].dims, values) for name, values in data.items()}).to_zarr(
            self.path, region={self.tile_dim: region}, consolidated=False)
        group = zarr.open_group(str(self.path), mode="r+")
        attrs = group.attrs.asdict()
        attrs["tiles_done"] = [bool(d) or k == tile for k, d in enumerate(attrs["tiles_done"])]
        attrs["registry"] = json.dumps(registry)
        # one atomic write (zarr writes a temporary file and renames it): `attrs.update`
        # would write key by key, and a kill between the two left a tile marked done
        # with the registry of before it, so its labels named the wrong classes
        group.attrs.put(attrs)

    def read(self) -> xr.Dataset:
        return self._lazy().load()

    def read_index(self, index: int, names: list[str]) -> xr.Dataset:
        """Variables `names` at one position of the tile dimension (only that is read)."""
        return self._lazy()[names].isel({self.tile_dim: index}).load()

    def result(self, derive) -> xr.Dataset:
        """The finished dataset: `derive(stored)`'s variables added once, when every tile is in."""
        return self.read() if self.complete else self.finish(derive(self.read()))

    def finish(self, derived: xr.Dataset) -> xr.Dataset:
        """Add the variables derived from all tiles, mark the dataset complete."""
        derived = derived.copy()
        derived.attrs = self.attrs | {"complete": True}  # appending replaces the group's attributes
        derived.to_zarr(self.path, mode="a", consolidated=False)
        zarr.consolidate_metadata(str(self.path))
        return open_dataset(self.path)


def open_dataset(path: str | Path) -> xr.Dataset:
    """A finished job's dataset (zarr folder or NetCDF file), loaded into memory."""
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"{path}: no such dataset")
    if path.is_dir():
        ds = xr.open_zarr(path, consolidated=False).load()
    else:
        ds = xr.open_dataset(path).load()
        for key in ("grid_dims", "tiles_done"):  # NetCDF attributes hold lists as JSON text
            if isinstance(ds.attrs.get(key), str):
                ds.attrs[key] = json.loads(ds.attrs[key])
    if not ds.attrs.get("complete", False) and "tiles_done" in ds.attrs:
        done = np.asarray(ds.attrs["tiles_done"], dtype=bool)
        raise ConfigError(f"{path}: the job is not finished ({done.sum()} of {done.size} tiles): rerun it to resume")
    return ds


def export_netcdf(ds: xr.Dataset, path: Path) -> Path:
    """Write `ds` as NetCDF (scipy's NetCDF3 writer: no extra dependency); bools as int8."""
    out = ds.copy()
    for name, var in out.variables.items():
        if var.dtype == bool:
            out[name] = var.astype(np.int8)
            out[name].attrs["flag"] = "boolean stored as 0/1"
    for key, value in list(out.attrs.items()):
        if isinstance(value, bool):
            out.attrs[key] = int(value)
        elif isinstance(value, list):
            out.attrs[key] = json.dumps(value)
    out.to_netcdf(path, engine="scipy")
    return path
