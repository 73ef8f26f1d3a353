"""erosim's coupler: scenes, OpenFOAM cases and runs, statistics, and (later) the coupling loop.

The fluid speaks non-dimensional units, the solid SI; every conversion lives in
``coupler.scaling``.
"""

__version__ = "0.1.0"
