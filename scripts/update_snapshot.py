"""Regenerate tests/snapshots/ci_snapshot.json from configs/ci_snapshot.yaml.

Run deliberately, after a change that is meant to change the phase diagram:

    python scripts/update_snapshot.py

and commit the new snapshot with a message that says why it changed. The old
and new snapshots are compared first, and the differences printed.
"""

import json
import sys
import tempfile
from pathlib import Path

from phasejax.config import load_job
from phasejax.sweeps import run_job
from phasejax.sweeps.snapshot import compare, label_agreement, snapshot

ROOT = Path(__file__).resolve().parent.parent
TARGET = ROOT / "tests" / "snapshots" / "ci_snapshot.json"


def main() -> None:
    job = load_job(ROOT / "configs" / "ci_snapshot.yaml")
    with tempfile.TemporaryDirectory() as directory:
        ds, summary = run_job(job, directory, log=lambda msg: print(msg, file=sys.stderr))
        fresh = snapshot(ds)
    if TARGET.exists():
        stored = json.loads(TARGET.read_text())
        problems, compared = compare(stored, fresh)
        print(f"{compared} cells compared; {len(problems)} differences; "
              f"label agreement {label_agreement(stored, fresh):.3f}")
        for line in problems:
            print("  " + line)
    TARGET.parent.mkdir(parents=True, exist_ok=True)
    TARGET.write_text(json.dumps(fresh, indent=1) + "\n")
    print(f"wrote {TARGET.relative_to(ROOT)} ({summary['wall_s']:.1f} s)")


if __name__ == "__main__":
    main()
