"""A zarr store written tile by tile, so that a killed job resumes.

Every state a kill can leave is one of three: no store, a valid store with
some tiles done, or a finished store (docs/reliability.md):

- **Creation** builds the whole store (every variable's metadata at its final
  shape, the resolved config and ``tiles_done`` in the attributes) under a
  temporary name beside it and renames it into place: the store appears whole
  or not at all. The tiled variables' chunks are not written then: a chunk
  exists only once its tile has been computed.
- **A tile** is written into its region (one chunk per variable: chunks along
  the tile dimension are exactly one tile), and only after that is it marked
  done, together with the class registry as it stands, in one attribute write
  (zarr writes each file under a temporary name and renames it). A tile
  interrupted half-way is simply computed again (the computation is
  deterministic).
- **Finishing** writes the variables derived from all tiles, checks that every
  chunk of every variable is there, and only then writes ``complete`` (with
  the list of variables) as the last write.

Every chunk is written even where it holds only fill values, so a missing
chunk file is damage, never data: opening a store checks that every chunk of
every tile marked done (of every variable, once complete) is present, and a
damaged store is refused with a message naming what is missing, as is a store
made by a different job config (naming the fields that differ; settings that
change no data, ``output.*`` and the executor but its ``cells_per_tile``, are not compared).
"""

from __future__ import annotations

import contextlib
import itertools
import json
import math
import os
import shutil
from pathlib import Path

try:
    import fcntl
except ImportError:  # not on Windows: there a second run into one store is not refused
    fcntl = None

import numpy as np
import xarray as xr
import zarr

from ..config import ConfigError
from ..interrupt import check as check_interrupt
from . import faults

# zarr format 2: its fixed-length string type (class names) is specified; format 3's is not yet
ZARR_FORMAT = 2
# job settings that change no stored data: a resume may change them (who computes the
# tiles changes no array: tests/test_faults.py; cells_per_tile changes the tiles, and stays)
NO_DATA_FIELDS = ("output", "executor.kind", "executor.address", "executor.n_workers", "executor.processes")


#: how a resume's refusal names what changed (`provenance.resume_fingerprint`)
FINGERPRINT_NAMES = {"phasejax_version": "phasejax version", "model_sha256": "model source"}


def _short(value) -> str:
    if value is None:
        return "not recorded"
    text = str(value)
    return f"sha256 {text[:12]}" if len(text) == 64 else text


def _attrs(path: Path) -> dict:
    return dict(zarr.open_group(str(path), mode="r").attrs)


def _flatten(value, prefix=""):
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out or {prefix: {}}
    return {prefix: value}


def config_differences(stored: dict, wanted: dict, ignore=NO_DATA_FIELDS) -> list[str]:
    """'field: stored -> wanted' for every field (dotted path) of two resolved job configs that
    differ, leaving out the fields under `ignore`."""
    a, b = _flatten(stored), _flatten(wanted)
    keep = lambda k: not any(k == f or k.startswith(f + ".") for f in ignore)
    return [f"{k}: {json.dumps(a.get(k, '(absent)'))} -> {json.dumps(b.get(k, '(absent)'))}"
            for k in sorted(set(a) | set(b)) if keep(k) and a.get(k, "(absent)") != b.get(k, "(absent)")]


def _metadata(path: Path, name: str, file: str) -> dict:
    """A variable's zarr metadata file, read; a store whose file is unreadable is damaged."""
    try:
        meta = json.loads((path / name / file).read_text())
        if not isinstance(meta, dict):
            raise ValueError("not a JSON object")
        return meta
    except (OSError, ValueError) as err:
        raise _damaged(path, f"{name}/{file} unreadable: {type(err).__name__}") from None


def _chunk_keys(path: Path, name: str, tile_axis: int | None = None, tile: int | None = None):
    """The chunk files variable `name` has when written whole (or, with `tile`, at that
    index along axis `tile_axis`), from its .zarray metadata."""
    meta = _metadata(path, name, ".zarray")
    try:
        shape, chunks = list(meta["shape"]), list(meta["chunks"])
        if not all(isinstance(n, int) and n >= 0 for n in shape + chunks):
            raise TypeError
    except (KeyError, TypeError):
        raise _damaged(path, f"{name}/.zarray unreadable: no valid shape and chunks") from None
    sep = meta.get("dimension_separator") or "."
    if any(n == 0 for n in shape):
        return []
    if not shape:
        return ["0"]
    grids = [range(math.ceil(n / max(c, 1))) for n, c in zip(shape, chunks)]
    if tile is not None:
        grids[tile_axis] = [tile]
    return [sep.join(map(str, index)) for index in itertools.product(*grids)]


