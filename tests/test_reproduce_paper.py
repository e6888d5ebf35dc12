"""scripts/reproduce_paper.py: the list of the paper's figures, one figure made at a small
size into a tmp folder, and the refusal of a figure it does not make."""

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "reproduce_paper.py"


def _script():
    spec = importlib.util.spec_from_file_location("reproduce_paper", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def _run(*args, timeout=120):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, str(SCRIPT), *args], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=timeout)


def test_list_names_every_figure_with_its_cost_and_what_is_not_covered():
    entries = _script().ENTRIES
    result = _run("--list")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    for entry in entries:
        row = next(line for line in lines if line.startswith(entry.key + " "))
        assert entry.paper in row and row.count("~") == 2  # full and --quick estimates
        assert all(name in row for name in entry.outputs)
    assert "1:5" in result.stdout.split("not covered yet:")[1]
    # every file an entry regenerates is one docs/ shows, so a rename on either side is caught here
    for entry in entries:
        for name in entry.outputs:
            assert (ROOT / "docs" / "figures" / name).is_file(), (entry.key, name)
    paper_figures = {e.paper for e in entries if e.paper.startswith("Fig.")}
    assert {"Fig. 2", "Fig. 4", "Fig. 6", "Fig. 7", "Fig. 8", "Fig. 9"} <= paper_figures


def test_a_figure_it_does_not_make_is_refused():
    result = _run("--only", "fig5")
    assert result.returncode == 2
    assert "invalid choice: 'fig5'" in result.stderr


@pytest.mark.slow  # a basin map job end to end
def test_quick_basins_map_is_drawn_into_the_given_folder(tmp_path):
    committed = ROOT / "docs" / "figures" / "basins_1p9_0p25.png"
    before = committed.stat().st_mtime_ns
    out, work = tmp_path / "figures", tmp_path / "work"
    result = _run("--only", "basins", "--quick", "--out", str(out), "--work", str(work), timeout=240)
    assert result.returncode == 0, result.stderr[-2000:]
    png = out / "basins_1p9_0p25.png"
    image = np.asarray(Image.open(png).convert("RGB"))
    assert image.shape[0] > 300 and image.shape[1] > 400
    # the map of (1.9, 0.25) holds five attractors (1:1 and 1:3 with their mirror twins, 0:1),
    # each drawn in its own colour: a blank or one-colour image has far fewer
    colours, counts = np.unique(image.reshape(-1, 3), axis=0, return_counts=True)
    assert (counts > 2000).sum() >= 6  # the five basins and the white background
    # the small job the chain ran is the shipped one, renamed, at (1.9, 0.25)
    from phasejax.sweeps import open_dataset

    ds = open_dataset(work / "basins_1p9_0p25_quick.zarr")
    assert {"rolling 1:1 +", "rolling 1:1 -", "rolling 1:3 +", "rolling 1:3 -", "cycle 0:1"} <= set(
        ds["class"].values.tolist())
    assert ds.sizes["dphi_0"] * ds.sizes["x_0"] == 96
    assert committed.stat().st_mtime_ns == before  # --out keeps the committed figure as it is
