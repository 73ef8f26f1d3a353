"""First and second moments of the velocity, averaged over the x-y planes and then in time.

For every snapshot ``s`` (steps 1-2 of the statistics, :mod:`coupler.channel.statistics`):

1. the cell velocities (cell index ``i + nx*(j + ny*k)``, z slowest) reshaped to
   ``(nz, ny*nx, 3)``;
2. averaged over each x-y plane: the plane mean ``m_s(z)`` and the plane covariance
   ``C_s(z) = <(u - m_s)(u - m_s)^T>``;

then over the snapshots, with equal weights (step 3):

3. ``U(z) = mean_s m_s`` and ``R(z) = mean_s C_s + mean_s (m_s - U)(m_s - U)^T``, the
   fluctuations about the plane-and-time mean (the total second moment, accumulated about
   each snapshot's mean to avoid cancellation).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from coupler.channel.geometry import ChannelGeometry

__all__ = ["combine_moments", "plane_moments", "time_mean_moments"]


def plane_moments(velocity: np.ndarray, geometry: ChannelGeometry) -> tuple[np.ndarray, np.ndarray]:
    """Average one snapshot over the x-y planes (steps 1 and 2).

    Parameters
    ----------
    velocity : numpy.ndarray
        ``(nx*ny*nz, 3)`` cell velocities, cell index ``i + nx*(j + ny*k)``.
    geometry : ChannelGeometry

    Returns
    -------
    mean : numpy.ndarray
        ``(nz, 3)`` plane means.
    covariance : numpy.ndarray
        ``(nz, 3, 3)`` plane covariances about the plane means.
    """
    planes = velocity.reshape(geometry.nz, geometry.nx * geometry.ny, 3)
    mean = planes.mean(axis=1)
    fluctuation = planes - mean[:, None, :]
    covariance = np.einsum("kpi,kpj->kij", fluctuation, fluctuation) / planes.shape[1]
    return mean, covariance


def combine_moments(means: Sequence[np.ndarray], covariances: Sequence[np.ndarray]
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Plane-and-time mean U(z) and second moment R(z) from each snapshot's plane moments.

    Step 3: equal weights, fluctuations about the overall mean.

    Parameters
    ----------
    means : sequence of numpy.ndarray
        Each snapshot's ``(nz, 3)`` plane means.
    covariances : sequence of numpy.ndarray
        Each snapshot's ``(nz, 3, 3)`` plane covariances.

    Returns
    -------
    mean_velocity : numpy.ndarray
        ``(nz, 3)`` U(z).
    reynolds_stress : numpy.ndarray
        ``(nz, 3, 3)`` R(z) = ``<u_i' u_j'>``.
    """
    means_arr = np.array(means)
    mean_velocity = means_arr.mean(axis=0)
    drift = means_arr - mean_velocity
    between = np.einsum("ski,skj->kij", drift, drift) / len(means_arr)
    return mean_velocity, np.mean(covariances, axis=0) + between


def time_mean_moments(velocities: Iterable[np.ndarray], geometry: ChannelGeometry
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Steps 1-3 over a sequence of snapshots: :func:`plane_moments` of each, then
    :func:`combine_moments`.

    Parameters
    ----------
    velocities : iterable of numpy.ndarray
        Each snapshot's ``(nx*ny*nz, 3)`` cell velocities (read one at a time when given a
        generator).
    geometry : ChannelGeometry

    Returns
    -------
    mean_velocity, reynolds_stress : numpy.ndarray
        As :func:`combine_moments`.
    """
    means, covariances = [], []
    for velocity in velocities:
        mean, covariance = plane_moments(velocity, geometry)
        means.append(mean)
        covariances.append(covariance)
    return combine_moments(means, covariances)
