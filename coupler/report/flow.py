"""The flow over the elastic wall: mean profiles, u+(z+) at both walls, stresses, rms (5.1-5.6).

The statistics are those of :mod:`coupler.channel` (x-y plane moments per snapshot, then an
equal-weight time average, second-order no-slip wall fits), on the walls that the case records
in ``erosim_case.json``: the rigid top wall and, as in ``benchmarks/bench_ibm.py``'s turbulent
IBM comparison, the plate's top face ``walls.bottom_z`` for the elastic (IBM) wall. The wall
stress is the thesis's tau_w = tau_mu + tau_R (5.3-5.5): tau_mu = nu dU/dn from the wall fit,
tau_R = -<u'w_n'> at the wall, zero at the rigid no-slip wall and, at the IBM wall, interpolated
linearly to the wall between the cells on either side of it (the fluid fills the plate's cells
too; the markers only force it). A second, fit-free estimate at the elastic wall is the
window-mean force of the fluid on the plate over the plate's area.

Coupled runs write fields only at checkpoints, serial runs in ``<time>/``, parallel runs in
``processor*/<time>/``: both are read (the decomposed fields are reassembled with
``cellProcAddressing``), whatever there is, and the number of snapshots is reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from coupler import thesis
from coupler.channel import (
    KAPPA,
    LOG_LAW_B,
    ChannelGeometry,
    ChannelStatistics,
    MKMReference,
    StatsError,
    load_channel_geometry,
    load_mkm_chan180,
    mean_pressure_gradient,
    statistics_from_moments,
    time_mean_moments,
    with_wall_stress,
)
from coupler.foam.errors import FoamError
from coupler.foam.fields import FoamFileError, read_internal_field
from coupler.foam.times import time_directories
from coupler.immersed_wall.budget import plate_stress_ratio

from .data import RunData
from .figures import save as _save

__all__ = ["FlowResult", "Snapshot", "analyse_flow", "find_snapshots", "plot_flow",
           "read_snapshot", "wall_stress_ratio", "wall_units"]


@dataclass
class Snapshot:
    """One written flow time: where its fields are."""

    time: float
    directories: list[Path]  # one (serial) or one per processor
    addressing: list[Path]  # cellProcAddressing per processor (empty: serial)


def find_snapshots(case_dir: Path) -> list[Snapshot]:
    """Written times after 0 holding ``U``, reconstructed or decomposed (reconstructed first)."""
    found: dict[float, Snapshot] = {}
    for time, directory in time_directories(case_dir):
        if time > 0 and (directory / "U").exists():
            found[time] = Snapshot(time, [directory], [])
    processors = sorted(case_dir.glob("processor[0-9]*"), key=lambda p: int(p.name[9:]))
    if processors:
        per_time: dict[float, list[Path]] = {}
        for proc in processors:
            for time, directory in time_directories(proc):
                if time > 0 and (directory / "U").exists():
                    per_time.setdefault(time, []).append(directory)
        for time, dirs in per_time.items():
            if time not in found and len(dirs) == len(processors):
                found[time] = Snapshot(time, dirs, [p / "constant" / "polyMesh" /
                                                    "cellProcAddressing" for p in processors])
    return [found[t] for t in sorted(found)]


def _read_labels(path: Path) -> np.ndarray:
    text = path.read_bytes()
    start = text.find(b"(", text.find(b"}"))
    end = text.rfind(b")")
    return np.fromstring(text[start + 1:end], dtype=np.int64, sep=" ")


def read_snapshot(snapshot: Snapshot, field_name: str, n_cells: int) -> np.ndarray:
    """A field of one snapshot in the global cell order (decomposed fields reassembled)."""
    if not snapshot.addressing:
        return read_internal_field(snapshot.directories[0] / field_name, n_cells)
    out: np.ndarray | None = None
    for directory, addressing in zip(snapshot.directories, snapshot.addressing, strict=True):
        cells = _read_labels(addressing)
        values = read_internal_field(directory / field_name, len(cells))
        if out is None:
            out = np.zeros((n_cells, *values.shape[1:]))
        out[cells] = values
    assert out is not None
    return out


def wall_units(distance: np.ndarray, u: np.ndarray, tau_w: float,
               nu: float) -> tuple[np.ndarray, np.ndarray]:
    """z+ = d u_tau / nu and u+ = U / u_tau with u_tau = sqrt(tau_w) (5.1, 5.2; rho = 1)."""
    u_tau = math.sqrt(tau_w) if tau_w > 0 else float("nan")
    return distance * u_tau / nu, u / u_tau


@dataclass
class FlowResult:
    """The flow statistics of a coupled run and the report's numbers."""

    stats: ChannelStatistics
    snapshots: list[Snapshot]
    tau_mu: dict[str, float]  # per wall, non-dimensional
    tau_r: dict[str, float]
    tau_w: dict[str, float]
    tau_force: float | None
    top_wall_samples: np.ndarray  # (n, 3) per-point rigid-wall stresses [Pa]: x, y, normal
    numbers: dict[str, Any]


