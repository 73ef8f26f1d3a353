"""Plane- and time-averaged statistics of a channel DNS written by OpenFOAM.

The channel is periodic in x (streamwise) and y (spanwise) with walls normal to z, in the
non-dimensional units of the case generator (:mod:`coupler.channel.geometry`).

The algorithm, for every written time in the window (:func:`select_window`):

1. read ``<time>/U`` (cell index ``i + nx*(j + ny*k)``, z slowest) and reshape it to
   ``(nz, ny*nx, 3)``;
2. average over each x-y plane: the plane mean ``m_s(z)`` and the plane covariance
   ``C_s(z) = <(u - m_s)(u - m_s)^T>``;

then over the snapshots (equal weights)

3. ``U(z) = mean_s m_s`` and ``R(z) = mean_s C_s + mean_s (m_s - U)(m_s - U)^T``, the
   fluctuations about the plane-and-time mean (steps 1-3: :mod:`coupler.channel.moments`);
4. at each wall, ``dU/dn`` from a second-order one-sided no-slip fit through the first two
   cell centres, ``tau_w = nu dU/dn``, ``u_tau = sqrt(tau_w)``, ``Re_tau = u_tau h/nu`` and
   the wall-unit profiles (:mod:`coupler.channel.walls`);
5. where the ``meanVelocityForce`` option recorded its pressure gradient ``G``, the momentum
   balance of the fluid between the walls gives ``2 tau_w = G (top_z - bottom_z)``
   (:mod:`coupler.channel.forcing`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from coupler.channel.errors import StatsError
from coupler.channel.forcing import DEFAULT_OPTION_NAME, mean_pressure_gradient
from coupler.channel.geometry import ChannelGeometry, load_channel_geometry
from coupler.channel.moments import time_mean_moments
from coupler.channel.walls import (
    WallStatistics,
    fold_walls,
    mean_velocity_gradient,
    wall_profile,
)
from coupler.foam.fields import FoamFileError, read_internal_field
from coupler.foam.times import time_directories, time_slack

__all__ = [
    "COMPONENTS",
    "ChannelStatistics",
    "compute_statistics",
    "select_window",
    "statistics_from_moments",
]

#: Stress components in the order of ``ChannelStatistics.reynolds_stress`` indices.
COMPONENTS = ("u", "v", "w")


@dataclass
class ChannelStatistics:
    """Plane- and time-averaged channel statistics.

    Attributes
    ----------
    case_dir : Path
        The averaged case.
    geometry : ChannelGeometry
        Box, grid and viscosity.
    times : numpy.ndarray
        Snapshot times used (the window is ``times[0]`` .. ``times[-1]``).
    z : numpy.ndarray
        Cell-centre heights.
    mean_velocity : numpy.ndarray
        ``(nz, 3)`` mean U, V, W.
    reynolds_stress : numpy.ndarray
        ``(nz, 3, 3)`` ``<u_i' u_j'>`` about the plane-and-time mean.
    walls : dict of str to WallStatistics
        ``"bottom"`` and ``"top"``.
    both_walls : WallStatistics
        The two walls' profiles averaged at equal wall distance, with the mean tau_w.
    pressure_gradient : float or None
        Time-mean driving pressure gradient G (None when not recorded).
    pressure_gradient_source : str
        Where G came from (``log.pimpleFoam`` or the ``uniform/`` files) or why it is None.
    extra : dict
        Further results a caller attaches (empty by default).
    """

    case_dir: Path
    geometry: ChannelGeometry
    times: np.ndarray
    z: np.ndarray
    mean_velocity: np.ndarray
    reynolds_stress: np.ndarray
    walls: dict[str, WallStatistics]
    both_walls: WallStatistics
    pressure_gradient: float | None
    pressure_gradient_source: str
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def n_snapshots(self) -> int:
        """Number of snapshots averaged."""
        return int(self.times.size)

    @property
    def rms(self) -> np.ndarray:
        """``(nz, 3)`` rms of u, v, w."""
        return np.sqrt(np.maximum(np.diagonal(self.reynolds_stress, axis1=1, axis2=2), 0.0))

    @property
    def velocity_gradient(self) -> np.ndarray:
        """dU/dz at the cell centres (second order; the no-slip wall values are used)."""
        return mean_velocity_gradient(self.z, self.mean_velocity[:, 0], self.geometry)

    @property
    def viscous_shear_stress(self) -> np.ndarray:
        """nu dU/dz."""
        return self.geometry.nu * self.velocity_gradient

    @property
    def reynolds_shear_stress(self) -> np.ndarray:
        """-<u'w'>."""
        return -self.reynolds_stress[:, 0, 2]

    @property
    def total_shear_stress(self) -> np.ndarray:
        """nu dU/dz - <u'w'>."""
        return self.viscous_shear_stress + self.reynolds_shear_stress


def select_window(
    times: Sequence[float], t_start: float | None = None, t_end: float | None = None
) -> list[float]:
    """Pick the snapshot times to average.

    Parameters
    ----------
    times : sequence of float
        Written times, sorted.
    t_start, t_end : float, optional
        Inclusive window. Without ``t_start`` the window starts at the second half of the
        written times up to ``t_end`` (time 0, the initial field, excluded).

    Returns
    -------
    list of float
        The chosen times (possibly empty).
    """

    chosen = [t for t in times if t_end is None or t <= t_end + time_slack(t_end)]
    if t_start is None:
        chosen = [t for t in chosen if t != 0.0]
        return chosen[len(chosen) // 2 :]
    return [t for t in chosen if t >= t_start - time_slack(t_start)]


def compute_statistics(
    case_dir: str | Path,
    t_start: float | None = None,
    t_end: float | None = None,
    option_name: str = DEFAULT_OPTION_NAME,
) -> ChannelStatistics:
    """Plane- and time-average every written ``U`` of a channel case in a time window.

    Parameters
    ----------
    case_dir : str or Path
        Case directory with ``erosim_case.json`` and time directories holding ``U``.
    t_start, t_end : float, optional
        Inclusive time window; by default the second half of the written times (time 0
        excluded), see :func:`select_window`.
    option_name : str
        Name of the ``meanVelocityForce`` fvOption (for the pressure gradient).

    Returns
    -------
    ChannelStatistics

    Raises
    ------
    StatsError
        Missing ``erosim_case.json``, no time directories, an empty window, a missing or
        malformed ``U``, or a field whose size does not match the mesh.
    """
    case_dir = Path(case_dir)
    geometry = load_channel_geometry(case_dir)
    written = time_directories(case_dir)
    if not written:
        hint = ""
        if any(case_dir.glob("processor*")):
            hint = " (found processor* directories: run reconstructPar first)"
        raise StatsError(f"{case_dir}: no time directories{hint}")
    directories = dict(written)
    times = select_window(list(directories), t_start, t_end)
    if not times:
        available = ", ".join(f"{t:g}" for t in directories)
        raise StatsError(
            f"{case_dir}: no written time in the window "
            f"[{'start' if t_start is None else t_start}, {'end' if t_end is None else t_end}]"
            f" (written: {available})"
        )
    mean_velocity, reynolds_stress = time_mean_moments(
        (_read_velocity(directories[time] / "U", geometry) for time in times), geometry
    )
    gradient, source = mean_pressure_gradient(case_dir, times, option_name)
    return statistics_from_moments(
        case_dir, geometry, times, mean_velocity, reynolds_stress, gradient, source
    )


def _read_velocity(path: Path, geometry: ChannelGeometry) -> np.ndarray:
    """One snapshot's cell velocities, ``(n_cells, 3)``, or a StatsError naming the file."""
    try:
        velocity = read_internal_field(path, geometry.n_cells)
    except FoamFileError as error:
        raise StatsError(str(error)) from error
    if velocity.ndim != 2 or velocity.shape[1] != 3:
        raise StatsError(f"{path}: expected a volVectorField, found {velocity.shape[1:]}")
    return velocity


