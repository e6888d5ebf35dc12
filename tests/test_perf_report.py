"""scripts/perf_report.py: tables written between the page's markers from saved JSON records
(replaced in place on a rerun, the full variant preferred to the quick one, a missing record
named with its command), and docs/performance.md is what its saved records render to."""

import importlib.util
import json
import shutil
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "perf_report.py"
MACHINE = {"cores": 2, "cpu": "Test CPU", "python": "3.11.0"}


@pytest.fixture(scope="module")
def report():
    spec = importlib.util.spec_from_file_location("perf_report", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def _w1(variant, phasejax_wall):
    methods = {"phasejax": phasejax_wall, "numba_rk4": 3 * phasejax_wall}
    results = {name: {"wall_s": wall, "compile_s": 0.5, "traj_steps_per_s": 2.4e8 / wall, "steps": 240_000_000,
                      "peak_rss_mb": 400.0, "trajectories_measured": 4096, "scaled": False}
               for name, wall in methods.items()}
    command = "phasejax bench --quick --json" if variant == "quick" else "phasejax bench --json"
    return {"name": "w1", "command": command, "variant": variant, "date": "2026-01-02", "machine": MACHINE,
            "result": {"workload": {"n_trajectories": 4096, "t1": 600.0, "dtype": "float64", "host_devices": 2},
                       "results": results, "ratios": {"numba_rk4": 3.0}, "max_final_state_diff": 2.7e-3,
                       "fraction_within_tolerance_of_phasejax": {"phasejax": 1.0, "numba_rk4": 0.998},
                       "tolerance": 0.01}}


def _page(tmp_path, report):
    page = tmp_path / "page.md"
    page.write_text("# Page\n\n" + "".join(f"text {t}\n<!-- perf_report: {t} -->\nold\n<!-- /perf_report -->\n\n"
                                         for t in report.TABLES) + "end\n")
    return page


def test_tables_replace_what_is_between_the_markers_and_prefer_the_full_variant(tmp_path, report):
    results, page = tmp_path / "results", _page(tmp_path, report)
    results.mkdir()
    (results / "w1_quick.json").write_text(json.dumps(_w1("quick", 6.0)))
    report.write_page(results, page)
    text = page.read_text()
    assert "old" not in text and text.startswith("# Page") and text.endswith("end\n")
    w1 = text.split("<!-- perf_report: w1 -->")[1].split("<!-- /perf_report -->")[0]
    assert "| `numba_rk4` | 18.00 |" in w1 and "| 3 |" in w1  # its wall time and its ratio to phasejax
    assert "`phasejax bench --quick --json`" in w1 and "quick variant" in w1 and "`phasejax bench --json`" in w1
    assert "2 cores (Test CPU)" in w1
    # a table without a record says which command measures it
    assert "Not measured on this machine yet: `python scripts/stream_step_cost.py --json`" in text

    (results / "w1.json").write_text(json.dumps(_w1("full", 5.0)))
    report.write_page(results, page)
    again = page.read_text()
    w1 = again.split("<!-- perf_report: w1 -->")[1].split("<!-- /perf_report -->")[0]
    assert "| `phasejax` | 5.00 |" in w1 and "6.00" not in w1 and "quick variant" not in w1
    assert again.count("<!-- perf_report: w1 -->") == 1 and again.count("<!-- /perf_report -->") == len(report.TABLES)
    report.write_page(results, page)
    assert page.read_text() == again  # a rerun on the same records changes nothing


def test_a_page_without_a_tables_markers_is_refused_by_name(tmp_path, report):
    page = tmp_path / "page.md"
    page.write_text(_page(tmp_path, report).read_text().replace("<!-- perf_report: stream -->", ""))
    with pytest.raises(SystemExit, match="perf_report: stream"):
        report.write_page(tmp_path, page)


def test_the_page_is_what_its_saved_records_render_to(tmp_path, report):
    page = tmp_path / "performance.md"
    shutil.copy(report.PAGE, page)
    report.write_page(report.RESULTS, page)
    assert page.read_text() == report.PAGE.read_text(), \
        "docs/performance.md's tables differ from docs/figures/perf/: python scripts/perf_report.py --from-json " \
        "docs/figures/perf"