def _missing(path: Path, names, tile_dim=None, tiles=None, tiled=()) -> list[str]:
    """Chunk files (name/key) absent from the store: of the `tiled` variables' chunks at
    `tiles` along `tile_dim` (one chunk a tile) and of the others whole; or all, whole."""
    missing = []
    for name in names:
        if not (path / name / ".zarray").exists():
            missing.append(f"{name} (the whole variable)")
            continue
        dims = _metadata(path, name, ".zattrs").get("_ARRAY_DIMENSIONS", [])
        if tiles is not None and name in tiled:
            keys = [k for t in tiles for k in _chunk_keys(path, name, dims.index(tile_dim), t)]
        else:
            keys = _chunk_keys(path, name)
        missing += [f"{name}/{k}" for k in keys if not (path / name / k).exists()]
    return missing


def _damaged(path: Path, what: str) -> ConfigError:
    return ConfigError(f"{path} is damaged ({what}): it cannot be trusted; remove it and rerun the job")


def _arrays(path: Path) -> list[str]:
    return sorted(p.name for p in path.iterdir() if (p / ".zarray").exists())


def _temporary(path: Path, pid: int | None = None) -> Path:
    return path.with_name(f".{path.name}.tmp-{os.getpid() if pid is None else pid}")


def _remove_stale_temporaries(path: Path) -> None:
    """Temporary stores of creations that were killed (their process is gone)."""
    for tmp in path.parent.glob(f".{path.name}.tmp-*"):
        pid = tmp.name.rsplit("-", 1)[-1]
        if pid.isdigit() and int(pid) != os.getpid():
            try:
                os.kill(int(pid), 0)
                continue  # that process still runs: not ours to remove
            except ProcessLookupError:
                pass
            except PermissionError:
                continue
        shutil.rmtree(tmp, ignore_errors=True)


