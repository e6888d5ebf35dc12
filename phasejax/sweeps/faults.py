"""A test hook that kills the process at a chosen write step (fault-injection tests).

With ``PHASEJAX_FAULT_AT=k`` in the environment, the process sends itself
SIGKILL at its k-th *write step*: every file the zarr store layer writes
(metadata, chunks, attributes) and every named step of `TileStore` (the rename
that makes a new store appear, the attribute write that marks it complete).
With ``PHASEJAX_FAULT_LOG=FILE`` each step is appended to FILE as one line
(its number and name), so a test can count a run's steps and spread its kills
over them. With ``PHASEJAX_FAULT_MATCH=TEXT`` only the steps whose name holds
TEXT are counted (``PHASEJAX_FAULT_MATCH="write label/" PHASEJAX_FAULT_AT=2``:
killed as it writes the second tile's labels). None of these is set in
normal use, and then nothing is patched. ``PHASEJAX_FAULT_SIGNAL=INT`` sends
SIGINT (Ctrl-C) instead of SIGKILL, ``TERM`` SIGTERM; ``ENOSPC`` raises the
error of a full disk at that step instead (``OSError`` with errno ENOSPC naming
the file), as a write would.

``PHASEJAX_FAULT_WORKER=FILE``: the first Dask worker task to start while FILE
does not exist creates it and kills its worker process (SIGKILL), as a
machine lost mid-job would.
"""

from __future__ import annotations

import errno
import os
import signal
import threading

FAULT_AT = "PHASEJAX_FAULT_AT"
FAULT_LOG = "PHASEJAX_FAULT_LOG"
FAULT_MATCH = "PHASEJAX_FAULT_MATCH"
FAULT_SIGNAL = "PHASEJAX_FAULT_SIGNAL"
FAULT_WORKER = "PHASEJAX_FAULT_WORKER"

_lock = threading.Lock()
_count = 0
_installed = False


def step(name: str, path: str | None = None) -> None:
    """One write step (of the file `path`, where it writes one): logged, and the process
    killed here (or the disk found full) if this is step k."""
    global _count
    at, log = os.environ.get(FAULT_AT), os.environ.get(FAULT_LOG)
    if not at and not log:
        return
    if os.environ.get(FAULT_MATCH, "") not in name:
        return
    with _lock:
        _count += 1
        n = _count
    if log:
        with open(log, "a") as f:
            f.write(f"{n} {name}\n")
    if at and n == int(at):
        how = os.environ.get(FAULT_SIGNAL, "KILL")
        if how == "ENOSPC":
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), path or name)
        os.kill(os.getpid(), getattr(signal, f"SIG{how}"))


def worker_task() -> None:
    """Called as a Dask worker starts a task: kill this worker once, if asked to."""
    flag = os.environ.get(FAULT_WORKER)
    if not flag:
        return
    try:
        fd = os.open(flag, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return
    os.write(fd, str(os.getpid()).encode())
    os.close(fd)
    os.kill(os.getpid(), signal.SIGKILL)


def install() -> None:
    """Count every file zarr's local store writes as a step (only when the hook is asked for)."""
    global _installed
    if _installed or not (os.environ.get(FAULT_AT) or os.environ.get(FAULT_LOG)):
        return
    from zarr.storage import LocalStore

    original = LocalStore._set

    async def counted(self, key, value, *args, **kwargs):
        step(f"write {key}", str(self.root / key))
        return await original(self, key, value, *args, **kwargs)

    LocalStore._set = counted
    _installed = True
