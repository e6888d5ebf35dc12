"""Progress bars on stderr for the long commands (`run`, `continue`, `attractors`, `bench`).

A bar is drawn (with rich) only when stderr is a terminal and ``--quiet`` is
not given; otherwise nothing is drawn and the commands' plain log lines
(one per tile, per stage) go to stderr as before. stdout is never touched.
"""

from __future__ import annotations

import sys


class Bar:
    """One progress bar, or nothing: `update` sets how far it is and a line of details."""

    def __init__(self, description: str, total: float | None, *, quiet: bool = False, stream=None):
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = not quiet and _is_terminal(self.stream)
        self._progress = None
        self.description, self.total = description, total

    def __enter__(self) -> "Bar":
        if self.enabled:
            from rich.console import Console
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, SpinnerColumn, TextColumn,
                                       TimeElapsedColumn)

            self._progress = Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(bar_width=20),
                                      MofNCompleteColumn(), TimeElapsedColumn(), TextColumn("{task.fields[info]}"),
                                      console=Console(file=self.stream), transient=False)
            self._progress.start()
            self._task = self._progress.add_task(self.description, total=self.total, info="")
        return self

    def __exit__(self, *exc) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None

    def update(self, completed: float | None = None, info: str | None = None, *, total: float | None = None,
               description: str | None = None) -> None:
        if self._progress is None:
            return
        changes = {k: v for k, v in (("completed", completed), ("total", total), ("description", description))
                   if v is not None}
        if info is not None:
            changes["info"] = info
        self._progress.update(self._task, **changes)

    def advance(self, steps: float = 1) -> None:
        if self._progress is not None:
            self._progress.advance(self._task, steps)

    def log(self, message: str) -> None:
        """A message line: above the bar when there is one, else plainly on stderr."""
        if self._progress is not None:
            self._progress.console.print(message, markup=False, highlight=False)
        else:
            print(message, file=self.stream, flush=True)


def _is_terminal(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def quiet_option(f):
    import click

    return click.option("--quiet", "-q", is_flag=True,
                        help="No progress bar (there is none either when stderr is not a terminal).")(f)
