"""Channel statistics: plane- and time-averaged profiles of a channel DNS, compared with MKM.

One module per job, in the order of the algorithm (:mod:`coupler.channel.statistics` states it
step by step):

- :mod:`~coupler.channel.geometry`: the channel box, grid, walls and viscosity of a case;
- :mod:`~coupler.channel.moments`: x-y plane moments per snapshot, then their time mean;
- :mod:`~coupler.channel.walls`: wall shear stress and the wall-unit profiles of each wall;
- :mod:`~coupler.channel.forcing`: the mean driving pressure gradient from the solver's logs;
- :mod:`~coupler.channel.statistics`: the algorithm over a case's snapshots;
- :mod:`~coupler.channel.reference`: the law of the wall and Moser, Kim & Mansour's DNS;
- :mod:`~coupler.channel.comparison`: the deviation of the profiles from MKM;
- :mod:`~coupler.channel.output`: the HDF5 file and the summary;
- :mod:`~coupler.channel.command`: ``erosim stats`` (:func:`run_stats`);
- :mod:`~coupler.channel.plots`: the figures, the one module that needs matplotlib; it is not
  imported here, only when figures are drawn.
"""

from __future__ import annotations

from coupler.channel.command import DEFAULT_OUTPUT, run_stats
from coupler.channel.comparison import compare_with_mkm
from coupler.channel.errors import StatsError
from coupler.channel.forcing import DEFAULT_OPTION_NAME, mean_pressure_gradient
from coupler.channel.geometry import ChannelGeometry, load_channel_geometry
from coupler.channel.moments import combine_moments, plane_moments, time_mean_moments
from coupler.channel.output import format_summary, summary_dict, write_statistics_hdf5
from coupler.channel.reference import (
    KAPPA,
    LOG_LAW_B,
    MKM_CITATION,
    MKMReference,
    load_mkm_chan180,
)
from coupler.channel.statistics import (
    ChannelStatistics,
    compute_statistics,
    select_window,
    statistics_from_moments,
)
from coupler.channel.walls import (
    WallStatistics,
    fold_walls,
    mean_velocity_gradient,
    wall_gradient,
    wall_profile,
    wall_statistics,
    with_wall_stress,
)

__all__ = [
    "DEFAULT_OPTION_NAME",
    "DEFAULT_OUTPUT",
    "KAPPA",
    "LOG_LAW_B",
    "MKM_CITATION",
    "ChannelGeometry",
    "ChannelStatistics",
    "MKMReference",
    "StatsError",
    "WallStatistics",
    "combine_moments",
    "compare_with_mkm",
    "compute_statistics",
    "fold_walls",
    "format_summary",
    "load_channel_geometry",
    "load_mkm_chan180",
    "mean_pressure_gradient",
    "mean_velocity_gradient",
    "plane_moments",
    "run_stats",
    "select_window",
    "statistics_from_moments",
    "summary_dict",
    "time_mean_moments",
    "wall_gradient",
    "wall_profile",
    "wall_statistics",
    "with_wall_stress",
    "write_statistics_hdf5",
]
