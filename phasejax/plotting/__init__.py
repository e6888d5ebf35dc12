"""Matplotlib figures from results. Nothing here runs a simulation."""

from .timeseries import plot_window

__all__ = ["plot_window"]
