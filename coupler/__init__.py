"""erosim's coupler: scenes, OpenFOAM cases and runs, the coupled run of the fluid and the solid,
the immersed wall's checks, channel statistics, reports and benchmarks.

The fluid speaks non-dimensional units, the solid SI; every conversion lives in
``coupler.scaling``.
"""

__version__ = "0.1.0"
