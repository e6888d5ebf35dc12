"""Faults: kills at every kind of write step, Ctrl-C, damaged stores, a lost Dask worker.

The job is tiny (6 x 6 cells, 2 initial conditions each, short budgets): these
tests are about the store and the command, not the dynamics. docs/reliability.md
reports what they hold.
"""

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
import yaml
import zarr

from phasejax.config import ConfigError, parse_job
from phasejax.sweeps import open_dataset, run_job
from phasejax.sweeps.store import TileStore

JOB = {"kind": "phase_diagram", "name": "tiny", "model": "barrel1",
       "grid": {"a": {"linspace": [1.5, 2.3, 6]}, "eps": {"logspace": [0.05, 0.8, 6]}},
       "initial_conditions": {"count": 2, "seed": 1, "seed_from_neighbours": 2},
       # RK4 at 0.02 s: the step of the other small jobs (tests/test_borders.py, the tour notebook),
       # whose compiled search loop this job then shares
       "mapping": {"t_transient": 20, "window": 10, "max_time": 40, "solver": {"dt": 0.02}},
       "hopf_line": False, "certify": False, "output": {"figures": False}}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    directory = tmp_path_factory.mktemp("reference")
    ds, _ = run_job(parse_job(JOB), directory, log=lambda _: None)
    return ds, directory / "tiny.zarr"


# A suite started in the background (`cmd &`) inherits SIGINT ignored, and so would the
# command, which then rightly ignores the fault hook's Ctrl-C and runs to the end: the child
# puts Python's own Ctrl-C handler back before it runs the command line.
_CLI_WITH_CTRL_C = ("import runpy, signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
                    "sys.argv[0] = 'phasejax'; runpy.run_module('phasejax.cli', run_name='__main__')")


def _cli(args, env=None, timeout=300):
    full = dict(os.environ, **(env or {}))
    return subprocess.run([sys.executable, "-c", _CLI_WITH_CTRL_C, *args], capture_output=True, text=True,
                          env=full, timeout=timeout)


def _state(path, reference):
    """What a kill left: 'none', 'resumable (k tiles)' or 'complete'; checks that the store
    opens and that every tile marked done holds the reference's values."""
    if not path.exists():
        return "none"
    store = TileStore(path, "a", 6)
    store.verify()
    if store.complete:
        xr.testing.assert_identical(open_dataset(path), reference)
        return "complete"
    done = store.tiles_done
    stored = xr.open_zarr(path, consolidated=False)
    for t, d in enumerate(done):
        if d:
            for name in ("n_r", "label", "attractor_class", "attractor_state", "seed_label"):
                np.testing.assert_array_equal(stored[name].values[t], reference[name].values[t], err_msg=name)
    return f"resumable ({sum(done)} tiles)"


# (steps counted, k, signal, the state it must leave): a chain of runs on one store,
# each killed at its own k-th step of that kind, the last one uninterrupted
SHORT = [
    ("", 40, "KILL", "none"),                       # in the middle of creating the store
    ("create: rename", 1, "KILL", "none"),          # created whole under a temporary name, not yet in place
    ("tile 0: mark done", 1, "KILL", "resumable (0 tiles)"),  # the first tile's chunks written, not marked
    ("tile", 3, "INT", "resumable (1 tiles)"),      # Ctrl-C as the second tile starts writing
    ("tile 3: mark done", 1, "TERM", "resumable (3 tiles)"),  # SIGTERM (a scheduler's stop) before a mark
    ("tile 5: mark done", 1, "KILL", "resumable (5 tiles)"),  # between the last tile's chunks and its mark
    ("write basin_fraction/", 1, "KILL", "resumable (6 tiles)"),  # finishing: derived variables half written
    ("finish: mark complete", 1, "KILL", "resumable (6 tiles)"),  # every array in, `complete` not yet
]
FULL = [
    ("", 1, "KILL", "none"),                        # the first write of the store's creation
    ("", 40, "KILL", "none"),
    ("create: rename", 1, "KILL", "none"),
    ("tile 0: mark done", 1, "KILL", "resumable (0 tiles)"),
    ("write n_r/", 1, "KILL", "resumable (0 tiles)"),         # half-way through a tile's chunks
    ("tile", 3, "INT", "resumable (1 tiles)"),
    (".zattrs", 2, "KILL", "resumable (2 tiles)"),  # as the third tile is marked done
    ("tile 5: mark done", 1, "KILL", "resumable (5 tiles)"),
    ("write basin_fraction/", 1, "KILL", "resumable (6 tiles)"),
    ("finish: mark complete", 1, "KILL", "resumable (6 tiles)"),
    (".zmetadata", 1, "KILL", "complete"),          # after `complete`, before the consolidated metadata
]


