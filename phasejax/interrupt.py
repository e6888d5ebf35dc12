"""Ctrl-C for long commands: one exception, raised where it cannot be lost.

`phasejax` installs `handler` for SIGINT while a command runs. The first
Ctrl-C raises `Interrupted` wherever Python is, and remembers it: Python runs
signal handlers between any two bytecodes, also inside garbage-collector and
weakref callbacks, where an exception is printed and dropped (seen: jax's
`_xla_gc_callback`), so the job went on. `check()`, called by the sweeps at
every tile, raises it again there; a second Ctrl-C ends the process at once
(exit 130). Either way the store is valid and the same command resumes.
"""

from __future__ import annotations

import os
import sys

MESSAGE = "interrupted: rerun the same command to resume"
_pending = False


class Interrupted(BaseException):
    """Ctrl-C (SIGINT): not a KeyboardInterrupt, which click would turn into an
    empty line on stderr and exit code 1."""


def reset() -> None:
    global _pending
    _pending = False


def handler(signum, frame) -> None:
    global _pending
    if _pending:  # the first one was swallowed somewhere, or cleanup hangs: stop now
        print(f"phasejax: error: {MESSAGE}", file=sys.stderr, flush=True)
        os._exit(130)
    _pending = True
    raise Interrupted()


def check() -> None:
    """Raise `Interrupted` if Ctrl-C was pressed (and its exception lost)."""
    if _pending:
        raise Interrupted()