class TileStore:
    """One job's dataset on disk, `n_tiles` regions of `tile_size` along `tile_dim`."""

    def __init__(self, path: Path, tile_dim: str, n_tiles: int):
        self.path = Path(path)
        self.tile_dim = tile_dim
        self.n_tiles = n_tiles

    @classmethod
    def open_or_create(cls, path: Path, make_template, tile_dim: str, n_tiles: int, config: dict,
                       registry: dict, tile_size: int | None = None, fingerprint: dict | None = None) -> TileStore:
        """Open the store of this config at `path` (checked: attributes, every chunk of every
        tile marked done, the `fingerprint` of what made it), or create it from
        `make_template()` (called only when the store has to be made; `tile_size`: positions
        of `tile_dim` per tile, default all in one)."""
        fingerprint = {} if fingerprint is None else fingerprint
        faults.install()
        store = cls(path, tile_dim, n_tiles)
        if store.path.parent.exists():
            _remove_stale_temporaries(store.path)
        if store.path.exists() or store.path.is_symlink():
            store._check(config, fingerprint)
            return store
        template = make_template().copy()
        size = template.sizes[tile_dim]
        tile_size = size if tile_size is None else tile_size
        tiled = [n for n, v in template.data_vars.items() if tile_dim in v.dims]
        template.attrs.update(config=json.dumps(config, sort_keys=True), fingerprint=json.dumps(fingerprint),
                              tiles_done=[False] * n_tiles,
                              registry=json.dumps(registry), complete=False, tiled_variables=tiled,
                              template_variables=sorted(map(str, template.variables)))
        encoding = {n: {"chunks": tuple(max(1, min(tile_size, size)) if d == tile_dim else max(1, n_)
                                        for d, n_ in template[n].sizes.items())} for n in tiled}
        store.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = _temporary(store.path)
        shutil.rmtree(tmp, ignore_errors=True)
        template.to_zarr(tmp, mode="w", consolidated=False, zarr_format=ZARR_FORMAT, encoding=encoding,
                         write_empty_chunks=True)
        for name in tiled:  # a tile's chunks exist once it is computed, not before
            for chunk in (tmp / name).iterdir():
                if not chunk.name.startswith("."):
                    chunk.unlink()
        faults.step("create: rename into place", str(tmp))
        os.rename(tmp, store.path)  # the store appears whole, or not at all
        return store

    def _check(self, config: dict, fingerprint: dict) -> None:
        """Refuse a store that is not this job's, or is damaged."""
        path = self.path
        if not path.is_dir():
            raise ConfigError(f"{path} is in the way: it is not a store (remove it, or write this job "
                              "elsewhere with --out)")
        try:
            attrs = _attrs(path)
        except Exception as err:  # noqa: BLE001  (not a zarr group, or its metadata is unreadable)
            raise ConfigError(f"{path} is not a phasejax store ({type(err).__name__}): remove it, or write this "
                              "job elsewhere with --out") from None
        if "config" not in attrs:
            raise ConfigError(f"{path} is not a phasejax store (no job config in it): remove it, or write this "
                              "job elsewhere with --out")
        try:
            stored = json.loads(attrs["config"])
            done = attrs["tiles_done"]
            json.loads(attrs["registry"])
        except (KeyError, TypeError, ValueError) as err:
            raise _damaged(path, f"attribute {err} unreadable") from None
        differences = config_differences(stored, config)
        if differences:
            more = f" (and {len(differences) - 3} more)" if len(differences) > 3 else ""
            raise ConfigError(f"{path} holds the result of a different job config ({'; '.join(differences[:3])}"
                              f"{more}): rerun with --restart to compute it afresh, or write this job elsewhere "
                              "with --out")
        try:
            stored_print = json.loads(attrs.get("fingerprint", "{}"))
            if not isinstance(stored_print, dict):
                raise ValueError("not a JSON object")
        except (TypeError, ValueError):
            raise _damaged(path, "attribute 'fingerprint' unreadable") from None
        changed = [(FINGERPRINT_NAMES.get(name, name), _short(stored_print.get(name)), _short(value))
                   for name, value in fingerprint.items() if stored_print.get(name) != value]
        if changed:
            raise ConfigError(f"{path} was computed with another {' and '.join(c[0] for c in changed)} "
                              f"({'; '.join(f'{old} -> {new}' for _, old, new in changed)}): its rows cannot be "
                              "mixed with new ones; rerun with --restart to compute it afresh, or write this job "
                              "elsewhere with --out")
        if not (isinstance(done, list) and len(done) == self.n_tiles and all(isinstance(d, bool) for d in done)):
            raise _damaged(path, f"tiles_done = {done!r} is not {self.n_tiles} true/false values")
        self.verify()

    def verify(self) -> None:
        """Every chunk of every tile marked done is there (of every variable, once complete)."""
        attrs = self.attrs
        if attrs.get("complete", False):
            _check_complete(self.path, attrs)
            return
        done = [t for t, d in enumerate(attrs["tiles_done"]) if d]
        # the template's variables: an interrupted finishing may have left a derived one half
        # written, which the next finishing removes and writes again (`_discard_unfinished`)
        names = _arrays(self.path)
        if "template_variables" in attrs:
            names = [n for n in names if n in attrs["template_variables"]]
        missing = _missing(self.path, names, self.tile_dim, done, attrs.get("tiled_variables", []))
        if missing:
            raise _damaged(self.path, f"{len(missing)} chunk(s) of tiles marked done missing: "
                                      f"{', '.join(missing[:4])}")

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
        faults.step(f"tile {tile}: write chunks", str(self.path))
        stored = self._lazy()
        xr.Dataset({name: (stored[name].dims, values) for name, values in data.items()}).to_zarr(
            self.path, region={self.tile_dim: region}, consolidated=False, write_empty_chunks=True)
        group = zarr.open_group(str(self.path), mode="r+")
        attrs = group.attrs.asdict()
        attrs["tiles_done"] = [bool(d) or k == tile for k, d in enumerate(attrs["tiles_done"])]
        attrs["registry"] = json.dumps(registry)
        faults.step(f"tile {tile}: mark done", str(self.path / ".zattrs"))
        check_interrupt()  # not marked done after a Ctrl-C: the tile is computed again on resume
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
        if self.complete:
            return open_dataset(self.path)
        self._discard_unfinished()
        return self.finish(derive(self.read()))

    def _discard_unfinished(self) -> None:
        """Remove what an interrupted finishing left (a derived variable's metadata without
        its attributes, say, after a full disk): the store then reads as its tiles alone,
        and finishing writes every derived variable again. Stores of an older phasejax do
        not list their template's variables: nothing is removed there."""
        keep = self.attrs.get("template_variables")
        if keep is None:
            return
        for entry in self.path.iterdir():
            if entry.is_dir() and not entry.name.startswith(".") and entry.name not in keep:
                shutil.rmtree(entry)

    def finish(self, derived: xr.Dataset) -> xr.Dataset:
        """Add the variables derived from all tiles; check every chunk; mark the dataset complete last."""
        attrs = self.attrs
        derived = derived.copy()
        derived.attrs = attrs  # appending replaces the group's attributes: keep them, still not complete
        derived.to_zarr(self.path, mode="a", consolidated=False, write_empty_chunks=True)
        names = _arrays(self.path)
        missing = _missing(self.path, names)
        if missing:
            raise _damaged(self.path, f"chunks missing after finishing: {', '.join(missing[:4])}")
        group = zarr.open_group(str(self.path), mode="r+")
        faults.step("finish: mark complete", str(self.path / ".zattrs"))
        group.attrs.put(attrs | {"complete": True, "stored_variables": names})  # the last write of the job
        zarr.consolidate_metadata(str(self.path))
        return open_dataset(self.path)