NIGHTLY = os.environ.get("PHASEJAX_NIGHTLY", "") not in ("", "0")


@pytest.mark.parametrize("chain", [
    pytest.param(SHORT, marks=pytest.mark.slow),
    pytest.param(FULL, marks=[pytest.mark.slow,
                              pytest.mark.skipif(not NIGHTLY, reason="11 kills, ~90 s: PHASEJAX_NIGHTLY=1")]),
], ids=["short", "full"])
def test_kills_at_every_kind_of_write_step_resume_to_the_identical_dataset(reference, tmp_path, chain):
    ref = reference[0]
    job_file = tmp_path / "tiny.yaml"
    job_file.write_text(yaml.safe_dump(JOB))
    out = tmp_path / "out"
    path = out / "tiny.zarr"
    for match, k, sig, expected in chain:
        result = _cli(["run", str(job_file), "--out", str(out)],
                      env={"PHASEJAX_FAULT_MATCH": match, "PHASEJAX_FAULT_AT": str(k), "PHASEJAX_FAULT_SIGNAL": sig})
        if sig == "KILL":
            assert result.returncode == -9, (match, k, result.stderr[-2000:])
        else:
            code, word = {"INT": (130, "interrupted"), "TERM": (143, "terminated")}[sig]
            assert result.returncode == code, result.stderr[-2000:]
            assert result.stderr.splitlines()[-1] == f"phasejax: error: {word}: rerun the same command to resume"
            assert "Traceback" not in result.stderr
        assert _state(path, ref) == expected, (match, k)
    result = _cli(["run", str(job_file), "--out", str(out), "--json"])
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["tiles_computed_now"] == 0
    xr.testing.assert_identical(open_dataset(path), ref)
    assert not list(out.glob(".tiny.zarr.tmp-*"))  # the killed creations' leftovers are gone
    assert not (out / ".tiny.zarr.lock").exists()  # the last run's lock, removed as it ended


def test_a_second_run_into_a_store_being_written_refuses_and_leaves_nothing(tmp_path):
    from phasejax.sweeps.store import store_lock

    path = tmp_path / "tiny.zarr"
    with store_lock(path):  # as a first run holds it
        with pytest.raises(ConfigError, match=rf"tiny.zarr is being written by another run \(process {os.getpid()}\)"):
            run_job(parse_job(JOB), tmp_path, log=lambda _: None)
        assert sorted(p.name for p in tmp_path.iterdir()) == [".tiny.zarr.lock"]
    assert list(tmp_path.iterdir()) == []


@pytest.fixture
def finished(reference, tmp_path):
    path = tmp_path / "tiny.zarr"
    shutil.copytree(reference[1], path)
    return path


@pytest.mark.parametrize("chunk", ["n_r/0.0", "label/3.0.0", "basin_fraction/0.0.0", "a/0"])
def test_a_missing_chunk_is_refused_never_read_as_data(finished, chunk, capsys):
    from phasejax.cli import main

    (finished / chunk).unlink()
    with pytest.raises(ConfigError, match=f"damaged .*{chunk}"):
        open_dataset(finished)
    with pytest.raises(SystemExit) as exit_info:
        main(["plot", str(finished), "--out", str(finished.parent / "fig.png")])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and err.count("\n") == 1 and chunk in err
    with pytest.raises(ConfigError, match="damaged"):
        run_job(parse_job(JOB), finished.parent, log=lambda _: None)


def _edit(path, **changes):
    group = zarr.open_group(str(path), mode="r+")
    group.attrs.put(group.attrs.asdict() | changes)


