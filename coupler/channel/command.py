"""``erosim stats``: average a case, write its statistics and figures, print a summary.

The steps, in order: the statistics (:func:`coupler.channel.statistics.compute_statistics`),
the comparison with MKM (:mod:`coupler.channel.comparison`), the HDF5 file
(:mod:`coupler.channel.output`), the figures (:mod:`coupler.channel.plots`, imported only
when plotting, so that the statistics need no matplotlib) and the summary table.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from coupler.channel.comparison import compare_with_mkm
from coupler.channel.output import format_summary, summary_dict, write_statistics_hdf5
from coupler.channel.reference import load_mkm_chan180
from coupler.channel.statistics import compute_statistics

__all__ = ["DEFAULT_OUTPUT", "run_stats"]

DEFAULT_OUTPUT = Path("postProcessing") / "erosim_stats" / "stats.h5"


def run_stats(
    case_dir: str | Path,
    t_start: float | None = None,
    t_end: float | None = None,
    output: str | Path | None = None,
    plots: bool = True,
    quiet: bool = False,
) -> dict[str, Any]:
    """Average a case, write HDF5 and figures, compare with MKM, print a summary.

    Parameters
    ----------
    case_dir : str or Path
        The case directory.
    t_start, t_end : float, optional
        Inclusive window (default: second half of the written times).
    output : str or Path, optional
        HDF5 file; default ``<case>/postProcessing/erosim_stats/stats.h5``. The figures go
        next to it (``u_plus.png``, ``rms_plus.png``, ``shear_stress.png``).
    plots : bool
        Write the PNG figures.
    quiet : bool
        Do not print the summary table.

    Returns
    -------
    dict
        :func:`coupler.channel.output.summary_dict`: JSON-serialisable (NaN where a value
        is undefined).
    """
    stats = compute_statistics(case_dir, t_start, t_end)
    comparison = compare_with_mkm(stats)
    path = Path(output) if output is not None else Path(case_dir) / DEFAULT_OUTPUT
    outputs = [write_statistics_hdf5(stats, path, comparison)]
    if plots:
        from coupler.channel.plots import plot_statistics

        outputs += plot_statistics(stats, path.parent, load_mkm_chan180())
    summary = summary_dict(stats, comparison, outputs)
    if not quiet:
        print(format_summary(summary))
    return summary