def _elastic_reynolds_stress(stats: ChannelStatistics) -> float:
    """-<u'w'> interpolated linearly at the elastic wall from the cells on either side."""
    g, z = stats.geometry, stats.z
    below = np.flatnonzero(z < g.bottom_z)
    above = np.flatnonzero(z > g.bottom_z)
    if not below.size or not above.size:
        return 0.0
    a, b = below[-1], above[0]
    w = (g.bottom_z - z[a]) / (z[b] - z[a])
    uw = stats.reynolds_stress[:, 0, 2]
    return float(-((1 - w) * uw[a] + w * uw[b]))


def _top_wall_samples(snapshots: list[Snapshot], geometry: ChannelGeometry,
                      stress_scale: float) -> np.ndarray:
    """Per-point stresses on the rigid top wall [Pa]: tau_x, tau_y (5.3), p' (normal, into
    the wall), from every snapshot's two top cell layers (second-order no-slip fit)."""
    g, rows = geometry, []
    for snapshot in snapshots:
        u = read_snapshot(snapshot, "U", g.n_cells).reshape(g.nz, g.ny * g.nx, 3)
        k1, k2 = g.nz - 1, g.nz - 2
        shear = g.nu * (9.0 * u[k1, :, :2] - u[k2, :, :2]) / (3.0 * g.dx)
        try:
            p = read_snapshot(snapshot, "p", g.n_cells).reshape(g.nz, g.ny * g.nx)[k1]
            normal = p - p.mean()  # the pressure level of a closed channel is arbitrary
        except FoamFileError:
            normal = np.full(shear.shape[0], np.nan)
        rows.append(np.column_stack([shear, normal]) * stress_scale)
    return np.concatenate(rows) if rows else np.zeros((0, 3))


