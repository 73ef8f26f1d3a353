"""The channel statistics written out: an HDF5 file and a summary (JSON-ready and as text).

The HDF5 layout (:func:`write_statistics_hdf5`): root attributes (case, window, grid, nu, G);
``snapshot_times``; ``profiles/`` with one dataset per profile across the channel;
``walls/<bottom|top|both>/`` with the wall's numbers as attributes and its wall-unit
profiles; ``comparison/`` with the deviations from MKM. Every dataset carries ``units`` and
``description`` attributes.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from coupler.channel.statistics import ChannelStatistics

__all__ = ["format_summary", "summary_dict", "write_statistics_hdf5"]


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
        Result of :func:`coupler.channel.comparison.compare_with_mkm`.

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
    """A JSON-ready summary: window, per-wall u_tau and Re_tau, grid in wall units, MKM.

    Parameters
    ----------
    stats : ChannelStatistics
    comparison : dict or None
        Result of :func:`coupler.channel.comparison.compare_with_mkm`.
    outputs : sequence of Path
        The files written (listed under ``outputs``).

    Returns
    -------
    dict
        ``case_dir``, the window (``t_start``, ``t_end``, ``n_snapshots``), ``nu``,
        ``reynolds_bulk``, G and its source, ``walls`` (per wall: tau_w, u_tau, Re_tau, the
        first-cell and pressure-gradient estimates, z+ of the first cell),
        ``grid_wall_units`` (in the folded wall's units), ``mkm_comparison`` and ``outputs``.
    """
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
    """A short table of the summary for the terminal.

    Parameters
    ----------
    summary : dict
        Result of :func:`summary_dict`.

    Returns
    -------
    str
        One line per wall and a few lines on the window, G, the grid and the files written
        (``-`` where a value is undefined).
    """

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
            f"{'(G)':>7}{'u_rms+ pk':>10}{'pk dev':>8}"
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
            f"{number(cmp.get('u_plus_max_rel_dev_balance'), '7.1%')}"
            f"{number(cmp.get('u_rms_plus_peak'), '10.3f')}"
            f"{number(cmp.get('u_rms_peak_rel_dev'), '+8.1%')}"
        )
    if summary.get("mkm_comparison"):
        lines.append(
            f"  tau_w: 2nd-order wall fit; 1st: nu U1/d1 as OpenFOAM applies it; (G): G h.\n"
            f"  MKM Re_tau = 178.12: u+ deviation for z+ <= {comparison['z_plus_max']:g} with "
            f"the wall fit's u_tau and, (G), the momentum balance's; "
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