def _lock_file(path: Path) -> Path:
    return path.parent / f".{path.name}.lock"


@contextlib.contextmanager
def store_lock(path: Path):
    """Hold an exclusive lock on the store at `path` for a run: a second run into the same store
    refuses at once (a `ConfigError` naming the other process) and touches nothing. The lock
    is an advisory `flock` on a hidden file beside the store, removed when the run ends; the
    kernel releases it when a process dies, so a killed run never blocks the next one."""
    path = Path(path)
    if fcntl is None:
        yield
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    lock = _lock_file(path)
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            other = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
            raise ConfigError(f"{path} is being written by another run (process {other}): wait for it to end, "
                              "or write this job elsewhere with --out") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        try:
            yield
        finally:
            with contextlib.suppress(OSError):
                os.unlink(lock)
    finally:
        os.close(fd)


def remove_store(path: Path) -> bool:
    """Remove the phasejax store at `path` (`run --restart`); False if there is none. Refuses
    to remove anything that is not a store (a folder of other files, a file)."""
    path = Path(path)
    if not (path.exists() or path.is_symlink()):
        return False
    try:
        is_store = path.is_dir() and not path.is_symlink() and "config" in _attrs(path)
    except Exception:  # noqa: BLE001  (not a zarr group, or its metadata is unreadable)
        is_store = False
    if not is_store:
        raise ConfigError(f"{path} is not allowed to be removed by --restart: it is not a phasejax store "
                          "(remove it yourself, or write this job elsewhere with --out)")
    shutil.rmtree(path)
    return True


def _tiles_done_attr(path: Path, attrs: dict) -> list[bool]:
    done = attrs.get("tiles_done")
    if not (isinstance(done, list) and done and all(isinstance(d, bool) for d in done)):
        raise _damaged(path, f"tiles_done = {str(done)[:80]} is not a list of true/false values")
    return done


def _check_complete(path: Path, attrs: dict) -> None:
    if attrs.get("complete") is not True:
        raise _damaged(path, f"complete = {str(attrs.get('complete'))[:80]} is not true")
    if not all(_tiles_done_attr(path, attrs)):
        raise _damaged(path, "marked complete with tiles not done")
    if "tiled_variables" not in attrs and "stored_variables" not in attrs:
        # made before chunks were all written and listed (older phasejax): the variables finishing
        # writes must be there; its chunks cannot be checked (all-fill ones were never written)
        if not (path / "basin_fraction" / ".zarray").exists():
            raise _damaged(path, "marked complete without basin_fraction")
        return
    names = attrs.get("stored_variables")
    if not isinstance(names, list) or not names or not all(isinstance(n, str) and n for n in names):
        raise _damaged(path, "marked complete without its list of variables")
    missing = _missing(path, names)
    if missing:
        raise _damaged(path, f"{len(missing)} chunk(s) missing: {', '.join(missing[:4])}")


def _open_zarr(path: Path) -> xr.Dataset:
    try:
        attrs = _attrs(path)
    except Exception:  # noqa: BLE001  (an empty folder, a folder of something else)
        raise ConfigError(f"{path}: not a dataset (a zarr folder or a NetCDF file)") from None
    if "config" not in attrs and "tiles_done" not in attrs:
        raise ConfigError(f"{path}: not a phasejax dataset (its attributes hold no job config: made by another "
                          "program, or damaged)")
    if attrs.get("complete", False) is False:
        done = _tiles_done_attr(path, attrs)
        raise ConfigError(f"{path}: the job is not finished ({sum(done)} of {len(done)} tiles): rerun it to resume")
    _check_complete(path, attrs)
    try:
        return xr.open_zarr(path, consolidated=False).load()
    except Exception as err:  # noqa: BLE001  (a chunk that does not decode, metadata edited)
        raise _damaged(path, f"{type(err).__name__}: {err}") from None


def open_dataset(path: str | Path) -> xr.Dataset:
    """A finished job's dataset (zarr folder or NetCDF file), loaded into memory and checked."""
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"{path}: no such dataset")
    if path.is_dir():
        return _open_zarr(path)
    try:
        ds = xr.open_dataset(path).load()
    except Exception as err:  # noqa: BLE001  (not NetCDF, truncated, unreadable)
        reason = err.strerror if isinstance(err, OSError) and err.strerror else "neither a zarr folder nor NetCDF"
        raise ConfigError(f"{path}: not a dataset ({reason})") from None
    # NetCDF attributes hold lists as JSON text
    for key in ("grid_dims", "tiles_done", "stored_variables", "tiled_variables"):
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
    # under a temporary name, renamed into place: a full disk or a kill leaves no partial file
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        faults.step("export netcdf", str(tmp))
        out.to_netcdf(tmp, engine="scipy")
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path
