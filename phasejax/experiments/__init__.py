"""Experiments built on schedules and the attractor search: the paper's
direction switching (`switching`)."""

from .switching import StartingMode, SwitchResult, SwitchRun, switching_experiment

__all__ = ["StartingMode", "SwitchResult", "SwitchRun", "switching_experiment"]