def analyse_flow(run: RunData, notes: list[str]) -> FlowResult | None:
    """Statistics of every written snapshot; None (with a note) when there is none."""
    case = run.run_dir
    try:
        geometry = load_channel_geometry(case)
    except StatsError as error:
        notes.append(f"flow statistics skipped: {error}")
        return None
    snapshots = find_snapshots(case)
    if not snapshots:
        notes.append("no flow field written after t = 0 (coupled runs write fields only at "
                     "checkpoints): flow statistics and rigid-wall stresses skipped")
        return None
    coupled = [s for s in snapshots if run.scaling.time_to_solid(s.time) > run.t0_solid * (1 + 1e-9)]
    if coupled and len(coupled) < len(snapshots):
        notes.append(f"flow statistics from the {len(coupled)} snapshot(s) written after the "
                     f"solid started; {len(snapshots) - len(coupled)} earlier one(s) (rigid plate "
                     "at rest) left out")
        snapshots = coupled
    mean_velocity, reynolds = time_mean_moments(
        (read_snapshot(snapshot, "U", geometry.n_cells) for snapshot in snapshots), geometry)
    times = [s.time for s in snapshots]
    # one snapshot: the pressure gradient over the run up to it (the log's dt-weighted mean)
    gradient, source = mean_pressure_gradient(case, times if len(times) > 1 else [0.0, times[0]])
    stats = statistics_from_moments(case, geometry, times, mean_velocity, reynolds, gradient,
                                    source)
    walls = stats.walls
    tau_mu = {"elastic": walls["bottom"].tau_w, "rigid": walls["top"].tau_w}
    tau_r = {"elastic": _elastic_reynolds_stress(stats), "rigid": 0.0}
    tau_w = {k: tau_mu[k] + tau_r[k] for k in tau_mu}
    # the walls in the units of tau_w = tau_mu + tau_R (the folded profile keeps tau_mu's)
    for key, name in (("elastic", "bottom"), ("rigid", "top")):
        stats.walls[name] = with_wall_stress(walls[name], tau_w[key], geometry, gradient)

    # the force of the fluid on the plate over the windows the snapshots cover
    t_last = times[-1]
    span = (times[-1] - times[0]) / (len(times) - 1) if len(times) > 1 else times[0]
    t_windows = run.read("windows/time", np.s_[:run.n_windows])
    inside = (t_windows > times[0] - span) & (t_windows <= t_last * (1 + 1e-9))
    tau_force = None
    if inside.any():
        force = run.read("windows/force", np.s_[:run.n_windows, 0])[inside]
        tau_force = float(force.mean() / (geometry.lx * (geometry.ly if not run.plane_strain
                                                         else geometry.dx)))
    stress_scale = run.scaling.stress
    samples = _top_wall_samples(snapshots, geometry, stress_scale)
    decomposed = any(s.addressing for s in snapshots)
    numbers = {
        "n_snapshots": len(snapshots),
        "snapshot_times_T0": times,
        "snapshot_times_s": [run.scaling.time_to_solid(t) for t in times],
        "snapshots_decomposed": decomposed,
        "snapshots_before_coupling": int(sum(run.scaling.time_to_solid(t) <= run.t0_solid * (1 + 1e-9)
                                             for t in times)),
        "pressure_gradient": gradient,
        "pressure_gradient_source": source,
        "elastic_wall_z_L0": geometry.bottom_z,
        "rigid_wall_z_L0": geometry.top_z,
        "tau_mu": tau_mu, "tau_R": tau_r, "tau_w": tau_w,
        "tau_w_Pa": {k: v * stress_scale for k, v in tau_w.items()},
        "tau_w_ratio_elastic_rigid": tau_w["elastic"] / tau_w["rigid"],
        "tau_w_elastic_from_force": tau_force,
        "tau_w_ratio_force_rigid": None if tau_force is None else tau_force / tau_w["rigid"],
        "tau_w_elastic_from_force_Pa": None if tau_force is None else tau_force * stress_scale,
        "tau_w_pressure_gradient": None if gradient is None else gradient * geometry.half_height,
        "re_tau": {"elastic": stats.walls["bottom"].re_tau, "rigid": stats.walls["top"].re_tau},
        "units": "tau: rho_f U0^2 (non-dimensional) unless _Pa",
        "thesis_tau_w_ratio": thesis.STRESS_RATIO_BEFORE_RUPTURE,
    }
    if len(snapshots) < 10:
        notes.append(f"flow statistics from {len(snapshots)} snapshot(s) only (fields are "
                     "written at checkpoints): profiles are plane averages of few fields, "
                     "noisy in the rms and Reynolds stress")
    first = run.first_detachment
    if first is not None and run.scaling.time_to_solid(times[0]) >= run.time_s[first] * (1 - 1e-9):
        notes.append("every flow snapshot used was written after the first detachment: the "
                     f"elastic wall at z = {geometry.bottom_z:g} L0 is the original surface of an "
                     f"eroding plate ({int(run.eroded_count[-1])} particles gone by the end), so "
                     "tau_R there is the rough, eroded wall's and the tau_w ratio is not the "
                     f"thesis's pre-rupture {thesis.STRESS_RATIO_BEFORE_RUPTURE} comparison; the "
                     "force-based ratio is the steadier")
    if numbers["snapshots_before_coupling"] == len(snapshots):
        notes.append("every flow snapshot was written before the solid started (rigid plate at "
                     "rest): the 'elastic' wall profile is that of the rigid IBM plate")
    return FlowResult(stats, snapshots, tau_mu, tau_r, tau_w, tau_force, samples, numbers)


