"""``erosim report``: the analyses of a coupled run (the thesis's chapter 5) as one page.

Modules, one concept each: ``data`` (the run's history, streamed), ``flow`` (profiles and wall
stresses, 5.1.1), ``loads`` (wall-stress PDFs, 5.1.2), ``damage`` (maps, first particle, broken
bonds, shear strength, 5.1.3 and 5.2.1), ``erosion`` (sectors, erosion velocity and law, 5.2.2
and 5.3), ``page`` (the JSON and the Markdown page).
"""

from .erosion import Region, fit_erosion_law, parse_region
from .page import make_report

__all__ = ["Region", "fit_erosion_law", "make_report", "parse_region"]
