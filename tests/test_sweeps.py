"""Phase-diagram and basin jobs: datasets, consistency, resuming after SIGKILL, export, figures."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr
import yaml
import zarr

from phasejax.config import ConfigError, parse_job
from phasejax.plotting.sweeps import plot_dataset
from phasejax.sweeps import export_netcdf, open_dataset, run_job
from phasejax.sweeps.basin_entropy import basin_entropy

MAPPING = {"t_transient": 60, "window": 30, "max_time": 180}
PHASE = {"kind": "phase_diagram", "name": "small", "model": "barrel1",
         "grid": {"a": {"values": [1.6, 1.9, 2.2, 2.5]}, "eps": {"values": [0.1, 0.4]}},
         "initial_conditions": {"count": 12, "seed": 3, "seed_from_neighbours": 3},
         "mapping": MAPPING, "hopf_line": False, "executor": {"cells_per_tile": 2}}
BASINS = {"kind": "basins", "name": "slice", "model": "barrel1", "params": {"a": 1.9, "eps": 0.25},
          "initial_conditions": {"x": {"coordinate": "dphi", "linspace": [-4, 4, 6]},
                                 "y": {"coordinate": "x", "linspace": [-0.4, 0.4, 5]}},
          "mapping": MAPPING, "executor": {"cells_per_tile": 12}}


@pytest.fixture(scope="module")
def phase(tmp_path_factory):
    directory = tmp_path_factory.mktemp("phase")
    ds, summary = run_job(parse_job(PHASE), directory, log=lambda _: None)
    return ds, summary, directory


def test_phase_diagram_dataset_is_labelled_and_consistent(phase):
    ds, summary, _ = phase
    assert ds.attrs["complete"] and ds["n_r"].dims == ("a", "eps") and ds.sizes["ic"] == 12
    assert ds["a"].attrs["units"] == "1/m" and ds["eps"].attrs["units"] == "m²/s"
    assert json.loads(ds.attrs["config"])["initial_conditions"]["seed"] == 3 and ds.attrs["seed"] == 3
    assert ds.attrs["jax_version"] and ds.attrs["diffrax_version"]
    assert ds.attrs["search_engine"] == "rk4" and ds.attrs["search_dt"] == 0.01  # the default solver
    names = list(ds["class"].values)
    label = ds["label"].values
    assert label.min() >= 0 and label.max() < len(names)  # every trajectory accounted for
    np.testing.assert_allclose(ds["basin_fraction"].sum("class"), 1.0)
    assert np.isfinite(ds["basin_fraction"]).all()
    # n_r is the number of distinct rolling classes present: two independent bookkeepings
    rolling = np.array([n.split(" ")[0] == "rolling" for n in names])
    np.testing.assert_array_equal(ds["n_r"].values, (ds["found"].values & rolling).sum(axis=-1))
    # the per-slot table and the per-IC labels tell the same basin fractions
    for i in range(ds.sizes["a"]):
        for j in range(ds.sizes["eps"]):
            cls, frac = ds["attractor_class"].values[i, j], ds["attractor_fraction"].values[i, j]
            for k in range(len(names)):
                assert np.isclose(frac[cls == k].sum(), ds["basin_fraction"].values[i, j, k])
    assert summary["cells"] == 8 and summary["tiles"] == 4


def test_stored_cells_follow_the_declared_variables(phase):
    """Every per-cell variable is stored as `CELL_VARIABLES` declares it (dims after the grid's,
    dtype), and what a cell left empty (slots past its attractors, seeds of the unseeded first
    row) holds the declared fill value, as the template had it."""
    from phasejax.sweeps.phase_diagram import CELL_VARIABLES

    ds, _, _ = phase
    empty_slot = ds["attractor_class"].values == -1
    assert empty_slot.any() and (~empty_slot).any()
    for name, var in CELL_VARIABLES.items():
        assert ds[name].dims == ("a", "eps") + var.dims and ds[name].dtype == np.dtype(var.dtype), name
        if var.dims and var.dims[0] == "slot":
            empty = ds[name].values[empty_slot]
            np.testing.assert_array_equal(empty, np.full_like(empty, var.fill), err_msg=name)
    assert np.all(ds["seed_label"].values[0] == CELL_VARIABLES["seed_label"].fill)
    # the flag's stored description states the margin the flag uses
    from phasejax.sweeps.phase_diagram import MARGIN, NEAR_BOUNDARY_DOC

    assert ds["near_boundary"].attrs["description"] == NEAR_BOUNDARY_DOC
    assert NEAR_BOUNDARY_DOC.count(f"< {MARGIN}") == 2


def test_phase_diagram_certification_variables(phase):
    ds, summary, _ = phase
    verdict = ds["attractor_certified"].values
    cls = ds["attractor_class"].values
    assert set(np.unique(verdict)) <= {1, 0, -1, -2}
    assert np.all(verdict[cls < 0] == -2)  # empty slots: not applicable
    mu = ds["attractor_max_multiplier"].values
    periodic = np.isfinite(mu)
    assert np.all((mu[verdict == 1] < 1) | ~periodic[verdict == 1])  # stable cycles: every |mu| < 1
    assert np.all(mu[(verdict == 0) & periodic] > 1)
    assert np.all(ds["attractor_trivial_error"].values[periodic] < 1e-6)
    assert np.all(ds["n_r"].values <= ds["n_r_sampled"].values)  # Newton only removes or merges
    assert summary["certified"]["stable"] > 0
    changed = ds["n_r"].values != ds["n_r_sampled"].values
    assert np.all(ds["near_boundary"].values[changed])
    assert summary["cells_n_r_changed_by_certification"] == int(changed.sum())


def test_first_row_has_no_seeds_later_rows_are_seeded(phase):
    ds = phase[0]
    seeds = ds["seed_label"].values
    assert (seeds[0] == -1).all()
    assert (seeds[1:] >= 0).any()
    # seeded initial conditions start on attractors found nearby, so they reach known classes
    assert set(np.unique(seeds[seeds >= 0])) <= set(range(ds.sizes["class"]))


def test_rerun_of_a_finished_job_computes_nothing_and_other_configs_are_refused(phase):
    ds, _, directory = phase
    again, summary = run_job(parse_job(PHASE), directory, log=lambda _: None)
    assert summary["tiles_computed_now"] == 0
    xr.testing.assert_identical(again, ds)
    other = dict(PHASE, initial_conditions={"count": 13})
    with pytest.raises(ConfigError, match="different job config"):
        run_job(parse_job(other), directory, log=lambda _: None)


def test_netcdf_export_and_figures(phase, tmp_path):
    ds = phase[0]
    nc = export_netcdf(ds, tmp_path / "small.nc")
    back = open_dataset(nc)
    np.testing.assert_array_equal(back["label"].values, ds["label"].values)
    assert list(back["class"].values) == list(ds["class"].values)
    files = plot_dataset(back, tmp_path / "fig.png")
    assert [f.name for f in files] == ["fig.png", "fig_basin_fractions.png"]
    assert all(f.stat().st_size > 10_000 for f in files)


def _tiles_done(path):
    try:
        return list(zarr.open_group(str(path), mode="r").attrs["tiles_done"])
    except Exception:  # noqa: BLE001  (not created yet)
        return []


@pytest.mark.slow  # a job killed, resumed and run whole
def test_sigkill_half_way_then_rerun_equals_uninterrupted(phase, tmp_path):
    job_file = tmp_path / "small.yaml"
    job_file.write_text(yaml.safe_dump(PHASE))
    command = [sys.executable, "-m", "phasejax.cli", "run", str(job_file), "--out", str(tmp_path), "--no-figures"]
    store = tmp_path / "small.zarr"
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 300
    while not any(_tiles_done(store)) and time.time() < deadline and process.poll() is None:
        time.sleep(0.02)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    done = _tiles_done(store)
    assert any(done) and not all(done), f"kill landed outside the run: tiles done {done}"
    with pytest.raises(ConfigError, match="not finished"):
        open_dataset(store)
    finished = subprocess.run(command + ["--json"], capture_output=True, text=True, timeout=600)
    assert finished.returncode == 0, finished.stderr
    summary = json.loads(finished.stdout)
    assert 0 < summary["tiles_computed_now"] < summary["tiles"]
    xr.testing.assert_identical(open_dataset(store), phase[0])


def test_basin_map(tmp_path):
    ds, summary = run_job(parse_job(BASINS), tmp_path, log=lambda _: None)
    assert ds["label"].dims == ("x_0", "dphi_0") and ds["label"].shape == (5, 6)
    assert ds["dphi_0"].attrs == {"long_name": "initial φ'", "units": "rad/s"}  # the model's state_symbols/units
    assert ds["x_0"].attrs == {"long_name": "initial x", "units": "m"}
    assert summary["tiles"] == 3
    np.testing.assert_allclose(ds["basin_fraction"].sum(), 1.0)
    names = list(ds["class"].values)
    assert ds["label"].values.min() >= 0 and ds["label"].values.max() < len(names)
    # directions are kept apart in basin maps: a rolling class is signed, and its velocity has that sign
    for name, v in zip(names, ds["class_mean_velocity"].values):
        if name.split(" ")[0] == "rolling":
            assert name.split()[2] in "+-" and np.sign(v) == (1 if name.split()[2] == "+" else -1)
    # the map's basin entropy and uncertainty exponent, as the module computes them from the stored labels
    entropy = basin_entropy(ds["label"].values, 5)
    assert float(ds["basin_entropy"]) == pytest.approx(entropy.basin_entropy)
    assert ds["boundary_basin_entropy"].attrs["n_boundary_boxes"] == entropy.n_boundary_boxes
    assert ds["basin_entropy"].attrs["box_size"] == 5 and ds["basin_entropy"].attrs["n_boxes"] == 1
    assert summary["basin_entropy"]["basin_entropy"] == pytest.approx(float(ds["basin_entropy"]))
    assert list(ds["uncertainty_eps"].values) == summary["uncertainty_exponent"]["eps"] == [1]
    assert np.isnan(float(ds["uncertainty_exponent"])) and summary["uncertainty_exponent"]["alpha"] is None
    back = open_dataset(export_netcdf(ds, tmp_path / "slice.nc"))
    for name in ("basin_entropy", "boundary_basin_entropy", "uncertain_fraction"):
        xr.testing.assert_identical(back[name], ds[name])
    figure, uncertainty = plot_dataset(ds, tmp_path)
    assert figure.name == "slice.png" and figure.stat().st_size > 10_000
    assert uncertainty.name == "slice_uncertainty.png" and uncertainty.stat().st_size > 10_000


def test_uncertainty_figure_draws_the_fit(tmp_path):
    """A map cut by a straight line, of α = 1 (docs/robustness.md): the figure with its fitted line."""
    from phasejax.plotting.sweeps import plot_uncertainty
    from phasejax.sweeps.basins import _uncertainty

    cols, rows = np.meshgrid(np.arange(60), np.arange(60))
    ds = _uncertainty((2 * rows > cols + 20).astype(np.int32))
    assert list(ds["uncertainty_eps"].values) == [1, 2, 3, 4, 5, 6]
    assert float(ds["uncertainty_exponent"]) == pytest.approx(1.0, abs=1e-2)
    png = plot_uncertainty(ds, tmp_path / "line.png")
    assert png.stat().st_size > 10_000


def test_dask_executor_gives_the_local_result(phase, tmp_path):
    # a local Dask cluster of two thread workers: each takes half of a row's cells
    # as its own batch, so arithmetic differs at round-off; compare away from boundaries
    local = phase[0]
    spec = dict(PHASE, executor={"kind": "dask", "n_workers": 2, "processes": False, "cells_per_tile": 2})
    ds, summary = run_job(parse_job(spec), tmp_path, log=lambda _: None)
    assert summary["tiles_computed_now"] == summary["tiles"] == 4
    quiet = ~(local["near_boundary"].values | ds["near_boundary"].values)
    assert quiet.sum() >= 2
    np.testing.assert_array_equal(ds["n_r"].values[quiet], local["n_r"].values[quiet])
    assert set(ds["class"].values[ds["found"].values[quiet].any(axis=0)]) == \
        set(local["class"].values[local["found"].values[quiet].any(axis=0)])


def test_a_tile_is_marked_done_with_its_registry_in_one_write(tmp_path, monkeypatch):
    # written key by key, a kill between "tiles_done" and "registry" left a tile done
    # with the registry of before it (seen once in CI: labels then named wrong classes)
    from zarr.core.attributes import Attributes

    from phasejax.sweeps.store import TileStore

    template = xr.Dataset({"label": ("row", np.full(2, -1, np.int32))})
    store = TileStore.open_or_create(tmp_path / "s.zarr", lambda: template, "row", 2, {"job": 1}, {"names": []})
    writes = []
    for name in ("put", "__setitem__"):
        original = getattr(Attributes, name)
        def counted(self, *args, _original=original, _name=name):
            writes.append(_name)
            return _original(self, *args)
        monkeypatch.setattr(Attributes, name, counted)
    store.write_tile(0, slice(0, 1), {"label": np.array([3], np.int32)}, {"names": ["x"]})
    assert writes == ["put"]
    assert store.tiles_done == [True, False] and store.registry == {"names": ["x"]}


def test_a_store_whose_creation_was_interrupted_is_made_again(tmp_path):
    # creation builds the store under a temporary name: a kill leaves only that, which the
    # next run removes; a folder at the store's path that holds no job config is not ours
    # to delete, and is refused
    from phasejax.sweeps.store import TileStore

    path = tmp_path / "s.zarr"
    zarr.open_group(str(tmp_path / ".s.zarr.tmp-999999999"), mode="w")  # its process is gone
    template = xr.Dataset({"label": ("row", np.full(2, -1, np.int32))})
    store = TileStore.open_or_create(path, lambda: template, "row", 2, {"job": 1}, {"names": []})
    assert store.tiles_done == [False, False] and json.loads(store.attrs["config"]) == {"job": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["s.zarr"]
    other = tmp_path / "other.zarr"
    zarr.open_group(str(other), mode="w")
    with pytest.raises(ConfigError, match="not a phasejax store"):
        TileStore.open_or_create(other, lambda: template, "row", 2, {"job": 1}, {"names": []})


def test_progress_replaces_the_tile_lines(tmp_path):
    calls, lines = [], []
    job = parse_job({**BASINS, "name": "progress", "certify": False})
    run_job(job, tmp_path, log=lines.append, progress=lambda *a: calls.append(a))
    assert [c[:2] for c in calls] == [(0, 30), (12, 30), (24, 30), (30, 30)]
    assert all(c[2] > 0 and c[3] >= 0 for c in calls[1:]) and calls[-1][3] == 0
    assert not any("tile" in line for line in lines)
    lines.clear()
    run_job(parse_job({**BASINS, "name": "lines", "certify": False}), tmp_path, log=lines.append)
    assert sum("tile" in line and "ETA" in line for line in lines) == 3
