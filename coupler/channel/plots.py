"""PNG figures of channel statistics against the law of the wall and Moser, Kim & Mansour.

Figures are drawn on :class:`matplotlib.figure.Figure` objects directly (Agg canvas), so the
module neither needs a display nor changes pyplot's global backend.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from coupler.channel.reference import KAPPA, LOG_LAW_B, MKMReference
from coupler.channel.statistics import ChannelStatistics

__all__ = ["plot_mean_velocity", "plot_rms", "plot_shear_stress", "plot_statistics"]

_WALL_STYLE = {"bottom": ("tab:blue", "o"), "top": ("tab:orange", "s")}


def _save(figure: Figure, path: Path) -> Path:
    figure.tight_layout()
    figure.savefig(path, dpi=150)
    return path


def plot_mean_velocity(stats: ChannelStatistics, reference: MKMReference, path: Path) -> Path:
    """u+ against z+ (log axis) for both walls, the law of the wall and MKM.

    Parameters
    ----------
    stats : ChannelStatistics
    reference : MKMReference
    path : Path
        PNG file to write.

    Returns
    -------
    Path
    """
    figure = Figure(figsize=(6.4, 4.8))
    ax = figure.subplots()
    for name, wall in stats.walls.items():
        colour, marker = _WALL_STYLE[name]
        ax.semilogx(
            wall.z_plus,
            wall.u_plus,
            marker=marker,
            ms=4,
            ls="-",
            lw=1,
            color=colour,
            label=f"{name} wall, Re_tau = {wall.re_tau:.1f}",
        )
    ax.semilogx(
        reference.z_plus[1:],
        reference.u_plus[1:],
        "k-",
        lw=1.5,
        label=f"MKM 1999, Re_tau = {reference.re_tau:g}",
    )
    viscous = np.geomspace(0.1, 12.0, 50)
    ax.semilogx(viscous, viscous, "k:", label="u+ = z+")
    log_region = np.geomspace(5.0, 300.0, 50)
    ax.semilogx(
        log_region,
        np.log(log_region) / KAPPA + LOG_LAW_B,
        "k--",
        label=f"u+ = ln(z+)/{KAPPA} + {LOG_LAW_B}",
    )
    z_max = max(wall.z_plus.max() for wall in stats.walls.values())
    ax.set_xlim(0.1, max(200.0, 1.2 * z_max))
    ax.set_ylim(0.0, 25.0)
    ax.set_xlabel("z+ = z u_tau / nu (wall units)")
    ax.set_ylabel("u+ = U / u_tau (wall units)")
    ax.set_title(_title(stats))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="upper left", fontsize="small")
    return _save(figure, path)


def plot_rms(stats: ChannelStatistics, reference: MKMReference, path: Path) -> Path:
    """rms of u, v, w in wall units against z+ for both walls and MKM.

    Parameters
    ----------
    stats : ChannelStatistics
    reference : MKMReference
    path : Path
        PNG file to write.

    Returns
    -------
    Path
    """
    figure = Figure(figsize=(6.4, 4.8))
    ax = figure.subplots()
    labels = ("u_rms+ (streamwise)", "v_rms+ (spanwise)", "w_rms+ (wall-normal)")
    colours = ("tab:red", "tab:green", "tab:blue")
    ref_rms = reference.rms_plus
    for c, (label, colour) in enumerate(zip(labels, colours)):
        for name, wall in stats.walls.items():
            ax.plot(
                wall.z_plus,
                wall.rms_plus[:, c],
                ls="-" if name == "bottom" else "--",
                marker=_WALL_STYLE[name][1],
                ms=3,
                lw=1,
                color=colour,
                label=f"{label}, {name} wall",
            )
        ax.plot(
            reference.z_plus,
            ref_rms[:, c],
            color="k",
            lw=1.2,
            ls=("-", "-.", ":")[c],
            label=f"MKM {label.split()[0]}",
        )
    ax.set_xlim(0.0, max(wall.z_plus.max() for wall in stats.walls.values()) * 1.02)
    ax.set_xlabel("z+ = z u_tau / nu (wall units)")
    ax.set_ylabel("rms velocity / u_tau (wall units)")
    ax.set_title(_title(stats))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="x-small", ncol=2)
    return _save(figure, path)


def plot_shear_stress(stats: ChannelStatistics, path: Path) -> Path:
    """Viscous, Reynolds and total shear stress across the channel.

    With a recorded pressure gradient G the linear total stress ``G (z_mid - z)`` that the
    momentum balance of a statistically steady channel requires is drawn for comparison.

    Parameters
    ----------
    stats : ChannelStatistics
    path : Path
        PNG file to write.

    Returns
    -------
    Path
    """
    g = stats.geometry
    figure = Figure(figsize=(6.4, 4.8))
    ax = figure.subplots()
    ax.plot(stats.z, stats.viscous_shear_stress, "-", color="tab:blue", label="viscous nu dU/dz")
    ax.plot(stats.z, stats.reynolds_shear_stress, "-", color="tab:red", label="Reynolds -<u'w'>")
    ax.plot(stats.z, stats.total_shear_stress, "k-", lw=2, label="total")
    if stats.pressure_gradient is not None:
        z_mid = 0.5 * (g.bottom_z + g.top_z)
        line = np.array([g.bottom_z, g.top_z])
        ax.plot(
            line,
            stats.pressure_gradient * (z_mid - line),
            "k--",
            lw=1,
            label="G (z_mid - z), momentum balance",
        )
    bottom, top = stats.walls["bottom"], stats.walls["top"]
    ax.plot(
        [bottom.z_wall, top.z_wall],
        [bottom.tau_w, -top.tau_w],
        "ko",
        label="wall stress tau_w (fit at each wall)",
    )
    ax.axhline(0.0, color="0.5", lw=0.5)
    ax.set_xlim(g.bottom_z, g.top_z)
    ax.set_xlabel("z / H (H = channel height)")
    ax.set_ylabel("shear stress / (rho U_b^2)")
    ax.set_title(_title(stats))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    return _save(figure, path)


def plot_statistics(
    stats: ChannelStatistics, directory: str | Path, reference: MKMReference
) -> list[Path]:
    """Write ``u_plus.png``, ``rms_plus.png`` and ``shear_stress.png`` into ``directory``.

    Parameters
    ----------
    stats : ChannelStatistics
    directory : str or Path
        Output folder (created if needed).
    reference : MKMReference

    Returns
    -------
    list of Path
        The files written.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    return [
        plot_mean_velocity(stats, reference, directory / "u_plus.png"),
        plot_rms(stats, reference, directory / "rms_plus.png"),
        plot_shear_stress(stats, directory / "shear_stress.png"),
    ]


def _title(stats: ChannelStatistics) -> str:
    g = stats.geometry
    return (
        f"Re_b = {g.reynolds_bulk:g}, {g.nx}x{g.ny}x{g.nz} cells, t = {stats.times[0]:g}.."
        f"{stats.times[-1]:g} ({stats.n_snapshots} snapshots)"
    )