def wall_stress_ratio(run: RunData, notes: list[str]) -> dict | None:
    """The elastic wall's stress over the rigid wall's, one way, with its standard error.

    Per solver step the plate's streamwise force over its area, tau_plate, against the top
    wall's stress G h - tau_plate (the fluid's momentum balance at the held bulk velocity:
    :func:`coupler.immersed_wall.budget.plate_stress_ratio`), over the coupled windows before the
    first detachment (the thesis's comparison of the intact plate, 0.96) or over every coupled
    window of a run that has not eroded. None (with a note) without coupled windows, the
    option's force record or the solver's log."""
    coupled = np.flatnonzero(run.coupled > 0)
    if not coupled.size:
        notes.append("no coupled window: no elastic over rigid wall's stress")
        return None
    t_end = run.read("windows/time", np.s_[:run.n_windows])  # fluid time at each window's end
    t_from = float(t_end[coupled[0] - 1]) if coupled[0] > 0 else 0.0
    first = run.first_detachment
    intact = first is not None and first > coupled[0]
    t_to = float(t_end[first - 1]) if intact else float(t_end[-1])
    if first is not None and not intact:
        notes.append("the plate lost particles in its first coupled window: the elastic over "
                     "rigid wall's stress is that of the eroding plate")
    try:
        r = plate_stress_ratio(run.run_dir, t_from, t_to)
    except (FoamError, StatsError) as error:
        notes.append(f"elastic over rigid wall's stress skipped: {error}")
        return None
    scale = run.scaling.stress
    return {"ratio": r["ratio"], "standard_error": r["standard_error"],
            "window_T0": r["window"], "steps": r["steps"],
            "span": ("the coupled windows before the first detachment" if intact
                     else "every coupled window (nothing detached)" if first is None
                     else "every coupled window (the plate eroding from the first)"),
            "tau_plate_Pa": r["tau_plate"] * scale, "tau_top_Pa": r["tau_top"] * scale,
            "integral_time_T0": r["integral_time"]}


# ------------------------------------------------------------------------------ figures

def _mkm_outer(reference: MKMReference) -> tuple[np.ndarray, np.ndarray]:
    """MKM's mean profile in outer units: z/h_c from the wall (0 .. 0.5) and U/U_b."""
    eta = reference.z_plus / reference.re_tau  # y/h, 0..1
    bulk = np.trapezoid(reference.u_plus, eta) / eta[-1]
    return 0.5 * eta, reference.u_plus / bulk


