"""Damage of the plate (thesis 5.1.3, 5.2.1): maps, eroded particles against time, the first
particle to detach, the bonds that break first and the shear strength that follows.

Damage comes from the history's per-window ``damage`` rows (float16), streamed; a particle is
eroded from the window of its ``detachments`` row on. The broken bonds' relative positions are
the reference bond xi = X_j - X_i (periodic in x and y) and the deformed bond at breaking that
the history stores.

Shear strength (5.8). The thesis prints tau* = 1.716 Pa without its formula, from "the ultimate
axial and angular deformations" of the broken bonds "combined with the material properties".
For its material (E = 50 Pa, dx = 1.125/108 L0 = 1.042 mm, m = 2, continuum calibration) the
critical stretch is s0 = 0.1028 and E s0 / 3 = k s0 / 2 = 1.713 Pa (nu = 1/4): the thesis's value
to 0.2 %. The report applies the same combination to the run's material, tau* = E s0 / 3 with
s0 from :class:`peridynamics.material.PMBMaterial`, and gives beside it E s_u / 3 with s_u the
median stretch of the bonds broken before the first detachment (the measured ultimate axial
deformation; the mean is dominated by bonds torn far past s0 within one window) and G theta_u,
theta_u the median angle between the reference and the deformed bond at breaking (the angular
deformation; G = E / (2 (1 + nu))).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from coupler import thesis
from coupler.coupling.history import BROKEN_BOND, DETACHMENT
from peridynamics.material import PMBMaterial

from .data import RunData
from .figures import save

__all__ = ["DamageResult", "analyse_damage", "bond_kinematics", "material_of",
           "plot_bonds", "plot_damage_maps", "plot_eroded", "plot_first_particle",
           "shear_strength"]


def material_of(run: RunData) -> PMBMaterial:
    """The run's PMB material (SI), as the coupler builds it."""
    s = run.scene["solid"]
    extra = {"thickness": run.cell} if run.plane_strain else {}  # one fluid cell thick
    return PMBMaterial(youngs_modulus=s["youngs_modulus"], density=s["density"],
                       fracture_energy=s["fracture_energy"], spacing=run.spacing,
                       horizon_ratio=s["horizon_ratio"], dimension=s["dimension"],
                       calibration=s["calibration"], **extra)


def shear_strength(youngs_modulus: float, stretch: float) -> float:
    """tau* = E s / 3 (= k s / 2 at nu = 1/4): the thesis's 5.8 recipe, see the module doc."""
    return youngs_modulus * stretch / 3.0


def _direction_counts(angles: np.ndarray, horizon_ratio: float) -> tuple[np.ndarray, np.ndarray]:
    """Angles of the lattice's x-z bond directions (folded to [0, 180)) and the broken bonds
    per direction at each angle (removes the lattice's bias: 0 deg has 2 directions at m = 2,
    45 deg only 1)."""
    from peridynamics.material import lattice_offsets

    offsets = lattice_offsets(horizon_ratio, "3d")
    offsets = offsets[offsets[:, 1] == 0]
    available = np.round(np.degrees(np.arctan2(offsets[:, 2], offsets[:, 0])) % 180.0, 1)
    levels = np.unique(available)
    folded = np.round(angles, 1)
    counts = np.array([np.sum(np.abs(folded - a) < 0.05) for a in levels])
    directions = np.array([np.sum(available == a) for a in levels])
    return levels, counts / directions


def _orientation_numbers(angles: np.ndarray, horizon_ratio: float) -> dict[str, Any]:
    levels, per_direction = _direction_counts(angles, horizon_ratio)
    if not per_direction.sum():
        return {}
    best = int(np.argmax(per_direction))
    return {"most_broken_xz_angle_deg": float(levels[best]),
            "most_broken_over_mean_direction": float(per_direction[best] / per_direction.mean()),
            "broken_per_direction": {f"{a:g}": float(c) for a, c in
                                     zip(levels, per_direction, strict=True)}}


