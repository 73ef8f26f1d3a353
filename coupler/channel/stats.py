"""Plane- and time-averaged statistics of a channel DNS written by OpenFOAM.

The channel is periodic in x (streamwise) and y (spanwise) with walls normal to z. Everything
is non-dimensional as the case generator writes it: lengths in channel heights, velocities in
bulk velocities, kinematic stresses in ``U_b**2`` (rho = 1), ``nu = 1/Re``.

The algorithm, for every written time in the window:

1. read ``<time>/U`` (cell index ``i + nx*(j + ny*k)``, z slowest) and reshape it to
   ``(nz, ny*nx, 3)``;
2. average over each x-y plane: the plane mean ``m_s(z)`` and the plane covariance
   ``C_s(z) = <(u - m_s)(u - m_s)^T>``;

then over the snapshots (equal weights)

3. ``U(z) = mean_s m_s`` and ``R(z) = mean_s C_s + mean_s (m_s - U)(m_s - U)^T``, the
   fluctuations about the plane-and-time mean (the total second moment, accumulated about
   each snapshot's mean to avoid cancellation);
4. at each wall, ``dU/dn`` from a second-order one-sided fit ``U = a n + b n^2`` (no slip)
   through the first two cell centres: ``(9 U1 - U2)/(3 dz)`` for centres at dz/2 and
   3 dz/2; ``tau_w = nu dU/dn``, ``u_tau = sqrt(tau_w)``, ``Re_tau = u_tau h/nu``;
5. where the ``meanVelocityForce`` option recorded its pressure gradient ``G``, the momentum
   balance of the fluid between the walls gives ``2 tau_w = G (top_z - bottom_z)``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from coupler.foam.fields import FoamFileError, read_internal_field, read_scalar_entry
from coupler.foam.records import pressure_gradient_per_step, solver_logs
from coupler.foam.times import time_directories, time_slack

__all__ = [
    "KAPPA",
    "LOG_LAW_B",
    "ChannelGeometry",
    "ChannelStatistics",
    "MKMReference",
    "StatsError",
    "WallStatistics",
    "compare_with_mkm",
    "compute_statistics",
    "load_channel_geometry",
    "load_mkm_chan180",
    "mean_pressure_gradient",
    "run_stats",
    "select_window",
    "wall_gradient",
    "write_statistics_hdf5",
]

#: Law of the wall used for comparison (SPEC section 6): u+ = ln(z+)/KAPPA + LOG_LAW_B.
KAPPA = 0.41
LOG_LAW_B = 5.5

CASE_FILE = "erosim_case.json"
SOLVER_LOG = "log.pimpleFoam"
#: Name of the meanVelocityForce fvOption in the generated cases.
DEFAULT_OPTION_NAME = "momentumSource"
DEFAULT_OUTPUT = Path("postProcessing") / "erosim_stats" / "stats.h5"
#: Stress components in the order of ``ChannelStatistics.reynolds_stress`` indices.
COMPONENTS = ("u", "v", "w")


class StatsError(ValueError):
    """The case cannot be averaged: missing metadata, no snapshots, bad field files."""


# --------------------------------------------------------------------------- case metadata


@dataclass(frozen=True)
class ChannelGeometry:
    """The channel box, grid and viscosity read from ``erosim_case.json``.

    Attributes
    ----------
    nx, ny, nz : int
        Cells in x, y, z.
    lx, ly, lz : float
        Box lengths (channel heights).
    dx : float
        Uniform cubic cell size.
    nu : float
        Kinematic viscosity, 1/Re.
    reynolds_bulk : float
        Bulk Reynolds number on the full height.
    bottom_z, top_z : float
        Wall positions.
    """

    nx: int
    ny: int
    nz: int
    lx: float
    ly: float
    lz: float
    dx: float
    nu: float
    reynolds_bulk: float
    bottom_z: float
    top_z: float

    @property
    def n_cells(self) -> int:
        """Number of cells, nx*ny*nz."""
        return self.nx * self.ny * self.nz

    @property
    def half_height(self) -> float:
        """Half the wall-to-wall distance, h."""
        return 0.5 * (self.top_z - self.bottom_z)

    @property
    def z(self) -> np.ndarray:
        """Cell-centre heights ``(k + 0.5) dx``."""
        return (np.arange(self.nz) + 0.5) * self.dx


def _require(table: dict, key: str, kind: type, path: Path) -> Any:
    """Fetch ``table[key]`` as ``kind`` or raise a StatsError naming the key."""
    if key not in table:
        raise StatsError(f"{path}: missing key '{key}'")
    value = table[key]
    if kind is int and not (isinstance(value, int) and not isinstance(value, bool)):
        raise StatsError(f"{path}: key '{key}' = {value!r}, expected an integer")
    if kind is float and not (isinstance(value, (int, float)) and not isinstance(value, bool)):
        raise StatsError(f"{path}: key '{key}' = {value!r}, expected a number")
    return kind(value)


def load_channel_geometry(case_dir: str | Path) -> ChannelGeometry:
    """Read the channel geometry from ``<case_dir>/erosim_case.json``.

    Parameters
    ----------
    case_dir : str or Path
        The case directory written by ``erosim case``.

    Returns
    -------
    ChannelGeometry

    Raises
    ------
    StatsError
        If the file is missing or unreadable, or a key is missing or inconsistent
        (``nz*dx`` must equal ``lz``, likewise in x and y).
    """
    path = Path(case_dir) / CASE_FILE
    if not path.is_file():
        raise StatsError(f"{path}: not found; is {case_dir} a case written by 'erosim case'?")
    try:
        meta = json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise StatsError(f"{path}: not valid JSON ({error})") from None
    mesh = meta.get("mesh")
    if not isinstance(mesh, dict):
        raise StatsError(f"{path}: missing table 'mesh'")
    counts = {key: _require(mesh, key, int, path) for key in ("nx", "ny", "nz")}
    lengths = {key: _require(mesh, key, float, path) for key in ("lx", "ly", "lz", "dx")}
    nu = _require(meta, "nu", float, path)
    reynolds = _require(meta, "reynolds_bulk", float, path)
    walls = meta.get("walls", {"bottom_z": 0.0, "top_z": lengths["lz"]})
    bottom_z = _require(walls, "bottom_z", float, path)
    top_z = _require(walls, "top_z", float, path)
    for axis in "xyz":
        n, length = counts[f"n{axis}"], lengths[f"l{axis}"]
        # 1e-9 relative: the JSON holds the generator's floats, written with full precision.
        if n < 1 or not math.isclose(n * lengths["dx"], length, rel_tol=1e-9):
            raise StatsError(
                f"{path}: mesh.n{axis} * mesh.dx = {n} * {lengths['dx']} != mesh.l{axis} = "
                f"{length}; expected a uniform cubic grid"
            )
    if counts["nz"] < 4:
        raise StatsError(f"{path}: mesh.nz = {counts['nz']}, need at least 4 cells across")
    if not 0.0 <= bottom_z < top_z <= lengths["lz"]:
        raise StatsError(
            f"{path}: walls.bottom_z = {bottom_z}, walls.top_z = {top_z}; "
            f"expected 0 <= bottom_z < top_z <= lz = {lengths['lz']}"
        )
    if nu <= 0:
        raise StatsError(f"{path}: key 'nu' = {nu}, expected a positive number")
    return ChannelGeometry(
        nx=counts["nx"],
        ny=counts["ny"],
        nz=counts["nz"],
        lx=lengths["lx"],
        ly=lengths["ly"],
        lz=lengths["lz"],
        dx=lengths["dx"],
        nu=nu,
        reynolds_bulk=reynolds,
        bottom_z=bottom_z,
        top_z=top_z,
    )


# ---------------------------------------------------------------------- reference data


@dataclass(frozen=True)
class MKMReference:
    """Moser, Kim & Mansour (1999) channel at Re_tau = 178.12, in erosim's axes.

    All profiles are in wall units from the wall to the centreline. MKM's wall-normal v is
    erosim's w and MKM's spanwise w is erosim's v; the attributes use erosim's names.

    Attributes
    ----------
    re_tau : float
        178.12.
    z_plus : numpy.ndarray
        Wall distance in wall units.
    u_plus : numpy.ndarray
        Mean streamwise velocity U+.
    uu_plus, vv_plus, ww_plus : numpy.ndarray
        Streamwise, spanwise and wall-normal variances in wall units.
    uw_plus : numpy.ndarray
        Streamwise/wall-normal covariance (negative near the bottom wall).
    """

    re_tau: float
    z_plus: np.ndarray
    u_plus: np.ndarray
    uu_plus: np.ndarray
    vv_plus: np.ndarray
    ww_plus: np.ndarray
    uw_plus: np.ndarray

    @property
    def rms_plus(self) -> np.ndarray:
        """``(n, 3)`` rms of u, v, w in wall units."""
        return np.sqrt(np.column_stack([self.uu_plus, self.vv_plus, self.ww_plus]))


MKM_CITATION = "Moser, Kim & Mansour (1999), Phys. Fluids 11, 943; chan180, Re_tau = 178.12"


def load_mkm_chan180() -> MKMReference:
    """Load the MKM chan180 means and Reynolds stresses shipped in ``coupler/data``.

    Returns
    -------
    MKMReference
    """
    data = resources.files("coupler") / "data"
    with resources.as_file(data / "chan180.means") as path:
        means = np.loadtxt(path, comments="#")
    with resources.as_file(data / "chan180.reystress") as path:
        stress = np.loadtxt(path, comments="#")
    # Columns (coupler/data/README.md): means y/h, y+, U+, ...; reystress y/h, y+,
    # R_uu, R_vv (wall-normal), R_ww (spanwise), R_uv, R_uw, R_vw.
    if not np.allclose(means[:, 1], stress[:, 1]):
        raise StatsError("coupler/data: chan180.means and chan180.reystress grids differ")
    return MKMReference(
        re_tau=178.12,
        z_plus=means[:, 1],
        u_plus=means[:, 2],
        uu_plus=stress[:, 2],
        vv_plus=stress[:, 4],
        ww_plus=stress[:, 3],
        uw_plus=stress[:, 5],
    )


# ---------------------------------------------------------------------------- results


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
        return _wall_aware_gradient(self.z, self.mean_velocity[:, 0], self.geometry)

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


# ------------------------------------------------------------------------ the algorithm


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


def plane_moments(velocity: np.ndarray, geometry: ChannelGeometry) -> tuple[np.ndarray, np.ndarray]:
    """Average one snapshot over the x-y planes.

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
    """Plane-and-time mean U(z) and second moment R(z) from each snapshot's plane moments
    (steps 3 of the module's algorithm: equal weights, fluctuations about the overall mean)."""
    means_arr = np.array(means)
    mean_velocity = means_arr.mean(axis=0)
    drift = means_arr - mean_velocity
    between = np.einsum("ski,skj->kij", drift, drift) / len(means_arr)
    return mean_velocity, np.mean(covariances, axis=0) + between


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