def plot_flow(flow: FlowResult, out: Path) -> dict[str, Path]:
    """Mean profile, u+(z+), shear stresses and rms figures; returns name -> PNG."""
    stats, g = flow.stats, flow.stats.geometry
    mkm = load_mkm_chan180()
    paths = {}
    hc = g.top_z - g.bottom_z
    inside = (stats.z > g.bottom_z) & (stats.z < g.top_z)
    n = len(flow.snapshots)

    fig = Figure(figsize=(6.4, 4.4))
    ax = fig.subplots()
    z_e = (stats.z[inside] - g.bottom_z) / hc
    ax.plot(z_e, stats.mean_velocity[inside, 0], "o-", ms=3, color="tab:blue",
            label="origin at the elastic wall")
    ax.plot(1 - z_e, stats.mean_velocity[inside, 0], "s--", ms=3, color="tab:orange",
            label="origin at the rigid wall")
    zm, um = _mkm_outer(mkm)
    ax.plot(zm, um, "k-", lw=1.5, label=f"rigid-rigid reference: MKM Re_tau {mkm.re_tau:g}")
    ax.set_xlabel("distance from the wall z / h_c [-]")
    ax.set_ylabel("mean velocity U / U_b [-]")
    ax.set_xlim(0, 1)
    ax.set_title(f"mean velocity across the channel ({n} snapshot{'s' * (n > 1)})")
    ax.legend(fontsize=8)
    paths["mean_velocity"] = _save(fig, out / "flow_mean_velocity.png")

    fig = Figure(figsize=(6.4, 4.6))
    ax = fig.subplots()
    for name, label, style in (("bottom", "elastic wall", "o-"), ("top", "rigid wall", "s-")):
        w = stats.walls[name]
        key = "elastic" if name == "bottom" else "rigid"
        ax.semilogx(w.z_plus, w.u_plus, style, ms=4, lw=1,
                    label=f"{label}: tau_w = tau_mu + tau_R = {flow.tau_w[key]:.3e}, "
                    f"Re_tau = {w.re_tau:.0f}")
    ax.semilogx(mkm.z_plus[1:], mkm.u_plus[1:], "k-", lw=1.5, label="MKM 1999 (rigid)")
    zp = np.logspace(-0.5, 2.5, 100)
    ax.semilogx(zp[zp < 12], zp[zp < 12], "k:", lw=1, label="u+ = z+")
    ax.semilogx(zp[zp > 8], np.log(zp[zp > 8]) / KAPPA + LOG_LAW_B, "k--", lw=1,
                label=f"u+ = ln(z+)/{KAPPA} + {LOG_LAW_B}")
    ax.set_xlabel("z+ = z u_tau / nu [-]")
    ax.set_ylabel("u+ = U / u_tau [-]")
    ax.set_xlim(0.8, 400)
    ax.set_ylim(0, 25)
    ax.legend(fontsize=7, loc="upper left")
    paths["u_plus"] = _save(fig, out / "flow_u_plus.png")

    fig = Figure(figsize=(6.4, 4.4))
    ax = fig.subplots()
    tw = flow.tau_w["rigid"]
    z = (stats.z[inside] - g.bottom_z) / hc
    ax.plot(z, stats.viscous_shear_stress[inside] / tw, "-", label="viscous tau_mu = nu dU/dz")
    ax.plot(z, stats.reynolds_shear_stress[inside] / tw, "-", label="Reynolds tau_R = -<u'w'>")
    ax.plot(z, stats.total_shear_stress[inside] / tw, "k-", lw=1.5, label="total")
    ze = np.array([0.0, 1.0])
    ax.plot(ze, (flow.tau_w["elastic"] - ze * (flow.tau_w["elastic"] + tw)) / tw, "k:",
            label="linear balance between the two walls' tau_w")
    ax.axhline(0, color="grey", lw=0.5)
    ax.set_xlabel("distance from the elastic wall z / h_c [-]")
    ax.set_ylabel("shear stress / tau_w,rigid [-]")
    ax.set_title(f"tau_w,elastic / tau_w,rigid = {flow.numbers['tau_w_ratio_elastic_rigid']:.3f}"
                 f" (thesis {thesis.STRESS_RATIO_BEFORE_RUPTURE})")
    ax.legend(fontsize=8)
    paths["shear_stress"] = _save(fig, out / "flow_shear_stress.png")

    fig = Figure(figsize=(6.4, 4.4))
    ax = fig.subplots()
    colours = ("tab:red", "tab:green", "tab:blue")
    for c, comp in enumerate(("u", "v", "w")):
        for name, style in (("bottom", "-"), ("top", "--")):
            w = stats.walls[name]
            ax.plot(w.z_plus, w.rms_plus[:, c], style, color=colours[c], lw=1.2,
                    label=f"{comp}_rms+, {'elastic' if name == 'bottom' else 'rigid'} wall")
        ax.plot(mkm.z_plus, mkm.rms_plus[:, c], ":", color=colours[c], lw=1.5,
                label=f"{comp}_rms+, MKM")
    ax.set_xlabel("z+ from each wall [-]")
    ax.set_ylabel("rms velocity fluctuation / u_tau [-]")
    ax.set_xlim(0, 180)
    ax.legend(fontsize=7, ncol=3)
    paths["rms"] = _save(fig, out / "flow_rms.png")
    return paths