def test_edited_attributes_are_refused(finished):
    attrs = dict(zarr.open_group(str(finished), mode="r").attrs)
    # an unfinished store whose tiles_done claims a tile whose chunks were never written
    _edit(finished, complete=False)
    (finished / "n_r" / "4.0").unlink()
    with pytest.raises(ConfigError, match="not finished"):
        open_dataset(finished)
    with pytest.raises(ConfigError, match=r"tiles marked done missing: n_r/4\.0"):
        run_job(parse_job(JOB), finished.parent, log=lambda _: None)
    _edit(finished, tiles_done=[True] * 5)
    with pytest.raises(ConfigError, match="tiles_done .* is not 6 true/false values"):
        run_job(parse_job(JOB), finished.parent, log=lambda _: None)
    _edit(finished, tiles_done=attrs["tiles_done"], complete=True, stored_variables=attrs["stored_variables"])
    with pytest.raises(ConfigError, match="n_r/4.0"):
        open_dataset(finished)
    _edit(finished, registry="{not json")
    with pytest.raises(ConfigError, match="damaged"):
        run_job(parse_job(JOB), finished.parent, log=lambda _: None)
    for junk in ("[1]", "{not json", 3):  # the resume's fingerprint: damage, not a crash
        _edit(finished, registry=attrs["registry"], fingerprint=junk)
        with pytest.raises(ConfigError, match="attribute 'fingerprint' unreadable"):
            run_job(parse_job(JOB), finished.parent, log=lambda _: None)


@pytest.mark.parametrize("file,text", [("n_r/.zarray", "{not json"), ("label/.zattrs", "[1]"),
                                       ("attractor_state/.zarray", '{"shape": "x"}')])
def test_a_damaged_metadata_file_is_refused_as_damage_not_a_failure(finished, file, text, capsys):
    from phasejax.cli import main

    (finished / file).write_text(text)
    with pytest.raises(ConfigError, match=f"damaged \\({file} unreadable"):
        open_dataset(finished)
    with pytest.raises(SystemExit) as exit_info:
        main(["plot", str(finished), "--out", str(finished.parent / "fig.png")])
    assert exit_info.value.code == 2 and file in capsys.readouterr().err
    _edit(finished, complete=False)  # an unfinished store: the resume's check reads the same files
    with pytest.raises(ConfigError, match="damaged"):
        run_job(parse_job(JOB), finished.parent, log=lambda _: None)


def test_complete_written_early_is_caught(finished):
    attrs = dict(zarr.open_group(str(finished), mode="r").attrs)
    shutil.rmtree(finished / "basin_fraction")
    with pytest.raises(ConfigError, match="basin_fraction"):
        open_dataset(finished)
    _edit(finished, stored_variables=None)
    with pytest.raises(ConfigError, match="without its list of variables"):
        open_dataset(finished)
    _edit(finished, stored_variables=attrs["stored_variables"], tiles_done=[True, False] + [True] * 4)
    with pytest.raises(ConfigError, match="complete with tiles not done"):
        open_dataset(finished)


def test_a_refused_rerun_names_the_fields_and_output_settings_do_not_block(finished, reference):
    other = json.loads(json.dumps(JOB))
    other["initial_conditions"]["count"] = 3
    other["mapping"]["max_time"] = 50
    with pytest.raises(ConfigError) as info:
        run_job(parse_job(other), finished.parent, log=lambda _: None)
    message = str(info.value)
    assert "initial_conditions.count: 2 -> 3" in message and "mapping.max_time: 40.0 -> 50.0" in message
    same_data = dict(JOB, output={"figures": True, "netcdf": True, "directory": "elsewhere"},
                     executor={"kind": "dask", "n_workers": 3, "processes": False})
    ds, summary = run_job(parse_job(same_data), finished.parent, log=lambda _: None)
    assert summary["tiles_computed_now"] == 0
    xr.testing.assert_identical(ds, reference[0])