def statistics_from_moments(
    case_dir: str | Path,
    geometry: ChannelGeometry,
    times: Sequence[float],
    mean_velocity: np.ndarray,
    reynolds_stress: np.ndarray,
    pressure_gradient: float | None,
    pressure_gradient_source: str,
) -> ChannelStatistics:
    """Steps 4 and 5: the walls' statistics from the time-mean moments.

    Parameters
    ----------
    case_dir : str or Path
        The averaged case.
    geometry : ChannelGeometry
    times : sequence of float
        The snapshot times averaged.
    mean_velocity : numpy.ndarray
        ``(nz, 3)`` plane-and-time mean velocity (:mod:`coupler.channel.moments`).
    reynolds_stress : numpy.ndarray
        ``(nz, 3, 3)`` ``<u_i' u_j'>``.
    pressure_gradient : float or None
        The mean driving pressure gradient G (:func:`mean_pressure_gradient`).
    pressure_gradient_source : str
        Where G came from, or why it is None.

    Returns
    -------
    ChannelStatistics
        With the bottom and top walls' profiles and the two folded into ``both_walls``.
    """
    z = geometry.z
    walls = {
        name: wall_profile(name, geometry, z, mean_velocity, reynolds_stress, pressure_gradient)
        for name in ("bottom", "top")
    }
    return ChannelStatistics(
        case_dir=Path(case_dir),
        geometry=geometry,
        times=np.array(times),
        z=z,
        mean_velocity=mean_velocity,
        reynolds_stress=reynolds_stress,
        walls=walls,
        both_walls=fold_walls(walls["bottom"], walls["top"], geometry, pressure_gradient),
        pressure_gradient=pressure_gradient,
        pressure_gradient_source=pressure_gradient_source,
    )