def bond_kinematics(xi: np.ndarray, eta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Stretch (|eta| - |xi|)/|xi| and angle between xi and eta [rad] of bonds ``(n, 3)``."""
    lx, le = np.linalg.norm(xi, axis=1), np.linalg.norm(eta, axis=1)
    cos = np.einsum("ij,ij->i", xi, eta) / np.maximum(lx * le, 1e-300)
    return le / lx - 1.0, np.arccos(np.clip(cos, -1.0, 1.0))


@dataclass
class DamageResult:
    """What the damage figures draw, and the report's numbers."""

    map_rows: list[int]
    maps: list[np.ndarray]  # damage per particle at map_rows (float32)
    section_iy: int
    first_particle: int | None
    first_damage: np.ndarray | None  # per window
    first_loads: np.ndarray | None  # (n_windows, 3) [N/m^3] (None: not a top-layer particle)
    surface_damage: np.ndarray  # mean damage of the top layer per window
    bonds_xi: np.ndarray  # early broken bonds, reference vector [m]
    bonds_eta: np.ndarray  # deformed vector at breaking [m]
    bond_window_limit: int | None
    numbers: dict[str, Any]


def _first_detachment_row(run: RunData) -> np.ndarray:
    """The ``detachments`` row of the first particle to detach (the first row of the earliest
    window)."""
    return run.detachments[np.argmin(run.detachments[:, DETACHMENT.window])]


def _detachment_time(run: RunData, row: np.ndarray) -> float:
    """Time since the solid started [s] at the end of the window of a ``detachments`` row
    (NaN if the history holds no such window)."""
    hits = np.flatnonzero(run.window_index == row[DETACHMENT.window])
    return float(run.t_solid[hits[0]]) if hits.size else float("nan")


def _default_map_rows(run: RunData) -> list[int]:
    last = run.n_windows - 1
    first = run.first_detachment
    coupled = np.flatnonzero(run.coupled)
    start = int(coupled[0]) if coupled.size else 0
    if first is None:
        return sorted({int(r) for r in np.linspace(start, last, 4).round()})
    return sorted({first, round(first + (last - first) / 3),
                   round(first + 2 * (last - first) / 3), last})


def _periodic(xi: np.ndarray, run: RunData) -> np.ndarray:
    lx, ly, _ = run.lengths
    box = np.array([lx, 0.0 if run.plane_strain else ly])
    for a in (0, 1):
        if box[a] > 0:
            xi[:, a] -= box[a] * np.round(xi[:, a] / box[a])
    return xi


def analyse_damage(run: RunData, notes: list[str],
                   times: list[float] | None = None) -> DamageResult:
    """Stream the damage rows and the broken bonds once; gather maps and histories.

    Parameters
    ----------
    times : list of float, optional
        Times [s] after the solid started for the damage maps (nearest windows); default:
        the first detachment, two times between, the last window.
    """
    if times:
        rows = sorted({int(np.argmin(np.abs(run.t_solid - t))) for t in times})
    else:
        rows = _default_map_rows(run)
    first_particle = None
    if len(run.detachments):
        first_particle = int(_first_detachment_row(run)[DETACHMENT.particle])
    else:
        notes.append("no detachments yet: first-particle history skipped")
    maps, first_damage, surface_damage = _damage_histories(run, rows, first_particle)
    first_loads = _first_particle_loads(run, first_particle, notes)
    xi, eta, n_total, limit = _early_broken_bonds(run)
    if not n_total:
        notes.append("no broken bonds yet: bond orientations and the measured shear strength "
                     "skipped")

    material = material_of(run)
    s0 = material.critical_stretch
    numbers: dict[str, Any] = {
        "map_t_solid_s": [float(run.t_solid[r]) for r in rows],
        "map_windows": [int(run.window_index[r]) for r in rows],
        "first_particle": first_particle,
        "bonds_broken_total": int(n_total),
        "critical_stretch_s0": s0,
        "youngs_modulus_Pa": material.youngs_modulus,
        "shear_modulus_Pa": material.shear_modulus,
        "shear_strength_Pa": shear_strength(material.youngs_modulus, s0),
        "shear_strength_formula": f"tau* = E s0 / 3 (the thesis's {thesis.SHEAR_STRENGTH_PA} Pa "
                                  "for its material)",
        "thesis_shear_strength_Pa": thesis.SHEAR_STRENGTH_PA,
    }
    if first_particle is not None:
        row = _first_detachment_row(run)
        numbers["first_detachment"] = {
            "window": int(row[DETACHMENT.window]), "t_solid_s": _detachment_time(run, row),
            "position_m": row[DETACHMENT.position].tolist(),
            "load_N_per_m3": row[DETACHMENT.load].tolist()}
    if len(xi):
        numbers["early_bonds"] = _early_bond_numbers(run, xi, eta, limit, material)
    first_mean = run.first_detachment
    numbers["top_layer_mean_damage_last"] = float(surface_damage[-1])
    if first_mean is not None:
        numbers["top_layer_mean_damage_at_first_detachment"] = float(surface_damage[first_mean])
    _ix, iy, _, shape = run.lattice
    section_iy = shape[1] // 2
    if first_particle is not None:
        section_iy = int(iy[first_particle])
    return DamageResult(rows, [maps[r] for r in rows], section_iy, first_particle, first_damage,
                        first_loads, surface_damage, xi, eta, limit, numbers)


def _damage_histories(run: RunData, rows: list[int], first_particle: int | None
                      ) -> tuple[dict[int, np.ndarray], np.ndarray | None, np.ndarray]:
    """One pass over the damage rows: the maps of ``rows``, the first particle's damage per
    window (None without one) and the top layer's mean damage per window."""
    maps: dict[int, np.ndarray] = {}
    first_damage = np.zeros(run.n_windows) if first_particle is not None else None
    surface_damage = np.zeros(run.n_windows)
    keep = set(rows)
    for positions, block in run.blocks("damage"):
        for position, row in zip(positions, block, strict=True):
            if position in keep:
                maps[int(position)] = row.astype(np.float32)
            if first_damage is not None:
                first_damage[position] = float(row[first_particle])
            surface_damage[position] = float(np.mean(row[run.surface], dtype=np.float64))
    return maps, first_damage, surface_damage


def _first_particle_loads(run: RunData, first_particle: int | None,
                          notes: list[str]) -> np.ndarray | None:
    """The loads on the first particle to detach per window (fluid axes), where the history
    keeps them: for a top-layer particle."""
    if first_particle is None:
        return None
    where = np.flatnonzero(run.surface == first_particle)
    if not where.size:
        notes.append("the first particle to detach is not in the top layer: the history "
                     "keeps its load only at detachment")
        return None
    first_loads = np.zeros((run.n_windows, 3))
    for positions, block in run.blocks("surface_loads"):
        first_loads[positions] = run.to_fluid(block[:, where[0], :].astype(np.float64))
    return first_loads


def _early_broken_bonds(run: RunData) -> tuple[np.ndarray, np.ndarray, int, int | None]:
    """The first bonds to break, those of the top layer's particles before the first
    detachment: (reference bonds xi, deformed bonds at breaking eta, bonds broken in all, the
    first detachment's window or None)."""
    limit = None if run.first_detachment is None else int(run.window_index[run.first_detachment])
    in_surface = np.zeros(len(run.reference), bool)
    in_surface[run.surface] = True
    xi_all, eta_all, n_total = [], [], 0
    for block in run.bond_blocks():
        n_total += len(block)
        if limit is not None:
            block = block[block[:, BROKEN_BOND.window] < limit]
        i, j = block[:, BROKEN_BOND.i].astype(np.int64), block[:, BROKEN_BOND.j].astype(np.int64)
        block = block[in_surface[i] | in_surface[j]]
        i, j = block[:, BROKEN_BOND.i].astype(np.int64), block[:, BROKEN_BOND.j].astype(np.int64)
        xi_all.append(_periodic(run.reference[j] - run.reference[i], run))
        eta_all.append(block[:, BROKEN_BOND.vector])
    xi = np.concatenate(xi_all) if xi_all else np.zeros((0, 3))
    eta = np.concatenate(eta_all) if eta_all else np.zeros((0, 3))
    return xi, eta, n_total, limit


def _early_bond_numbers(run: RunData, xi: np.ndarray, eta: np.ndarray, limit: int | None,
                        material: PMBMaterial) -> dict[str, Any]:
    """The early broken bonds' stretch and angle at breaking, their directions, and the shear
    strength they give."""
    s0 = material.critical_stretch
    stretch, angle = bond_kinematics(xi, eta)
    in_plane = np.abs(xi[:, 1]) < 0.5 * run.spacing
    orientation = np.degrees(np.arctan2(xi[:, 2], xi[:, 0])) % 180.0
    diagonal = in_plane & (np.abs(xi[:, 0]) > 1e-12) & (np.abs(xi[:, 2]) > 1e-12)
    s_u, theta_u = float(np.median(stretch)), float(np.median(angle))
    return {
        "selection": ("bonds with a top-layer particle broken before the first detachment"
                      if limit is not None else "bonds with a top-layer particle"),
        "n": len(xi),
        "median_stretch": s_u, "mean_stretch": float(stretch.mean()),
        "median_stretch_over_s0": s_u / s0,
        "median_angle_rad": theta_u,
        "in_xz_plane": int(in_plane.sum()),
        "fraction_diagonal_in_xz_plane": float(diagonal.sum() / max(in_plane.sum(), 1)),
        **_orientation_numbers(orientation[in_plane], run.scene["solid"]["horizon_ratio"]),
        "shear_strength_from_median_stretch_Pa": shear_strength(material.youngs_modulus, s_u),
        "shear_strength_G_theta_Pa": material.shear_modulus * theta_u,
    }


# ------------------------------------------------------------------------------ figures

def _top_view(run: RunData, damage: np.ndarray, eroded: np.ndarray) -> np.ndarray:
    """Damage of the highest intact particle of every column (NaN: column eroded)."""
    ix, iy, iz, shape = run.lattice
    keep = ~eroded & ~run.anchored
    best = np.full(shape[:2], -1)
    np.maximum.at(best, (ix[keep], iy[keep]), iz[keep])
    out = np.full(shape[:2], np.nan)
    top = keep & (iz == best[ix, iy])
    out[ix[top], iy[top]] = damage[top]
    return out


def plot_damage_maps(run: RunData, result: DamageResult, out: Path) -> Path:
    """Top views (first row) and x-z sections at the first detachment's y (second row)."""
    n = len(result.maps)
    fig = Figure(figsize=(3.3 * n + 0.8, 5.4), layout="constrained")
    axes = fig.subplots(2, n, squeeze=False)
    ix, iy, iz, shape = run.lattice
    lx, ly, _ = run.lengths_l0
    image = None
    for c, (row, damage) in enumerate(zip(result.map_rows, result.maps, strict=True)):
        eroded = run.eroded_mask(int(run.window_index[row]))
        top = _top_view(run, damage, eroded)
        ax = axes[0, c]
        ax.set_facecolor("0.75")
        image = ax.imshow(top.T, origin="lower", extent=(0, lx, 0, ly if not run.plane_strain
                                                         else run.dx),
                          vmin=0, vmax=1, cmap="viridis", aspect="equal")
        ax.axhline((result.section_iy + 0.5) * run.spacing_l0, color="w", lw=0.6, ls=":")
        ax.set_title(f"t = {run.t_solid[row]:.3f} s, {int(eroded.sum())} eroded", fontsize=9)
        ax.set_xlabel("x [L0]")
        ax.set_ylabel("y [L0]")
        section = np.full((shape[0], shape[2]), np.nan)
        pick = iy == result.section_iy
        values = np.where(eroded[pick], np.nan, damage[pick])
        section[ix[pick], iz[pick]] = values
        ax = axes[1, c]
        ax.set_facecolor("0.75")
        z = run.scaling.position_to_fluid(run.reference[:, 2])
        ax.imshow(section.T, origin="lower", extent=(0, lx, z.min() - 0.5 * run.spacing_l0,
                                                     z.max() + 0.5 * run.spacing_l0),
                  vmin=0, vmax=1, cmap="viridis", aspect="auto")
        ax.set_xlabel("x [L0]")
        ax.set_ylabel("z [L0]")
        ax.axhline(0.0, color="w", lw=0.8, ls="--")  # anchored layers below
        ax.set_title(f"x-z section at y = {(result.section_iy + 0.5) * run.spacing_l0:.3f} L0 "
                     "(anchored below the dashed line)", fontsize=7)
    if image is not None:
        fig.colorbar(image, ax=axes.ravel().tolist(), label="damage phi [-] (grey: eroded)",
                     shrink=0.8)
        fig.savefig(out / "damage_maps.png", dpi=100)
    return out / "damage_maps.png"


def plot_eroded(run: RunData, out: Path) -> Path:
    """Eroded particles and broken bonds against time since the solid started (5.11)."""
    fig = Figure(figsize=(6.4, 4.2))
    ax = fig.subplots()
    t = run.t_solid
    ax.plot(t, run.eroded_count, "-", color="tab:red", label="eroded particles")
    ax.set_xlabel("time since the solid started t [s]")
    ax.set_ylabel("eroded particles [-]")
    first = run.first_detachment
    if first is not None:
        ax.axvline(t[first], color="grey", ls="--", lw=1,
                   label=f"first detachment, t = {t[first]:.3f} s")
    twin = ax.twinx()
    twin.plot(t, run.bonds_broken, ":", color="tab:blue", label="broken bonds")
    twin.set_ylabel("broken bonds [-]")
    lines = ax.get_legend_handles_labels()
    more = twin.get_legend_handles_labels()
    ax.legend(lines[0] + more[0], lines[1] + more[1], fontsize=8, loc="upper left")
    ax.set_xlim(0.0 if run.coupled.any() else t[0], t[-1])
    return save(fig, out / "damage_eroded.png")


def plot_first_particle(run: RunData, result: DamageResult, out: Path) -> Path | None:
    """Loads on the first particle to detach and its damage against time (5.8)."""
    if result.first_particle is None or result.first_damage is None:
        return None
    fig = Figure(figsize=(6.4, 4.2))
    ax = fig.subplots()
    t = run.t_solid
    row = _first_detachment_row(run)
    sel = run.coupled & (run.window_index <= row[DETACHMENT.window])
    if result.first_loads is not None:
        for c, name in enumerate(("b_x", "b_y", "b_z")):
            ax.plot(t[sel], result.first_loads[sel, c], "-", lw=1, label=name)
    t_detached = _detachment_time(run, row)
    for c, (name, load) in enumerate(zip(("b_x", "b_y", "b_z"), row[DETACHMENT.load],
                                         strict=True)):
        ax.plot([t_detached], [load], "o", ms=4, color=f"C{c}",
                label=f"{name} in the window before detachment")
    ax.set_xlabel("time since the solid started t [s]")
    ax.set_ylabel("load on the particle b [N/m^3]")
    twin = ax.twinx()
    twin.plot(t[sel], result.first_damage[sel], "k-", lw=1.5, label="damage phi")
    twin.set_ylabel("damage phi [-]")
    twin.set_ylim(0, 1.05)
    lines, more = ax.get_legend_handles_labels(), twin.get_legend_handles_labels()
    ax.legend(lines[0] + more[0], lines[1] + more[1], fontsize=7, loc="upper left")
    ax.set_title(f"first particle to detach: #{result.first_particle} at t = {t_detached:.3f} s",
                 fontsize=9)
    return save(fig, out / "damage_first_particle.png")


def plot_bonds(run: RunData, result: DamageResult, out: Path) -> Path | None:
    """Relative positions of broken bonds in the x-z plane (5.9) and their orientations."""
    if not len(result.bonds_xi):
        return None
    xi, eta = result.bonds_xi / run.spacing, result.bonds_eta / run.spacing
    in_plane = np.abs(xi[:, 1]) < 0.5
    fig = Figure(figsize=(11, 4.4))
    ax, bx = fig.subplots(1, 2)
    for sign in (1.0, -1.0):  # seen from either end of the bond
        ax.plot(sign * eta[in_plane, 0], sign * eta[in_plane, 2], "x", ms=3, color="tab:red",
                alpha=0.3, label="at breaking (deformed)" if sign > 0 else None)
        ax.plot(sign * xi[in_plane, 0], sign * xi[in_plane, 2], "o", ms=6, mfc="none",
                color="k", label="at rest (reference)" if sign > 0 else None)
    ax.plot([0], [0], "k+", ms=10)
    ax.set_aspect("equal")
    ax.set_xlabel("relative position x [dx]")
    ax.set_ylabel("relative position z [dx]")
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title(f"{int(in_plane.sum())} broken bonds in the x-z plane", fontsize=9)

    # broken bonds per lattice direction of the same x-z angle (removes the lattice's bias)
    angles = np.degrees(np.arctan2(xi[in_plane, 2], xi[in_plane, 0])) % 180.0
    levels, per_direction = _direction_counts(angles, run.scene["solid"]["horizon_ratio"])
    bx.bar(levels, per_direction, width=6, color="tab:red", label="broken bonds")
    bx.set_xticks(levels)
    bx.set_xticklabels([f"{a:.0f}" for a in levels], fontsize=7)
    bx.set_xlabel("bond angle in the x-z plane atan2(xi_z, xi_x) [deg] (0: streamwise)")
    bx.set_ylabel("broken bonds per lattice direction [-]")
    bx.axvline(45, color="grey", ls="--", lw=1, label="45 deg: diagonal (shear)")
    bx.axvline(135, color="grey", ls=":", lw=1, label="135 deg")
    bx.legend(fontsize=8)
    sel = ("before the first detachment" if result.bond_window_limit is not None
           else "all windows")
    bx.set_title(f"bonds of top-layer particles broken {sel}", fontsize=9)
    return save(fig, out / "damage_broken_bonds.png")
