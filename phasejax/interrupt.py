"""Ctrl-C (and SIGTERM) for long commands: one exception, raised where it cannot be lost.

`phasejax` installs `handler` for SIGINT and SIGTERM while a command runs. The
first signal raises `Interrupted` wherever Python is, and remembers it: Python runs
signal handlers between any two bytecodes, also inside garbage-collector and
weakref callbacks, where an exception is printed and dropped (seen: jax's
`_xla_gc_callback`), so the job went on. `check()`, called by the sweeps at
every tile, raises it again there; a second Ctrl-C ends the process at once
(exit 128 + the signal's number: 130 for Ctrl-C, 143 for SIGTERM). Either
way the store is valid and the same command resumes.
"""

from __future__ import annotations

import os
import signal
import sys

MESSAGE = "interrupted: rerun the same command to resume"
TERMINATED = "terminated: rerun the same command to resume"
_pending: int | None = None  # the signal received, if any


class Interrupted(BaseException):
    """Ctrl-C (SIGINT) or SIGTERM: not a KeyboardInterrupt, which click would turn into
    an empty line on stderr and exit code 1."""

    def __init__(self, signum: int = signal.SIGINT):
        super().__init__(signum)
        self.signum = int(signum)

    @property
    def message(self) -> str:
        return TERMINATED if self.signum == signal.SIGTERM else MESSAGE

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


def reset() -> None:
    global _pending
    _pending = None


def handler(signum, frame) -> None:
    global _pending
    if _pending is not None:  # the first one was swallowed somewhere, or cleanup hangs: stop now
        stop = Interrupted(signum)
        print(f"phasejax: error: {stop.message}", file=sys.stderr, flush=True)
        os._exit(stop.exit_code)
    _pending = int(signum)
    raise Interrupted(signum)


def check() -> None:
    """Raise `Interrupted` if a signal came (and its exception was lost)."""
    if _pending is not None:
        raise Interrupted(_pending)
