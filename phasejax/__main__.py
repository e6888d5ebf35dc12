"""`python -m phasejax ...`: the command line, as the `phasejax` script runs it."""

from .cli import main

main()
