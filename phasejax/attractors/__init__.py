"""Attractors at one parameter point: mapping initial conditions to outcomes
(`mapping`), reading a trajectory's window (`detect`), naming what it found
(`classify`), grouping into distinct attractors modulo symmetries (`group`),
certifying them by Newton's method (`certify`), and the catalogue that puts it
together (`catalogue`); `lyapunov_spectrum` for one orbit's leading exponents."""

from .catalogue import Attractor, Catalogue, catalogue, catalogue_cells, catalogue_grid
from .certify import Certificate, CertifyOptions, certify_cells
from .kinds import Kind
from .lyapunov import LyapunovSpectrum, lyapunov_spectrum
from .mapping import GroupingOptions, MappingOptions
from .sampling import default_box, sample_box

__all__ = ["Attractor", "Catalogue", "Certificate", "CertifyOptions", "certify_cells", "catalogue", "catalogue_cells",
           "catalogue_grid", "Kind", "GroupingOptions", "MappingOptions", "LyapunovSpectrum", "lyapunov_spectrum",
           "default_box", "sample_box"]
