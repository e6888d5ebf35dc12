"""CI's phase-diagram snapshot: configs/ci_snapshot.yaml recomputed and compared with the stored result.

Rule (phasejax.sweeps.snapshot): n_r and the set of classes must match exactly in
every cell that neither run flags near a boundary. Regenerate deliberately with
`python scripts/update_snapshot.py`.
"""

import json
from pathlib import Path

import pytest

from phasejax.config import load_job
from phasejax.sweeps import run_job
from phasejax.sweeps.snapshot import compare, label_agreement, snapshot

ROOT = Path(__file__).parent.parent
STORED = json.loads((ROOT / "tests" / "snapshots" / "ci_snapshot.json").read_text())


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    ds, _ = run_job(load_job(ROOT / "configs" / "ci_snapshot.yaml"), tmp_path_factory.mktemp("snap"),
                    log=lambda _: None)
    return snapshot(ds)


def test_phase_diagram_matches_snapshot(fresh):
    problems, compared = compare(STORED, fresh)
    assert compared >= len(STORED["cells"]) // 2, f"only {compared} cells away from boundaries: the test says little"
    assert not problems, "phase diagram changed (regenerate with scripts/update_snapshot.py if meant):\n" + \
        "\n".join(problems)
    assert label_agreement(STORED, fresh) > 0.9


def test_compare_reports_what_changed():
    changed = json.loads(json.dumps(STORED))
    cell = next(c for c in changed["cells"] if not c["near_boundary"])
    cell["n_r"] += 1
    cell["classes"] = cell["classes"] + ["rolling 1:7"]
    problems, _ = compare(STORED, changed)
    assert any(f"n_r {cell['n_r'] - 1} -> {cell['n_r']}" in p for p in problems)
    assert any("gained ['rolling 1:7']" in p for p in problems)
