"""The channel statistics' old single-module names, kept importable while callers move.

Everything here now lives in the modules of :mod:`coupler.channel` (one job each) and is
re-exported by the package itself: import from ``coupler.channel`` (or the module named
below), not from here. ``mean_with_error`` moved to :mod:`coupler.timeseries`.
"""

from __future__ import annotations

from coupler.channel.command import DEFAULT_OUTPUT, run_stats
from coupler.channel.comparison import compare_with_mkm
from coupler.channel.errors import StatsError
from coupler.channel.forcing import DEFAULT_OPTION_NAME, SOLVER_LOG, mean_pressure_gradient
from coupler.channel.geometry import CASE_FILE, ChannelGeometry, load_channel_geometry
from coupler.channel.moments import combine_moments, plane_moments
from coupler.channel.output import format_summary, summary_dict, write_statistics_hdf5
from coupler.channel.reference import (
    KAPPA,
    LOG_LAW_B,
    MKM_CITATION,
    MKMReference,
    load_mkm_chan180,
)
from coupler.channel.statistics import (
    COMPONENTS,
    ChannelStatistics,
    compute_statistics,
    select_window,
)
from coupler.channel.walls import WallStatistics, wall_gradient
from coupler.timeseries import mean_with_error

__all__ = [
    "CASE_FILE",
    "COMPONENTS",
    "DEFAULT_OPTION_NAME",
    "DEFAULT_OUTPUT",
    "KAPPA",
    "LOG_LAW_B",
    "MKM_CITATION",
    "SOLVER_LOG",
    "ChannelGeometry",
    "ChannelStatistics",
    "MKMReference",
    "StatsError",
    "WallStatistics",
    "combine_moments",
    "compare_with_mkm",
    "compute_statistics",
    "format_summary",
    "load_channel_geometry",
    "load_mkm_chan180",
    "mean_pressure_gradient",
    "mean_with_error",
    "plane_moments",
    "run_stats",
    "select_window",
    "summary_dict",
    "wall_gradient",
    "write_statistics_hdf5",
]
