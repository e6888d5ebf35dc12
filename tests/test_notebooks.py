"""Every notebook in notebooks/ runs from top to bottom at its small sizes (nbclient, a fresh kernel each).

The notebooks are stored without outputs; each writes its figures and datasets into
PHASEJAX_NOTEBOOK_OUT (here a temporary folder), not into the repository.
"""

import time
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))


def test_there_are_notebooks_and_they_are_stored_without_outputs():
    assert [p.name for p in NOTEBOOKS][:2] == ["01_tour.ipynb", "02_paper_figures.ipynb"]
    for path in NOTEBOOKS:
        nb = nbformat.read(path, as_version=4)
        assert all(not c.get("outputs") and c.get("execution_count") is None
                   for c in nb.cells if c.cell_type == "code"), f"{path.name} is stored with outputs"


@pytest.mark.timeout(600)
# each notebook runs its pipelines end to end in a fresh kernel, in the README's test command:
# a notebook that breaks fails it
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, tmp_path, monkeypatch):
    monkeypatch.setenv("PHASEJAX_NOTEBOOK_OUT", str(tmp_path))
    monkeypatch.delenv("PHASEJAX_FULL", raising=False)
    nb = nbformat.read(path, as_version=4)
    start = time.perf_counter()
    nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                            resources={"metadata": {"path": str(path.parent)}}).execute()
    wall = time.perf_counter() - start
    errors = [o for c in nb.cells for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert pngs, "the notebook drew no figure"
    print(f"{path.name}: {wall:.1f} s, figures {pngs}")
