"""Matplotlib figures from results. Nothing here runs a simulation, except
`animate_barrel`, which integrates the trajectory it animates."""

from .animation import animate_barrel, draw_barrel_animation
from .timeseries import plot_modes, plot_window

__all__ = ["animate_barrel", "draw_barrel_animation", "plot_modes", "plot_window"]