def _wall_aware_gradient(z: np.ndarray, u: np.ndarray, geometry: ChannelGeometry) -> np.ndarray:
    """dU/dz at the cell centres, using U = 0 at walls that coincide with the mesh ends."""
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


def _wall_profile(
    name: str,
    geometry: ChannelGeometry,
    z: np.ndarray,
    mean_velocity: np.ndarray,
    reynolds_stress: np.ndarray,
    pressure_gradient: float | None,
) -> WallStatistics:
    """Wall shear stress and wall-unit profile from one wall up to the centreline."""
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
    return _wall_statistics(
        name, z_wall, gradient, tau_w, u_tau, distance, u, rms, shear, geometry, pressure_gradient
    )


def _wall_statistics(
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
    """Convert a dimensional wall profile into wall units."""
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


def _fold_walls(
    bottom: WallStatistics, top: WallStatistics, geometry: ChannelGeometry, gradient: float | None
) -> WallStatistics:
    """Average the two walls' profiles at the bottom wall's distances, with the mean tau_w."""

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
    return _wall_statistics(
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


def mean_with_error(series: np.ndarray, dt: float) -> dict[str, float]:
    """Mean of an evenly sampled, correlated series with its standard error.

    The integral time T_i = dt (1/2 + sum_k>=1 rho_k), the autocorrelation rho summed up to
    its first zero; the standard error sd sqrt(2 T_i / T) for a span T = N dt (exact for a
    first-order autoregressive series, whose T_i = dt (1 + phi) / (2 (1 - phi))).
    """
    x = np.asarray(series, dtype=float)
    n = x.size
    if n < 4:
        raise ValueError(f"mean_with_error: {n} samples are too few for an error estimate")
    d = x - x.mean()
    var = float(d @ d) / n
    if var == 0.0:
        return {"mean": float(x.mean()), "sd": 0.0, "integral_time": 0.0,
                "standard_error": 0.0}
    spectrum = np.fft.rfft(d, 2 * n)  # autocovariance by FFT, zero-padded (no wrap-around)
    acov = np.fft.irfft(spectrum * np.conj(spectrum))[:n] / np.arange(n, 0, -1)
    rho = acov / acov[0]
    half = rho[: max(2, n // 2)]
    first_zero = int(np.argmax(half <= 0)) or half.size
    integral = dt * (float(np.sum(rho[:first_zero])) - 0.5)
    integral = max(integral, 0.5 * dt)
    return {"mean": float(x.mean()), "sd": math.sqrt(var), "integral_time": integral,
            "standard_error": math.sqrt(var * 2 * integral / (n * dt))}


def mean_pressure_gradient(
    case_dir: str | Path,
    times: Sequence[float],
    option_name: str = DEFAULT_OPTION_NAME,
) -> tuple[float | None, str]:
    """Time-mean pressure gradient applied by the ``meanVelocityForce`` option.

    The solver log prints ``pressure gradient = G`` at every corrector; the last one per
    time step is weighted by that step's dt over the window ``(times[0], times[-1]]``. When
    the log has no steps there, the mean of ``<time>/uniform/<option>Properties`` (entry
    ``gradient``, written by the option at every write time) over the snapshots is used.

    Parameters
    ----------
    case_dir : str or Path
        The case directory.
    times : sequence of float
        The snapshot times of the averaging window.
    option_name : str
        The fvOption's name in ``constant/fvOptions``.

    Returns
    -------
    gradient : float or None
        The mean gradient, None when neither source has it.
    source : str
        A one-line description of where it came from.
    """
    case_dir = Path(case_dir)
    if solver_logs(case_dir) and len(times) > 1:
        per_step = pressure_gradient_per_step(case_dir)
        steps = np.array(sorted(per_step))
        if steps.size > 1:
            dt = np.diff(steps, prepend=steps[0] - (steps[1] - steps[0]))
            slack = time_slack(times[-1])
            inside = (steps > times[0] + slack) & (steps <= times[-1] + slack)
            if inside.any():
                values = np.array([per_step[t] for t in steps[inside]])
                mean = float(np.sum(values * dt[inside]) / np.sum(dt[inside]))
                return mean, f"{SOLVER_LOG} ({int(inside.sum())} time steps, dt-weighted)"
    values = []
    for time, directory in time_directories(case_dir):
        if time not in times:
            continue
        props = directory / "uniform" / f"{option_name}Properties"
        if props.is_file() or props.with_name(props.name + ".gz").is_file():
            try:
                values.append(read_scalar_entry(props, "gradient"))
            except FoamFileError as error:
                raise StatsError(str(error)) from error
    if values:
        return (
            float(np.mean(values)),
            f"<time>/uniform/{option_name}Properties ({len(values)} snapshots)",
        )
    return None, f"not recorded (no {SOLVER_LOG} steps or uniform/{option_name}Properties)"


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

    means, covariances = [], []
    for time in times:
        path = directories[time] / "U"
        try:
            velocity = read_internal_field(path, geometry.n_cells)
        except FoamFileError as error:
            raise StatsError(str(error)) from error
        if velocity.ndim != 2 or velocity.shape[1] != 3:
            raise StatsError(f"{path}: expected a volVectorField, found {velocity.shape[1:]}")
        mean, covariance = plane_moments(velocity, geometry)
        means.append(mean)
        covariances.append(covariance)
    mean_velocity, reynolds_stress = combine_moments(means, covariances)

    gradient, source = mean_pressure_gradient(case_dir, times, option_name)
    z = geometry.z
    walls = {
        name: _wall_profile(name, geometry, z, mean_velocity, reynolds_stress, gradient)
        for name in ("bottom", "top")
    }
    return ChannelStatistics(
        case_dir=case_dir,
        geometry=geometry,
        times=np.array(times),
        z=z,
        mean_velocity=mean_velocity,
        reynolds_stress=reynolds_stress,
        walls=walls,
        both_walls=_fold_walls(walls["bottom"], walls["top"], geometry, gradient),
        pressure_gradient=gradient,
        pressure_gradient_source=source,
    )


# --------------------------------------------------------------------------- comparison


def _peak(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Location and value of the maximum of y(x), refined by a parabola through 3 points."""
    i = int(np.argmax(y))
    if 0 < i < y.size - 1:
        a, b, c = np.polyfit(x[i - 1 : i + 2], y[i - 1 : i + 2], 2)
        if a < 0:
            x_peak = -b / (2 * a)
            return float(x_peak), float(np.polyval([a, b, c], x_peak))
    return float(x[i]), float(y[i])


def _compare_wall(wall: WallStatistics, reference: MKMReference, z_plus_max: float) -> dict:
    """Deviation of one wall's profile from the reference."""
    mask = (wall.z_plus <= z_plus_max) & (wall.z_plus <= reference.z_plus[-1])
    result: dict[str, Any] = {"n_points": int(mask.sum())}
    if mask.any():
        expected = np.interp(wall.z_plus[mask], reference.z_plus, reference.u_plus)
        deviation = np.abs(wall.u_plus[mask] - expected) / expected
        worst = int(np.argmax(deviation))
        result["u_plus_max_rel_dev"] = float(deviation[worst])
        result["z_plus_at_max_dev"] = float(wall.z_plus[mask][worst])
    else:
        result["u_plus_max_rel_dev"] = float("nan")
        result["z_plus_at_max_dev"] = float("nan")
    _, ref_peak = _peak(reference.z_plus, reference.rms_plus[:, 0])
    z_peak, peak = _peak(wall.z_plus, wall.rms_plus[:, 0])
    result["u_rms_plus_peak"] = peak
    result["z_plus_at_u_rms_peak"] = z_peak
    result["u_rms_peak_rel_dev"] = (peak - ref_peak) / ref_peak
    return result


def compare_with_mkm(
    stats: ChannelStatistics,
    z_plus_max: float = 30.0,
    reference: MKMReference | None = None,
) -> dict[str, Any]:
    """Compare the mean and u_rms profiles with Moser, Kim & Mansour in wall units.

    Parameters
    ----------
    stats : ChannelStatistics
    z_plus_max : float
        The mean-profile comparison covers cells with z+ <= z_plus_max.
    reference : MKMReference, optional
        Defaults to :func:`load_mkm_chan180`.

    Returns
    -------
    dict
        ``walls``: for ``bottom``, ``top`` and ``both`` (folded profile), the largest
        ``|u+ - U+_MKM(z+)|/U+_MKM`` for z+ <= z_plus_max (MKM interpolated linearly at the
        case's z+), where it occurs, and the u_rms+ peak (parabola through the largest cell
        value and its neighbours), its z+ and its signed relative deviation from MKM's peak;
        ``u_plus_max_rel_dev_mean`` and ``u_rms_peak_rel_dev_mean``: the bottom/top mean;
        the reference peak and citation.
    """
    reference = reference or load_mkm_chan180()
    walls = {
        wall.name: _compare_wall(wall, reference, z_plus_max)
        for wall in (stats.walls["bottom"], stats.walls["top"], stats.both_walls)
    }
    ref_z, ref_peak = _peak(reference.z_plus, reference.rms_plus[:, 0])
    return {
        "reference": MKM_CITATION,
        "z_plus_max": z_plus_max,
        "reference_u_rms_plus_peak": ref_peak,
        "reference_z_plus_at_u_rms_peak": ref_z,
        "walls": walls,
        "u_plus_max_rel_dev_mean": 0.5
        * (walls["bottom"]["u_plus_max_rel_dev"] + walls["top"]["u_plus_max_rel_dev"]),
        "u_rms_peak_rel_dev_mean": 0.5
        * (walls["bottom"]["u_rms_peak_rel_dev"] + walls["top"]["u_rms_peak_rel_dev"]),
    }


# ------------------------------------------------------------------------------ output

# (dataset name, units, meaning) for the profiles group; values from ChannelStatistics.
_PROFILE_DOCS = {
    "z": ("H", "cell-centre height (H = channel height of the mesh, lz = 1)"),
    "U_mean": ("U_b", "plane- and time-mean streamwise velocity"),
    "V_mean": ("U_b", "plane- and time-mean spanwise velocity"),
    "W_mean": ("U_b", "plane- and time-mean wall-normal velocity"),
    "uu": ("U_b^2", "<u'u'>, fluctuations about the plane-and-time mean"),
    "vv": ("U_b^2", "<v'v'>"),
    "ww": ("U_b^2", "<w'w'>"),
    "uw": ("U_b^2", "<u'w'> (streamwise/wall-normal)"),
    "uv": ("U_b^2", "<u'v'> (streamwise/spanwise)"),
    "vw": ("U_b^2", "<v'w'> (spanwise/wall-normal)"),
    "u_rms": ("U_b", "sqrt(<u'u'>)"),
    "v_rms": ("U_b", "sqrt(<v'v'>)"),
    "w_rms": ("U_b", "sqrt(<w'w'>)"),
    "viscous_shear_stress": ("U_b^2", "nu dU/dz (kinematic, rho = 1)"),
    "reynolds_shear_stress": ("U_b^2", "-<u'w'>"),
    "total_shear_stress": ("U_b^2", "nu dU/dz - <u'w'>"),
}

_WALL_DOCS = {
    "distance": ("H", "distance of the cell centres from the wall, up to the centreline"),
    "z_plus": ("wall units", "distance u_tau / nu"),
    "u_plus": ("wall units", "U / u_tau"),
    "u_rms_plus": ("wall units", "u_rms / u_tau"),
    "v_rms_plus": ("wall units", "v_rms / u_tau (spanwise)"),
    "w_rms_plus": ("wall units", "w_rms / u_tau (wall-normal)"),
    "reynolds_shear_stress_plus": ("wall units", "-<u'w_n'>/u_tau^2, w_n away from the wall"),
}


def _profiles(stats: ChannelStatistics) -> dict[str, np.ndarray]:
    """The profile arrays under the names of ``_PROFILE_DOCS``."""
    r, rms = stats.reynolds_stress, stats.rms
    return {
        "z": stats.z,
        "U_mean": stats.mean_velocity[:, 0],
        "V_mean": stats.mean_velocity[:, 1],
        "W_mean": stats.mean_velocity[:, 2],
        "uu": r[:, 0, 0],
        "vv": r[:, 1, 1],
        "ww": r[:, 2, 2],
        "uw": r[:, 0, 2],
        "uv": r[:, 0, 1],
        "vw": r[:, 1, 2],
        "u_rms": rms[:, 0],
        "v_rms": rms[:, 1],
        "w_rms": rms[:, 2],
        "viscous_shear_stress": stats.viscous_shear_stress,
        "reynolds_shear_stress": stats.reynolds_shear_stress,
        "total_shear_stress": stats.total_shear_stress,
    }


def _none_to_nan(value: float | None) -> float:
    return float("nan") if value is None else float(value)


def write_statistics_hdf5(
    stats: ChannelStatistics, path: str | Path, comparison: dict[str, Any] | None = None
) -> Path:
    """Write the statistics to an HDF5 file.

    Layout: root attributes (case, window, grid, nu, G); ``snapshot_times``; ``profiles/``
    (one dataset per quantity of ``_PROFILE_DOCS``); ``walls/<bottom|top|both>/`` with the
    wall attributes (tau_w, u_tau, re_tau, ...) and the wall-unit profiles; ``comparison/``
    with the MKM deviation numbers as attributes (and the whole dict as JSON). Every dataset
    has ``units`` and ``description`` attributes.

    Parameters
    ----------
    stats : ChannelStatistics
    path : str or Path
        Output file (parent directories are created; an existing file is replaced).
    comparison : dict, optional
        Result of :func:`compare_with_mkm`.

    Returns
    -------
    Path
        The file written.
    """
    import h5py

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    g = stats.geometry
    with h5py.File(path, "w") as h5:
        h5.attrs["description"] = (
            "erosim channel statistics: x-y plane averages per snapshot, then equal-weight "
            "time average; non-dimensional (H channel height, U_b bulk velocity, rho = 1)"
        )
        h5.attrs["case_dir"] = str(stats.case_dir.resolve())
        h5.attrs["t_first"] = float(stats.times[0])
        h5.attrs["t_last"] = float(stats.times[-1])
        h5.attrs["n_snapshots"] = stats.n_snapshots
        for key in ("nx", "ny", "nz", "lx", "ly", "lz", "dx", "nu", "reynolds_bulk"):
            h5.attrs[key] = getattr(g, key)
        h5.attrs["bottom_z"] = g.bottom_z
        h5.attrs["top_z"] = g.top_z
        h5.attrs["half_height"] = g.half_height
        h5.attrs["pressure_gradient"] = _none_to_nan(stats.pressure_gradient)
        h5.attrs["pressure_gradient_source"] = stats.pressure_gradient_source
        times = h5.create_dataset("snapshot_times", data=stats.times)
        times.attrs.update(units="H/U_b", description="times of the averaged snapshots")

        profiles = h5.create_group("profiles")
        for name, values in _profiles(stats).items():
            dataset = profiles.create_dataset(name, data=values)
            units, meaning = _PROFILE_DOCS[name]
            dataset.attrs.update(units=units, description=meaning)

        walls = h5.create_group("walls")
        for wall in (stats.walls["bottom"], stats.walls["top"], stats.both_walls):
            group = walls.create_group(wall.name)
            group.attrs["description"] = (
                "profile from the wall to the centreline"
                if wall.name != "both"
                else "bottom and top profiles averaged at equal wall distance, mean tau_w"
            )
            group.attrs["z_wall"] = wall.z_wall
            group.attrs["velocity_gradient"] = wall.velocity_gradient
            group.attrs["tau_w"] = wall.tau_w
            group.attrs["u_tau"] = wall.u_tau
            group.attrs["re_tau"] = wall.re_tau
            group.attrs["tau_w_first_cell"] = wall.tau_w_first_cell
            group.attrs["tau_w_pressure_gradient"] = _none_to_nan(wall.tau_w_pressure_gradient)
            group.attrs["u_tau_pressure_gradient"] = _none_to_nan(wall.u_tau_pressure_gradient)
            group.attrs["re_tau_pressure_gradient"] = _none_to_nan(wall.re_tau_pressure_gradient)
            group.attrs["units"] = "tau_w: U_b^2, u_tau: U_b, velocity_gradient: U_b/H"
            arrays = {
                "distance": wall.distance,
                "z_plus": wall.z_plus,
                "u_plus": wall.u_plus,
                "u_rms_plus": wall.rms_plus[:, 0],
                "v_rms_plus": wall.rms_plus[:, 1],
                "w_rms_plus": wall.rms_plus[:, 2],
                "reynolds_shear_stress_plus": wall.reynolds_shear_stress_plus,
            }
            for name, values in arrays.items():
                dataset = group.create_dataset(name, data=values)
                units, meaning = _WALL_DOCS[name]
                dataset.attrs.update(units=units, description=meaning)

        if comparison is not None:
            group = h5.create_group("comparison")
            group.attrs["json"] = json.dumps(comparison)
            for key, value in comparison.items():
                if not isinstance(value, dict):
                    group.attrs[key] = value
            for name, numbers in comparison["walls"].items():
                sub = group.create_group(name)
                sub.attrs.update(numbers)
    return path


def summary_dict(
    stats: ChannelStatistics, comparison: dict[str, Any] | None, outputs: Sequence[Path] = ()
) -> dict[str, Any]:
    """A JSON-ready summary: window, per-wall u_tau and Re_tau, grid in wall units, MKM."""
    g = stats.geometry
    walls = {}
    for wall in (stats.walls["bottom"], stats.walls["top"], stats.both_walls):
        walls[wall.name] = {
            "tau_w": wall.tau_w,
            "u_tau": wall.u_tau,
            "re_tau": wall.re_tau,
            "tau_w_first_cell": wall.tau_w_first_cell,
            "tau_w_pressure_gradient": wall.tau_w_pressure_gradient,
            "u_tau_pressure_gradient": wall.u_tau_pressure_gradient,
            "re_tau_pressure_gradient": wall.re_tau_pressure_gradient,
            "z_plus_first_cell": float(wall.z_plus[0]),
        }
    scale = stats.both_walls.u_tau / g.nu  # one wall unit = nu/u_tau
    return {
        "case_dir": str(stats.case_dir),
        "t_start": float(stats.times[0]),
        "t_end": float(stats.times[-1]),
        "n_snapshots": stats.n_snapshots,
        "nu": g.nu,
        "reynolds_bulk": g.reynolds_bulk,
        "pressure_gradient": stats.pressure_gradient,
        "pressure_gradient_source": stats.pressure_gradient_source,
        "walls": walls,
        "grid_wall_units": {
            "dx_plus": g.dx * scale,
            "lx_plus": g.lx * scale,
            "ly_plus": g.ly * scale,
            "lz_plus": g.lz * scale,
        },
        "mkm_comparison": comparison,
        "outputs": [str(p) for p in outputs],
    }


def format_summary(summary: dict[str, Any]) -> str:
    """A short table of the summary for the terminal."""

    def number(value: float | None, fmt: str) -> str:
        return "-" if value is None or not math.isfinite(value) else format(value, fmt)

    lines = [
        f"erosim stats: {summary['case_dir']}",
        (
            f"  window  t = {summary['t_start']:g} .. {summary['t_end']:g} "
            f"({summary['n_snapshots']} snapshots), nu = {summary['nu']:.6g}"
        ),
        (
            f"  pressure gradient G = {number(summary['pressure_gradient'], '.6g')} "
            f"from {summary['pressure_gradient_source']}"
        ),
        (
            f"  {'wall':<7}{'tau_w':>11}{'tau_w 1st':>11}{'tau_w(G)':>11}{'u_tau':>8}"
            f"{'Re_tau':>8}{'Re_tau(G)':>10}{'z+ cell1':>9}{'max dU+/U+':>11}"
            f"{'u_rms+ pk':>10}{'pk dev':>8}"
        ),
    ]
    comparison = summary.get("mkm_comparison") or {"walls": {}}
    for name, wall in summary["walls"].items():
        cmp = comparison["walls"].get(name, {})
        lines.append(
            f"  {name:<7}{number(wall['tau_w'], '11.4e')}"
            f"{number(wall['tau_w_first_cell'], '11.4e')}"
            f"{number(wall['tau_w_pressure_gradient'], '11.4e')}{number(wall['u_tau'], '8.4f')}"
            f"{number(wall['re_tau'], '8.1f')}{number(wall['re_tau_pressure_gradient'], '10.1f')}"
            f"{number(wall['z_plus_first_cell'], '9.2f')}"
            f"{number(cmp.get('u_plus_max_rel_dev'), '11.1%')}"
            f"{number(cmp.get('u_rms_plus_peak'), '10.3f')}"
            f"{number(cmp.get('u_rms_peak_rel_dev'), '+8.1%')}"
        )
    if summary.get("mkm_comparison"):
        lines.append(
            f"  tau_w: 2nd-order wall fit; 1st: nu U1/d1 as OpenFOAM applies it; (G): G h.\n"
            f"  MKM Re_tau = 178.12: u+ deviation for z+ <= {comparison['z_plus_max']:g}; "
            f"reference u_rms+ peak {comparison['reference_u_rms_plus_peak']:.3f} at z+ = "
            f"{comparison['reference_z_plus_at_u_rms_peak']:.1f}"
        )
    grid = summary["grid_wall_units"]
    lines.append(
        f"  grid in wall units: dx+ = {grid['dx_plus']:.2f}, box {grid['lx_plus']:.0f} x "
        f"{grid['ly_plus']:.0f} x {grid['lz_plus']:.0f}"
    )
    for output in summary["outputs"]:
        lines.append(f"  wrote {output}")
    return "\n".join(lines)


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
        :func:`summary_dict`: JSON-serialisable (NaN where a value is undefined).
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