@pytest.mark.slow  # a Dask cluster, a worker killed
def test_a_dask_worker_killed_mid_job_is_replaced_and_the_result_is_identical(reference, tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    flag = tmp_path / "killed"
    monkeypatch.setenv("PHASEJAX_FAULT_WORKER", str(flag))
    small = dict(JOB, grid={"a": {"linspace": [1.5, 2.3, 6]}, "eps": {"logspace": [0.05, 0.8, 6]}},
                 executor={"kind": "dask", "n_workers": 2, "processes": True})
    ds, summary = run_job(parse_job(small), tmp_path, log=lambda _: None)
    assert flag.exists()  # a worker was killed (its pid is in the flag file)
    assert summary["tiles_computed_now"] == 6
    ref = reference[0]
    for name in ref.data_vars:
        xr.testing.assert_identical(ds[name], ref[name])


def _no_nan_in_summaries(ds):
    for name in ("n_r", "n_r_sampled", "n_backforth", "n_nonrolling", "n_unresolved", "n_diverged",
                 "basin_fraction", "found"):
        assert np.isfinite(ds[name].values.astype(float)).all(), name


def test_a_grid_where_balls_leave_the_rod_finishes_with_a_status_per_trajectory(tmp_path):
    # large gains throw the ball off the rod (docs/model.md: the ball-off-the-rod rule)
    wild = dict(JOB, name="wild", grid={"a": {"values": [2.4, 5.0, 12.0]}, "eps": {"values": [0.0, 0.01, 3.0]}},
                initial_conditions={"count": 4, "seed": 2, "seed_from_neighbours": 0,
                                    "box": {"dphi": [-20.0, 20.0], "dx": [-5.0, 5.0]}})
    ds, summary = run_job(parse_job(wild), tmp_path, log=lambda _: None)
    assert ds.attrs["complete"] and summary["tiles_computed_now"] == summary["tiles"]
    assert ds["n_diverged"].values.sum() > 0  # trajectories that left the rod, recorded as such
    assert (ds["label"].values >= 0).all()  # every trajectory ends in a class
    status, label = ds["status"].values, ds["label"].values
    assert (status == 3).any()  # off_rod, per trajectory
    diverged = list(ds["class"].values).index("diverged")
    np.testing.assert_array_equal(np.isin(status, (2, 3)), label == diverged)
    np.testing.assert_array_equal(np.isin(status, (2, 3)).sum(axis=-1), ds["n_diverged"].values)
    _no_nan_in_summaries(ds)


def test_the_search_refuses_an_adaptive_engine_by_name():
    """The streaming search steps with a tableau; an adaptive diffrax engine is refused
    before any work, naming the field and what is allowed."""
    from phasejax.attractors import MappingOptions
    from phasejax.flow import Solver
    from phasejax.models import ParameterError

    with pytest.raises(ParameterError, match="solver = 'tsit5' is not allowed.*fixed-step"):
        MappingOptions(solver=Solver(method="tsit5", max_steps=16))


@pytest.mark.slow  # one job under four tilings and executors
def test_same_job_same_arrays_whatever_the_tile_size_and_executor(tmp_path):
    """Tiles of 6, 12 or 36 cells, local or Dask with 1 or 2 workers (threads; each worker's
    part is a batch of its own): identical arrays, certification included. (Without seeding:
    with it a tile is one row, as seeds come from the row before.) Before this was fixed tiles of 12
    or 36 cells changed labels in 7-9 of these 36 cells: the attractor search decided on its
    last round from the first trajectory of the batch, and one that had left its rod early
    gave the whole batch another round; one such tile also crashed certification."""
    pytest.importorskip("distributed")
    base = dict(JOB, initial_conditions={"count": 2, "seed": 4, "seed_from_neighbours": 0}, certify=True)
    runs = {}
    for key, executor in {"local 6": {"cells_per_tile": 6}, "local 36": {"cells_per_tile": 36},
                          "dask 1": {"kind": "dask", "n_workers": 1, "processes": False, "cells_per_tile": 12},
                          "dask 2": {"kind": "dask", "n_workers": 2, "processes": False, "cells_per_tile": 36}}.items():
        ds, _ = run_job(parse_job(dict(base, executor=executor)), tmp_path / key.replace(" ", "_"),
                        log=lambda _: None)
        runs[key] = ds
    first = runs.pop("local 6")
    assert (first["attractor_certified"].values >= 0).any()  # certification ran
    for key, ds in runs.items():
        for name in first.data_vars:
            xr.testing.assert_identical(ds[name], first[name])
        assert list(ds["class"].values) == list(first["class"].values), key
        _no_nan_in_summaries(ds)


def test_a_finished_store_of_an_older_phasejax_still_opens(finished, reference):
    # stores of an older phasejax have neither list and may lack all-fill chunks
    group = zarr.open_group(str(finished), mode="r+")
    attrs = group.attrs.asdict()
    del attrs["tiled_variables"], attrs["stored_variables"]
    group.attrs.put(attrs)
    (finished / "seed_label" / "0.0.0").unlink()  # never written by zarr's default: all fill values
    assert open_dataset(finished).attrs["complete"]
    shutil.rmtree(finished / "basin_fraction")
    with pytest.raises(ConfigError, match="without basin_fraction"):
        open_dataset(finished)


def test_a_full_disk_during_the_work_exits_1_with_one_line_and_resumes(reference, tmp_path, capsys, monkeypatch):
    import errno

    from phasejax.cli import main

    job_file = tmp_path / "tiny.yaml"
    job_file.write_text(yaml.safe_dump(JOB))
    original = TileStore.write_tile

    def full_disk(self, tile, *args, **kwargs):
        if tile == 2:
            raise OSError(errno.ENOSPC, "No space left on device", str(self.path / "label" / "2.0.0"))
        return original(self, tile, *args, **kwargs)

    monkeypatch.setattr(TileStore, "write_tile", full_disk)
    with pytest.raises(SystemExit) as exit_info:
        main(["run", str(job_file), "--out", str(tmp_path)])
    err = capsys.readouterr().err.splitlines()
    assert exit_info.value.code == 1
    assert err[-1] == (f"phasejax: error: {tmp_path / 'tiny.zarr' / 'label' / '2.0.0'}: No space left on device "
                       "(rerun the same command to resume once it is fixed)")
    assert not any("Traceback" in line for line in err)
    monkeypatch.setattr(TileStore, "write_tile", original)
    with pytest.raises(SystemExit) as exit_info:
        main(["run", str(job_file), "--out", str(tmp_path)])
    assert exit_info.value.code == 0
    xr.testing.assert_identical(open_dataset(tmp_path / "tiny.zarr"), reference[0])


# (steps counted, k): a full disk at each kind of write step, in one store: creating it,
# a tile's chunks, a tile's mark, the derived variables, `complete`, the consolidated
# metadata after it, the NetCDF export
FULL_DISK = [("", 5), ("create: rename", 1), ("write n_r/", 2), ("tile 1: mark done", 1), (".zattrs", 4),
             ("write mean_speed/.zattrs", 1), ("write class/.zattrs", 1), ("write basin_fraction/", 3),
             ("finish: mark complete", 1), (".zmetadata", 1), ("export netcdf", 1)]


def _every_write_step(tmp_path, job_file) -> list[tuple[str, int]]:
    """(the step's name, 1) for every write step of an uninterrupted run, from the hook's log."""
    log = tmp_path / "steps.log"
    result = _cli(["run", str(job_file), "--out", str(tmp_path / "counted"), "--netcdf", "--quiet"],
                  env={"PHASEJAX_FAULT_LOG": str(log)})
    assert result.returncode == 0, result.stderr
    names = [line.split(" ", 1)[1] for line in log.read_text().splitlines()]
    # a step is found by its name and its rank among the steps whose names hold it (the hook matches substrings)
    return [(name, sum(name in other for other in names[:i + 1])) for i, name in enumerate(names)]


@pytest.mark.parametrize("every", [False, pytest.param(True, marks=[pytest.mark.slow, pytest.mark.skipif(
    not NIGHTLY, reason="two runs per write step, ~940 runs, over half an hour: PHASEJAX_NIGHTLY=1")])],
    ids=["kinds", "every"])
def test_a_full_disk_at_every_kind_of_write_step_resumes_to_the_identical_dataset(reference, tmp_path, capsys,
                                                                                  monkeypatch, every):
    from phasejax.cli import main
    from phasejax.sweeps import faults

    job_file = tmp_path / "tiny.yaml"
    job_file.write_text(yaml.safe_dump(JOB))
    out = tmp_path / "out"
    args = ["run", str(job_file), "--out", str(out), "--netcdf", "--quiet"]
    steps = _every_write_step(tmp_path, job_file) if every else FULL_DISK
    for match, k in steps:
        monkeypatch.setenv(faults.FAULT_SIGNAL, "ENOSPC")
        monkeypatch.setenv(faults.FAULT_MATCH, match)
        monkeypatch.setenv(faults.FAULT_AT, str(k))
        monkeypatch.setattr(faults, "_count", 0)
        with pytest.raises(SystemExit) as exit_info:
            main(args)
        err = capsys.readouterr().err.splitlines()
        assert exit_info.value.code == 1, (match, k, err)
        assert err[-1].startswith(f"phasejax: error: {out}") and err[-1].endswith(
            "No space left on device (rerun the same command to resume once it is fixed)"), (match, k, err)
        assert not any("Traceback" in line for line in err)
        if every:  # each step on its own: the disk full there, then space again
            _resume_to_the_reference(main, args, out, reference, capsys, monkeypatch)
            shutil.rmtree(out)
    if not every:  # the chain of failures on one store, then space again
        _resume_to_the_reference(main, args, out, reference, capsys, monkeypatch)


def _resume_to_the_reference(main, args, out, reference, capsys, monkeypatch):
    from phasejax.sweeps import faults

    for name in (faults.FAULT_SIGNAL, faults.FAULT_MATCH, faults.FAULT_AT):
        monkeypatch.delenv(name, raising=False)
    with pytest.raises(SystemExit) as exit_info:
        main(args)
    assert exit_info.value.code == 0, capsys.readouterr().err
    xr.testing.assert_identical(open_dataset(out / "tiny.zarr"), reference[0])
    np.testing.assert_array_equal(open_dataset(out / "tiny.nc")["n_r"].values, reference[0]["n_r"].values)
    assert sorted(p.name for p in out.iterdir()) == ["tiny.nc", "tiny.zarr"]  # no temporary left, no lock


# ---------------------------------------------------------------- generated store damage

def _store_files(path):
    return sorted(str(p.relative_to(path)) for p in path.rglob("*") if p.is_file())


@pytest.fixture(scope="module")
def reference_files(reference):
    return _store_files(reference[1])


def _damage_strategy():
    from hypothesis import strategies as st

    junk_json = st.one_of(st.just("{not json"), st.just("[]"), st.just("null"), st.just('{"shape": "x"}'),
                          st.just('{"zarr_format": 3}'), st.text(max_size=20))
    junk_attr = st.one_of(st.none(), st.booleans(), st.integers(-3, 10), st.text(max_size=8),
                          st.lists(st.booleans(), max_size=8), st.just("{not json"))
    return st.lists(st.one_of(
        st.tuples(st.just("delete"), st.integers(0, 10**6)),
        st.tuples(st.just("metadata"), st.integers(0, 10**6), junk_json),
        st.tuples(st.just("attribute"), st.sampled_from(["tiles_done", "complete", "registry", "stored_variables",
                                                          "tiled_variables", "template_variables", "config",
                                                          "fingerprint"]), junk_attr),
    ), min_size=1, max_size=3)


def test_generated_store_damage_is_refused_as_one_clear_error_or_changes_nothing(reference, reference_files,
                                                                                  tmp_path_factory):
    """Deleted files, metadata files replaced by junk, attributes edited to junk, up to three
    at once, on a finished store: `open_dataset` either refuses with a `ConfigError` or
    returns exactly the uninterrupted run's dataset (with any edited attribute that the
    reading does not use as edited); nothing else (no other exception, no silently
    different data). Corrupted chunk bytes are not among them: docs/reliability.md,
    "Known not to hold"."""
    from hypothesis import HealthCheck, given, settings

    metadata = [f for f in reference_files if f.rsplit("/", 1)[-1].startswith(".z")]

    @settings(max_examples=40 * (10 if NIGHTLY else 1), deadline=None,
              suppress_health_check=[HealthCheck.function_scoped_fixture])
    @given(_damage_strategy())
    def check(actions):
        path = tmp_path_factory.mktemp("damaged") / "tiny.zarr"
        shutil.copytree(reference[1], path)
        expected = reference[0].copy()
        for action in actions:
            if action[0] == "delete":
                files = _store_files(path)
                if files:
                    (path / files[action[1] % len(files)]).unlink()
            elif action[0] == "metadata":
                (path / metadata[action[1] % len(metadata)]).write_text(action[2])
            else:
                try:
                    attrs = json.loads((path / ".zattrs").read_text())
                except (OSError, ValueError):
                    continue
                attrs[action[1]] = action[2]
                (path / ".zattrs").write_text(json.dumps(attrs))
                expected.attrs[action[1]] = action[2]  # an attribute the reading does not use is the user's edit
        try:
            ds = open_dataset(path)
        except ConfigError as err:
            assert str(err) and str(path) in str(err).splitlines()[0], str(err)
            return
        xr.testing.assert_identical(ds, expected)

    check()
