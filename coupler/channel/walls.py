"""Wall shear stress and the wall-unit profiles seen from each wall of the channel.

From the plane-and-time mean U(z) and the second moment R(z) (:mod:`coupler.channel.moments`),
at each wall (step 4 of the statistics, :mod:`coupler.channel.statistics`):

4. ``dU/dn`` from a second-order one-sided fit ``U = a n + b n^2`` (no slip) through the first
   two cell centres, n the distance into the fluid: ``(9 U1 - U2)/(3 dz)`` for centres at
   dz/2 and 3 dz/2; ``tau_w = nu dU/dn``, ``u_tau = sqrt(tau_w)``, ``Re_tau = u_tau h/nu``;
   the profile from the wall up to the centreline in wall units, z+ = n u_tau/nu,
   u+ = U/u_tau, the rms over u_tau and ``-<u'w_n'>/u_tau^2`` with w_n the velocity away from
   the wall.

Alongside, each wall records the first-order stress ``nu U1/d1`` that OpenFOAM's wall
discretisation applies and, where the driving pressure gradient G is known
(:mod:`coupler.channel.forcing`), the stress ``G h`` that the momentum balance of the fluid
between the walls requires, ``2 tau_w = G (top_z - bottom_z)``. The two walls' profiles
averaged at equal wall distance, with the mean tau_w, give the ``"both"`` wall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from coupler.channel.errors import StatsError
from coupler.channel.geometry import ChannelGeometry

__all__ = [
    "WallStatistics",
    "fold_walls",
    "mean_velocity_gradient",
    "wall_gradient",
    "wall_profile",
    "wall_statistics",
    "with_wall_stress",
]


@dataclass
class WallStatistics:
    """Wall shear stress and wall-unit profiles seen from one wall.

    Attributes
    ----------
    name : str
        ``"bottom"``, ``"top"``, or ``"both"`` (the average of the two at equal distance).
    z_wall : float
        Wall position (NaN for ``"both"``).
    velocity_gradient : float
        dU/dn at the wall, n the distance into the fluid.
    tau_w : float
        Wall shear stress nu dU/dn (units U_b^2).
    u_tau : float
        Friction velocity sqrt(tau_w).
    re_tau : float
        u_tau h / nu.
    tau_w_first_cell : float
        ``nu U1/d1``, the first-order wall stress that OpenFOAM's wall discretisation applies
        (and ``wallShearStress`` reports); it closes the solver's momentum balance, while the
        second-order ``tau_w`` is the better estimate of the continuous wall gradient.
    tau_w_pressure_gradient : float or None
        G h from the mean driving pressure gradient G (None when not recorded).
    u_tau_pressure_gradient, re_tau_pressure_gradient : float or None
        The same in friction velocity and Re_tau.
    distance : numpy.ndarray
        Distance of the cell centres from the wall up to the centreline.
    z_plus, u_plus : numpy.ndarray
        distance u_tau/nu and U/u_tau at those cells.
    rms_plus : numpy.ndarray
        ``(n, 3)`` rms of u, v, w over u_tau.
    reynolds_shear_stress_plus : numpy.ndarray
        ``-<u'w_n'>/u_tau^2`` with w_n the velocity away from this wall.
    """

    name: str
    z_wall: float
    velocity_gradient: float
    tau_w: float
    u_tau: float
    re_tau: float
    tau_w_first_cell: float
    tau_w_pressure_gradient: float | None
    u_tau_pressure_gradient: float | None
    re_tau_pressure_gradient: float | None
    distance: np.ndarray
    z_plus: np.ndarray
    u_plus: np.ndarray
    rms_plus: np.ndarray
    reynolds_shear_stress_plus: np.ndarray


def wall_gradient(d1: float, d2: float, u1: float, u2: float) -> float:
    """dU/dn at a no-slip wall from a fit ``U = a n + b n^2`` through two points.

    Parameters
    ----------
    d1, d2 : float
        Distances of the two points from the wall (0 < d1 < d2).
    u1, u2 : float
        Velocities there.

    Returns
    -------
    float
        ``a = (u1 d2^2 - u2 d1^2) / (d1 d2 (d2 - d1))``; for d1 = dz/2, d2 = 3 dz/2 this is
        ``(9 u1 - u2)/(3 dz)``. Exact for a parabola through the wall.
    """
    return (u1 * d2 * d2 - u2 * d1 * d1) / (d1 * d2 * (d2 - d1))


def mean_velocity_gradient(z: np.ndarray, u: np.ndarray, geometry: ChannelGeometry) -> np.ndarray:
    """dU/dz at the cell centres, second order, with U = 0 at walls on the mesh ends.

    Parameters
    ----------
    z : numpy.ndarray
        Cell-centre heights.
    u : numpy.ndarray
        The mean velocity component there.
    geometry : ChannelGeometry
        Where the walls are: a wall that coincides with a mesh end adds its no-slip point
        ``(z_wall, 0)`` to the stencil; a wall inside the mesh (the plate's face) does not.

    Returns
    -------
    numpy.ndarray
        dU/dz at each ``z`` (:func:`numpy.gradient`, second-order edges).
    """
    # 1e-9 relative: walls given at the mesh ends are the generator's exact floats.
    eps = 1e-9 * geometry.lz
    points, values = [z], [u]
    if abs(geometry.bottom_z) < eps:
        points.insert(0, np.array([0.0]))
        values.insert(0, np.array([0.0]))
    if abs(geometry.top_z - geometry.lz) < eps:
        points.append(np.array([geometry.lz]))
        values.append(np.array([0.0]))
    z_all, u_all = np.concatenate(points), np.concatenate(values)
    gradient = np.gradient(u_all, z_all, edge_order=2)
    start = 1 if abs(geometry.bottom_z) < eps else 0
    return gradient[start : start + z.size]


def wall_profile(
    name: str,
    geometry: ChannelGeometry,
    z: np.ndarray,
    mean_velocity: np.ndarray,
    reynolds_stress: np.ndarray,
    pressure_gradient: float | None,
) -> WallStatistics:
    """Wall shear stress and wall-unit profile from one wall up to the centreline (step 4).

    Parameters
    ----------
    name : str
        ``"bottom"`` (the wall at ``geometry.bottom_z``) or ``"top"`` (``geometry.top_z``).
    geometry : ChannelGeometry
    z : numpy.ndarray
        Cell-centre heights.
    mean_velocity : numpy.ndarray
        ``(nz, 3)`` plane-and-time mean velocity.
    reynolds_stress : numpy.ndarray
        ``(nz, 3, 3)`` ``<u_i' u_j'>``.
    pressure_gradient : float or None
        The mean driving pressure gradient G, None when not recorded.

    Returns
    -------
    WallStatistics
        From the cells between the wall and the centreline (a centre on the centreline
        belongs to both walls), ordered by distance from the wall.

    Raises
    ------
    StatsError
        With fewer than two cell centres between the wall and the centreline.
    """
    h, nu = geometry.half_height, geometry.nu
    if name == "bottom":
        z_wall, sign = geometry.bottom_z, 1.0
    else:
        z_wall, sign = geometry.top_z, -1.0
    distance_all = sign * (z - z_wall)
    # 1e-9 relative: a cell centre exactly on the centreline (odd nz) belongs to both walls.
    inside = (distance_all > 0.0) & (distance_all <= h * (1.0 + 1e-9))
    order = np.argsort(distance_all[inside])
    cells = np.flatnonzero(inside)[order]
    if cells.size < 2:
        raise StatsError(f"fewer than two cell centres between the {name} wall and the centreline")
    distance = distance_all[cells]
    u = mean_velocity[cells, 0]
    gradient = wall_gradient(distance[0], distance[1], u[0], u[1])
    tau_w = nu * gradient
    u_tau = math.sqrt(tau_w) if tau_w > 0 else float("nan")
    rms = np.sqrt(np.maximum(np.diagonal(reynolds_stress[cells], axis1=1, axis2=2), 0.0))
    # w_n = sign * w is the velocity away from the wall: -<u' w_n'> = -sign <u'w'>.
    shear = -sign * reynolds_stress[cells, 0, 2]
    return wall_statistics(
        name, z_wall, gradient, tau_w, u_tau, distance, u, rms, shear, geometry, pressure_gradient
    )


def wall_statistics(
    name: str,
    z_wall: float,
    gradient: float,
    tau_w: float,
    u_tau: float,
    distance: np.ndarray,
    u: np.ndarray,
    rms: np.ndarray,
    shear: np.ndarray,
    geometry: ChannelGeometry,
    pressure_gradient: float | None,
) -> WallStatistics:
    """Convert a dimensional wall profile into wall units.

    Parameters
    ----------
    name : str
        The wall's name (``"bottom"``, ``"top"``, ``"both"``).
    z_wall : float
        Its position (NaN for ``"both"``).
    gradient : float
        dU/dn at the wall.
    tau_w : float
        The wall shear stress that sets the wall units.
    u_tau : float
        ``sqrt(tau_w)`` (NaN where tau_w <= 0).
    distance : numpy.ndarray
        Distances of the profile's cell centres from the wall.
    u : numpy.ndarray
        Mean streamwise velocity there.
    rms : numpy.ndarray
        ``(n, 3)`` rms of u, v, w there.
    shear : numpy.ndarray
        ``-<u'w_n'>`` there, w_n the velocity away from the wall.
    geometry : ChannelGeometry
    pressure_gradient : float or None
        The mean driving pressure gradient G: the wall stress ``G h`` of the momentum
        balance, None when not recorded.

    Returns
    -------
    WallStatistics
    """
    h, nu = geometry.half_height, geometry.nu
    tau_g = u_tau_g = re_tau_g = None
    if pressure_gradient is not None:
        tau_g = pressure_gradient * h  # 2 tau_w = G (top_z - bottom_z)
        u_tau_g = math.sqrt(tau_g) if tau_g > 0 else float("nan")
        re_tau_g = u_tau_g * h / nu
    return WallStatistics(
        name=name,
        z_wall=z_wall,
        velocity_gradient=gradient,
        tau_w=tau_w,
        u_tau=u_tau,
        re_tau=u_tau * h / nu,
        tau_w_first_cell=nu * float(u[0]) / float(distance[0]),
        tau_w_pressure_gradient=tau_g,
        u_tau_pressure_gradient=u_tau_g,
        re_tau_pressure_gradient=re_tau_g,
        distance=distance,
        z_plus=distance * u_tau / nu,
        u_plus=u / u_tau,
        rms_plus=rms / u_tau,
        reynolds_shear_stress_plus=shear / u_tau**2,
    )


def fold_walls(
    bottom: WallStatistics, top: WallStatistics, geometry: ChannelGeometry, gradient: float | None
) -> WallStatistics:
    """Average the two walls' profiles at the bottom wall's distances, with the mean tau_w.

    Parameters
    ----------
    bottom, top : WallStatistics
        The two walls' profiles (:func:`wall_profile`).
    geometry : ChannelGeometry
    gradient : float or None
        The mean driving pressure gradient G, None when not recorded.

    Returns
    -------
    WallStatistics
        Named ``"both"``: the dimensional profiles averaged (the top wall's interpolated
        linearly at the bottom wall's distances), in the wall units of the mean tau_w.
    """

    def at_bottom(values: np.ndarray) -> np.ndarray:
        return np.interp(bottom.distance, top.distance, values)

    tau_w = 0.5 * (bottom.tau_w + top.tau_w)
    u_tau = math.sqrt(tau_w) if tau_w > 0 else float("nan")
    u = 0.5 * (bottom.u_plus * bottom.u_tau + at_bottom(top.u_plus * top.u_tau))
    rms = 0.5 * (
        bottom.rms_plus * bottom.u_tau
        + np.column_stack([at_bottom(top.rms_plus[:, c] * top.u_tau) for c in range(3)])
    )
    shear = 0.5 * (
        bottom.reynolds_shear_stress_plus * bottom.u_tau**2
        + at_bottom(top.reynolds_shear_stress_plus * top.u_tau**2)
    )
    gradient_mean = 0.5 * (bottom.velocity_gradient + top.velocity_gradient)
    return wall_statistics(
        "both",
        float("nan"),
        gradient_mean,
        tau_w,
        u_tau,
        bottom.distance,
        u,
        rms,
        shear,
        geometry,
        gradient,
    )


def with_wall_stress(
    wall: WallStatistics,
    tau_w: float,
    geometry: ChannelGeometry,
    pressure_gradient: float | None,
) -> WallStatistics:
    """The same wall profile in the wall units of another wall shear stress.

    For a wall whose stress is more than the viscous ``nu dU/dn`` of the fit, such as an
    immersed-boundary wall that also carries the Reynolds stress ``-<u'w'>`` at its face.

    Parameters
    ----------
    wall : WallStatistics
        The profile (its dimensional values and ``velocity_gradient`` are kept).
    tau_w : float
        The wall shear stress that sets the new wall units.
    geometry : ChannelGeometry
    pressure_gradient : float or None
        The mean driving pressure gradient G, None when not recorded.

    Returns
    -------
    WallStatistics
        ``tau_w``, ``u_tau = sqrt(tau_w)`` (NaN where tau_w <= 0), Re_tau and the profiles in
        those units.
    """
    u_tau = math.sqrt(tau_w) if tau_w > 0 else float("nan")
    return wall_statistics(
        wall.name, wall.z_wall, wall.velocity_gradient, tau_w, u_tau, wall.distance,
        wall.u_plus * wall.u_tau, wall.rms_plus * wall.u_tau,
        wall.reynolds_shear_stress_plus * wall.u_tau**2, geometry, pressure_gradient)
