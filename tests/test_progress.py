"""Progress bars: on stderr when it is a terminal, never with --quiet, never on stdout."""

import io
import os
import subprocess
import sys
import time

import pytest

from phasejax.cli._progress import Bar


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_bar_draws_on_a_terminal_and_logs_above_it():
    stream = _Terminal()
    with Bar("quick: cells", 400, stream=stream) as bar:
        assert bar.enabled
        bar.log("[quick] borders: something")
        bar.update(40, "1,234 trajectories/s, ETA 2 min 03 s")
    text = stream.getvalue()
    assert "quick: cells" in text and "40/400" in text and "ETA 2 min 03 s" in text
    assert "[quick] borders: something" in text


def test_no_bar_when_quiet_or_not_a_terminal():
    for stream, quiet in ((_Terminal(), True), (io.StringIO(), False)):
        with Bar("cells", 10, quiet=quiet, stream=stream) as bar:
            assert not bar.enabled
            bar.update(5, "info")
            bar.advance()
            bar.log("[job] tile 1/2: 5/10 cells")
        assert stream.getvalue() == "[job] tile 1/2: 5/10 cells\n"


def _attractors_on_a_terminal(*extra):
    """`phasejax attractors` (tiny) with stderr on a pseudo-terminal and stdout on a pipe."""
    master, slave = os.openpty()
    cmd = [sys.executable, "-m", "phasejax.cli", "attractors", "--model", "fixed_rod", "--n-ic", "8",
           "--t-transient", "10", "--window", "5", "--max-time", "30", "--no-certify", *extra]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=slave, text=True)
    os.close(slave)
    chunks = []
    deadline = time.time() + 240
    while time.time() < deadline:
        try:
            data = os.read(master, 4096)
        except OSError:
            break
        if not data:
            break
        chunks.append(data)
    out = proc.stdout.read()
    proc.wait(timeout=60)
    os.close(master)
    return proc.returncode, out, b"".join(chunks).decode(errors="replace")


@pytest.mark.slow  # a catalogue under a pseudo-terminal
def test_attractors_bar_goes_to_a_terminal_stderr_only():
    code, out, err = _attractors_on_a_terminal()
    assert code == 0
    assert "trajectories settled" in err and "8/8" in err
    assert out.startswith("fixed_rod at a = 1.9") and "trajectories settled" not in out
    code, out_quiet, err = _attractors_on_a_terminal("--quiet")
    assert code == 0 and "trajectories settled" not in err and out_quiet == out
