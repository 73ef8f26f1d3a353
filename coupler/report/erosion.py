"""Erosion by sectors (thesis 5.2.2, 5.3): local height, stresses against depth, erosion velocity
and the erosion law v_er = k_d (tau - tau_c) (5.11), fitted per region.

Sectors: the plate is divided into ``nsx x nsy`` sectors in x, y (the thesis's 100 x 30),
never finer than the particle lattice (a 48 x 24 lattice gives at most 48 x 24 sectors).
A column's height is the top face of its highest intact free particle (from the rest
positions; eroded = detached, from the ``detachments`` rows), a sector's height the mean of
its columns'. A sector's stress is the mean of tau = b dx (5.7) over its intact top-layer
particles: the history keeps the loads of the plate's original top layer only, so a sector
whose top layer has gone has no recorded stress (NaN) until the run records deeper loads.

Regions are rectangles x0 <= x <= x1, y0 <= y <= y1 in channel heights L0 (the units of the
thesis's 5.9: 1.9 <= x <= 2.6, 1.2 <= y <= 1.5). A region's erosion velocity (5.10) is the
drop of its mean sector height over consecutive time bins, its stress the bin's mean
streamwise wall shear stress of the surface the fluid sees (history ``exposed_loads``; older
histories: the original top layer's, while at least ``MIN_TOP_LAYER`` of it is intact); the
law is fitted by least squares to the bins that erode, with standard errors from the residual
variance (tau_c = -a/b from v = a + b tau by the delta method). Times are counted from the
start of the solid (:attr:`RunData.t_solid`).
"""

from __future__ import annotations

import itertools
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from coupler import thesis
from coupler.coupling.history import DETACHMENT
from coupler.scaling import load_to_stress

from .data import RunData
from .figures import save

__all__ = [
    "THESIS_K_D",
    "THESIS_TAU_C",
    "ErosionResult",
    "Region",
    "analyse_erosion",
    "determination",
    "find_even_region",
    "fit_erosion_law",
    "parse_region",
    "plot_erosion",
    "sector_grid",
    "sector_heights",
]

DEFAULT_SECTORS = (100, 30)
#: Time bins of the erosion-velocity series: enough points for a fit with errors, each bin
#: at least two windows long so that a height step of one particle is averaged over time.
MAX_BINS = 8
#: A region's stress counts only while at least this fraction of its columns has a known surface
#: load (without exposed loads: its original top layer intact; the mean over the few survivors
#: of an eroded region is a biased, rattling sample).
MIN_TOP_LAYER = 0.5


@dataclass
class Region:
    """A rectangle of the plate in L0, and where it came from."""

    x0: float
    x1: float
    y0: float
    y1: float
    source: str  # 'user' or 'found'

    def label(self) -> str:
        return f"{self.x0:.3g} <= x <= {self.x1:.3g}, {self.y0:.3g} <= y <= {self.y1:.3g} L0"


def parse_region(text: str) -> Region:
    """``x0,x1,y0,y1`` in L0 (channel heights) -> Region; ValueError names what is wrong."""
    try:
        x0, x1, y0, y1 = (float(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"--region {text!r}: expected x0,x1,y0,y1 in L0 (channel heights), "
                         "e.g. 0.4,0.8,0.1,0.3") from None
    if not (x1 > x0 and y1 > y0):
        raise ValueError(f"--region {text!r}: expected x0 < x1 and y0 < y1")
    return Region(x0, x1, y0, y1, "user")


def sector_grid(lattice_shape: tuple[int, int], requested: tuple[int, int]) -> tuple[int, int]:
    """Sectors in x, y: the requested counts, at most one per particle column."""
    return min(requested[0], lattice_shape[0]), min(requested[1], lattice_shape[1])


def sector_heights(column_heights: np.ndarray, sectors: tuple[int, int]) -> np.ndarray:
    """Mean column height per sector; column i goes to sector floor(i n_s / n_columns)."""
    nx, ny = column_heights.shape
    sx = np.arange(nx) * sectors[0] // nx
    sy = np.arange(ny) * sectors[1] // ny
    total = np.zeros(sectors)
    count = np.zeros(sectors)
    np.add.at(total, (sx[:, None], sy[None, :]), column_heights)
    np.add.at(count, (sx[:, None], sy[None, :]), 1.0)
    return total / count


THESIS_TAU_C = thesis.TAU_C
"""The thesis's critical shear stress and its standard error [Pa] (:mod:`coupler.thesis`)."""
THESIS_K_D = thesis.K_D
"""The thesis's erosion coefficient and its standard error [m^2 s/kg]."""


def determination(fit: dict[str, Any] | None,
                  points: str = "the region erodes at every stress its bins") -> str | None:
    """None when ``fit`` determines the law, else why it does not (one clause): k_d above
    zero by two standard errors, tau_c above zero (a threshold among the stresses reached, not
    an extrapolation below them) and its standard error under half of it. ``points`` names
    what the fit's points are (a run's bins, a ladder's runs) in the clause."""
    if fit is None:
        return "fewer than 3 time bins erode with a recorded stress"
    if not fit["k_d"] > 2.0 * fit["k_d_se"]:
        return (f"k_d = {fit['k_d']:.3g} is not above zero by two standard errors "
                f"({fit['k_d_se']:.2g}): erosion here does not follow the stress")
    if not fit["tau_c"] > 0.0:
        return (f"tau_c = {fit['tau_c']:.3g} +- {fit['tau_c_se']:.2g} Pa is not above zero: "
                f"{points} reached (no threshold among them)")
    if not fit["tau_c_se"] < 0.5 * fit["tau_c"]:
        return (f"tau_c's standard error {fit['tau_c_se']:.2g} Pa is not under half of tau_c "
                f"= {fit['tau_c']:.3g} Pa")
    return None


def fit_erosion_law(tau: np.ndarray, velocity: np.ndarray) -> dict[str, Any] | None:
    """Least-squares v = k_d (tau - tau_c) with standard errors; None below 3 points.

    Returns
    -------
    dict
        ``tau_c``, ``tau_c_se`` (units of tau), ``k_d``, ``k_d_se`` (units of v / tau),
        ``n``, ``r2``, ``intercept``.
    """
    tau, velocity = np.asarray(tau, float), np.asarray(velocity, float)
    ok = np.isfinite(tau) & np.isfinite(velocity)
    tau, velocity = tau[ok], velocity[ok]
    n = tau.size
    if n < 3 or np.ptp(tau) == 0:
        return None
    x = np.column_stack([np.ones(n), tau])
    beta, *_ = np.linalg.lstsq(x, velocity, rcond=None)
    residual = velocity - x @ beta
    dof = n - 2
    s2 = float(residual @ residual) / dof if dof > 0 else float("nan")
    cov = s2 * np.linalg.inv(x.T @ x)
    a, b = beta
    if b == 0:
        return None
    gradient = np.array([-1.0 / b, a / b**2])  # d(-a/b)/d(a, b)
    tau_c_se = math.sqrt(max(float(gradient @ cov @ gradient), 0.0))
    total = float(np.sum((velocity - velocity.mean()) ** 2))
    return {"tau_c": float(-a / b), "tau_c_se": tau_c_se, "k_d": float(b),
            "k_d_se": math.sqrt(max(float(cov[1, 1]), 0.0)), "n": int(n),
            "r2": 1.0 - float(residual @ residual) / total if total > 0 else float("nan"),
            "intercept": float(a)}


def find_even_region(heights: np.ndarray, plate_height: float, lengths_l0: tuple[float, float],
                     size: tuple[int, int]) -> tuple[Region, float] | None:
    """The ``size`` block of sectors that eroded most evenly: among the blocks at least half of
    whose sectors eroded, the largest mean depth minus the spread (std) of its sectors' depths
    at the last window; where no block is eroded so widely (erosion in a patch smaller than a
    block), the block of the largest mean depth; None if nothing eroded. (Without the first
    condition a block that barely eroded, its mean and spread both near zero, outscores a
    patch eroded several particles deep.)"""
    depth = plate_height - heights
    nsx, nsy = heights.shape
    wx, wy = min(size[0], nsx), min(size[1], nsy)
    even: tuple[float, tuple[int, int]] | None = None  # (score, block) of the widely eroded
    deepest: tuple[float, float, tuple[int, int]] | None = None  # (mean, score, block)
    for i in range(nsx - wx + 1):
        for j in range(nsy - wy + 1):
            block = depth[i:i + wx, j:j + wy]
            mean = block.mean()
            if mean <= 0:
                continue
            score = float(mean - block.std())
            if deepest is None or mean > deepest[0]:
                deepest = (mean, score, (i, j))
            if np.mean(block > 0) >= 0.5 and (even is None or score > even[0]):
                even = (score, (i, j))
    if deepest is None:
        return None
    best, (i, j) = even if even is not None else deepest[1:]
    lx, ly = lengths_l0
    return Region(i * lx / nsx, (i + wx) * lx / nsx, j * ly / nsy, (j + wy) * ly / nsy,
                  "found"), float(best)


@dataclass
class ErosionResult:
    """Per-window sector series, region analyses and the report's numbers."""

    sectors: tuple[int, int]
    heights: np.ndarray  # (n_windows, nsx, nsy) [m]
    stress: np.ndarray  # (n_windows, nsx, nsy, 3) [Pa]: tau_x, tau_y, sigma_z (fluid z)
    wall_shear: np.ndarray  # (n_windows, 3): mean, min, max tau_x [Pa] of the intact top layer
    top_layer: np.ndarray  # (n_windows, nsx, nsy): share of the sector's columns whose surface
    # load is known (the original top layer's without exposed loads; not eroded through with)
    regions: list[Region]
    region_series: list[dict[str, Any]] = field(default_factory=list)
    numbers: dict[str, Any] = field(default_factory=dict)


def _sector_masks(run: RunData, region: Region, sectors: tuple[int, int]) -> np.ndarray:
    lx, ly, _ = run.lengths_l0
    cx = (np.arange(sectors[0]) + 0.5) * lx / sectors[0]
    cy = (np.arange(sectors[1]) + 0.5) * ly / sectors[1]
    return ((cx[:, None] >= region.x0) & (cx[:, None] <= region.x1)
            & (cy[None, :] >= region.y0) & (cy[None, :] <= region.y1))


def _bins(rows: np.ndarray) -> list[tuple[int, int]]:
    n_bins = min(MAX_BINS, max(1, (len(rows) - 1) // 2))
    edges = np.unique(np.linspace(0, len(rows) - 1, n_bins + 1).round().astype(int))
    return [(int(rows[a]), int(rows[b])) for a, b in itertools.pairwise(edges)]


def _region_series(run: RunData, result: ErosionResult, region: Region,
                   rho_s: float) -> dict[str, Any]:
    mask = _sector_masks(run, region, result.sectors)
    out: dict[str, Any] = {"region": region.label(), "source": region.source,
                           "sectors": int(mask.sum())}
    if not mask.any():
        out["skipped"] = "no sector centre inside the region"
        return out
    h = result.heights[:, mask]
    mean_h = h.mean(axis=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN windows stay NaN
        tau = np.nanmean(result.stress[:, mask, 0], axis=1)
    tau[result.top_layer[:, mask].mean(axis=1) < MIN_TOP_LAYER] = np.nan
    out.update(t=run.t_solid, h_mean=mean_h, h_min=h.min(axis=1), h_max=h.max(axis=1), tau=tau)
    eroding = np.flatnonzero(mean_h < mean_h[0] - 1e-12)
    out["depth_last_m"] = float(mean_h[0] - mean_h[-1])
    if not eroding.size:
        out["skipped"] = "the region has not eroded"
        return out
    rows = np.arange(max(eroding[0] - 1, 0), run.n_windows)
    bins = _bins(rows)
    t = run.t_solid
    v_bins, tau_bins, t_bins = [], [], []
    for r0, r1 in bins:
        v_bins.append((mean_h[r0] - mean_h[r1]) / (t[r1] - t[r0]))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            tau_bins.append(float(np.nanmean(tau[r0 + 1:r1 + 1])))
        t_bins.append(0.5 * (t[r0] + t[r1]))
    v_bins, tau_bins = np.array(v_bins), np.array(tau_bins)
    out.update(bin_t=np.array(t_bins), bin_v=v_bins, bin_tau=tau_bins)
    eroding_bins = (v_bins > 0) & np.isfinite(tau_bins)
    fit = fit_erosion_law(tau_bins[eroding_bins], v_bins[eroding_bins])
    out["fit"] = fit
    out["bins_eroding_with_stress"] = int(eroding_bins.sum())
    out["bins"] = len(bins)
    if fit is None:
        out["skipped"] = (f"{int(eroding_bins.sum())} of {len(bins)} time bins erode while "
                          f"{MIN_TOP_LAYER:.0%} of the region's top layer (whose loads the "
                          "history keeps) is intact: too few for a fit with errors (3 needed)")
    else:
        why = determination(fit)
        fit["determined"] = why is None
        if why is not None:
            out["verdict"] = f"the fit does not determine the law: {why}"
        fit["k_er"] = rho_s * fit["k_d"]
        fit["k_er_se"] = rho_s * fit["k_d_se"]
        fit["units"] = "tau_c: Pa, k_d: m^2 s/kg, k_er = rho_s k_d: s/m"
    return out


def analyse_erosion(run: RunData, notes: list[str], regions: list[Region] | None = None,
                    sectors: tuple[int, int] = DEFAULT_SECTORS) -> ErosionResult:
    """Sector heights and stresses per window, wall shear against time, regions and fits."""
    ix, iy, _, shape = run.lattice
    grid = sector_grid(shape[:2], sectors)
    if grid != tuple(sectors):
        notes.append(f"{sectors[0]} x {sectors[1]} sectors asked for, the particle lattice is "
                     f"{shape[0]} x {shape[1]}: {grid[0]} x {grid[1]} sectors (one per column "
                     "where clamped)")
    n = run.n_windows
    detached = run.detachment_window
    heights = np.zeros((n, *grid))
    for r in range(n):
        heights[r] = sector_heights(run.column_heights(detached <= run.window_index[r]), grid)
    # per-window sector stresses and wall shear statistics from the top layer's loads
    sx = ix[run.surface] * grid[0] // shape[0]
    sy = iy[run.surface] * grid[1] // shape[1]
    stress = np.full((n, *grid, 3), np.nan)
    wall_shear = np.full((n, 3), np.nan)
    top_layer = np.zeros((n, *grid))
    surface_detached = detached[run.surface]
    per_sector = np.zeros(grid)
    np.add.at(per_sector, (sx, sy), 1.0)
    exposed = run.has_exposed_loads  # loads of the surface the fluid sees, as it erodes
    source = "exposed_loads" if exposed else "surface_loads"
    for positions, block in run.blocks(source):
        seen = run.read("exposed_particle", np.s_[positions[0]:positions[-1] + 1])[
            positions - positions[0]] if exposed else None
        for k, (r, loads) in enumerate(zip(positions, block, strict=True)):
            intact = seen[k] >= 0 if exposed else surface_detached > run.window_index[r]
            if not intact.any():
                continue
            tau = load_to_stress(run.to_fluid(loads[intact].astype(np.float64)), run.spacing)
            total = np.zeros((*grid, 3))
            count = np.zeros(grid)
            np.add.at(total, (sx[intact], sy[intact]), tau)
            np.add.at(count, (sx[intact], sy[intact]), 1.0)
            with np.errstate(invalid="ignore"):
                stress[r] = total / count[..., None]
            top_layer[r] = count / per_sector  # share of the sector's columns with a load
            wall_shear[r] = tau[:, 0].mean(), tau[:, 0].min(), tau[:, 0].max()
    if run.detachments.size and not exposed:
        notes.append("sector stresses come from the original top layer only (the history keeps "
                     "its loads): sectors whose top particle eroded have no stress, and the "
                     "stress-depth figure adds the loads of detaching particles at their depth")
    result = ErosionResult(grid, heights, stress, wall_shear, top_layer, [])
    lx, ly, _ = run.lengths_l0
    found = None
    if regions:
        result.regions = list(regions)
    else:
        size = (max(2, round(grid[0] / 4)), max(2, round(grid[1] / 3)))
        found = find_even_region(heights[-1], run.plate_height, (lx, ly), size)
        if found is None:
            notes.append("nothing has eroded: no region to fit the erosion law on")
        else:
            result.regions = [found[0]]
    rho_s = run.scene["solid"]["density"]
    for region in result.regions:
        series = _region_series(run, result, region, rho_s)
        result.region_series.append(series)
        if "skipped" in series or "verdict" in series:
            reason = series.get("skipped") or series["verdict"]
            notes.append(f"erosion law for {region.label()}: {reason}")
    force_tau = run.plate_stress
    coupled = run.coupled
    result.numbers = {
        "sectors": list(grid), "sectors_requested": list(sectors),
        "lattice": list(shape[:2]),
        "plate_height_m": run.plate_height,
        "max_depth_m": float(run.plate_height - heights[-1].min()),
        "mean_depth_m": float(run.plate_height - heights[-1].mean()),
        "eroded_sectors_last": int(np.sum(heights[-1] < run.plate_height - 1e-12)),
        "region_units": "L0 (channel heights), as the thesis's 5.9",
        "wall_shear_mean_Pa_first_coupled": (float(wall_shear[np.argmax(coupled), 0])
                                             if coupled.any() else None),
        "wall_shear_mean_Pa_last": float(wall_shear[-1, 0]),
        "wall_shear_from_force_Pa_last": float(force_tau[-1]),
        "regions": [{k: v for k, v in s.items() if not isinstance(v, np.ndarray)}
                    for s in result.region_series],
        "thesis": {"tau_c_Pa": list(THESIS_TAU_C), "k_d_m2s_per_kg": list(THESIS_K_D)},
    }
    if found is not None:
        result.numbers["found_region_score_m"] = found[1]
    result.numbers["_force_tau"] = force_tau
    return result


# ------------------------------------------------------------------------------ figures

def plot_erosion(run: RunData, result: ErosionResult, map_rows: list[int], out: Path,
                 rigid_tau: float | None) -> dict[str, Path]:
    """Sector map with regions, stresses against depth, wall shear against time, regions."""
    return {**_plot_sectors(run, result, out), **_plot_stress_depth(run, result, map_rows, out),
            **_plot_wall_shear(run, result, out, rigid_tau), **_plot_regions(result, out)}


def _plot_sectors(run: RunData, result: ErosionResult, out: Path) -> dict[str, Path]:
    """The erosion depth per sector at the last window, with the regions."""
    paths = {}
    lx, ly, _ = run.lengths_l0
    hp = run.plate_height

    fig = Figure(figsize=(7.4, 3.9))
    ax = fig.subplots()
    depth = (hp - result.heights[-1]) / run.spacing
    image = ax.imshow(depth.T, origin="lower", extent=(0, lx, 0, ly), cmap="magma_r",
                      vmin=0, vmax=max(1.0, float(depth.max())), aspect="equal")
    for s, region in enumerate(result.regions):
        ax.add_patch(Rectangle((region.x0, region.y0), region.x1 - region.x0,
                               region.y1 - region.y0, fill=False, ec="tab:cyan", lw=2,
                               label=f"region {s + 1} ({region.source}): {region.label()}"))
    ax.set_xlabel("x [L0]")
    ax.set_ylabel("y [L0]")
    ax.set_title(f"erosion depth per sector ({result.sectors[0]} x {result.sectors[1]}) at "
                 f"t = {run.t_solid[-1]:.3f} s", fontsize=9)
    fig.colorbar(image, ax=ax, label="depth (h_p - h) [particles, dx]", shrink=0.8)
    if result.regions:
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.18))
    paths["sectors"] = save(fig, out / "erosion_sectors.png")
    return paths


def _plot_stress_depth(run: RunData, result: ErosionResult, map_rows: list[int], out: Path) -> dict[str, Path]:
    """The sectors' stresses against their height, and each detaching particle's."""
    paths = {}
    hp = run.plate_height

    fig = Figure(figsize=(11, 3.9))
    axes = fig.subplots(1, 3, sharey=True)
    names = ("tau_x", "tau_y", "sigma_z (fluid z)")
    for r in map_rows:
        h = result.heights[r].ravel() * 1e3
        for c in range(3):
            axes[c].plot(result.stress[r, ..., c].ravel(), h, ".", ms=3,
                         label=f"sectors, t = {run.t_solid[r]:.3f} s")
    det = run.detachments
    if len(det):
        z = (run.reference[det[:, DETACHMENT.particle].astype(np.int64), 2]
             + 0.5 * run.spacing) * 1e3
        stress = load_to_stress(det[:, DETACHMENT.load], run.spacing)
        for c in range(3):
            axes[c].plot(stress[:, c], z, "x", ms=3, color="0.4",
                         label="detaching particles at their rest height (load before "
                         "detachment)")
    for c in range(3):
        axes[c].set_xlabel(f"{names[c]} [Pa]")
        axes[c].set_xscale("symlog", linthresh=1.0)
        axes[c].axhline(hp * 1e3, color="k", lw=0.5, ls=":")
    axes[0].set_ylabel("sector height / particle top z [mm]")
    axes[0].legend(fontsize=6)
    paths["stress_depth"] = save(fig, out / "erosion_stress_depth.png")
    return paths


def _plot_wall_shear(run: RunData, result: ErosionResult, out: Path,
                     rigid_tau: float | None) -> dict[str, Path]:
    """The top layer's wall shear stress against time, with the force on the plate."""
    paths = {}

    fig = Figure(figsize=(6.4, 4.2))
    ax = fig.subplots()
    t = run.t_solid
    ws = result.wall_shear
    ax.plot(t, ws[:, 0], "k-", label="mean over the intact top layer")
    ax.plot(t, ws[:, 1], "-", color="tab:red", lw=0.8, label="minimum")
    ax.plot(t, ws[:, 2], "-", color="tab:blue", lw=0.8, label="maximum")
    ax.plot(t, result.numbers["_force_tau"], "--", color="tab:green", lw=1,
            label="total force on the plate / area")
    if rigid_tau is not None:
        ax.axhline(rigid_tau, color="tab:orange", ls=":", label=f"rigid wall {rigid_tau:.2f} Pa")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_xlabel("time since the solid started t [s]")
    ax.set_ylabel("streamwise wall shear stress tau_x [Pa]")
    ax.legend(fontsize=7)
    paths["wall_shear"] = save(fig, out / "erosion_wall_shear.png")
    return paths


def _plot_regions(result: ErosionResult, out: Path) -> dict[str, Path]:
    """Per region: its height against time and its erosion velocity against its stress."""
    paths = {}

    fitted = [s for s in result.region_series if "h_mean" in s]
    if fitted:
        fig = Figure(figsize=(10, 4.4 * len(fitted)))
        axes = fig.subplots(len(fitted), 2, squeeze=False)
        for k, s in enumerate(fitted):
            ax, bx = axes[k]
            ax.plot(s["t"], s["h_mean"] * 1e3, "k-", label="mean")
            ax.plot(s["t"], s["h_min"] * 1e3, "-", color="tab:red", lw=0.8, label="minimum")
            ax.plot(s["t"], s["h_max"] * 1e3, "-", color="tab:blue", lw=0.8, label="maximum")
            ax.set_xlabel("time since the solid started t [s]")
            ax.set_xlim(0.0, max(float(s["t"][-1]), 1e-12))
            ax.set_ylabel("sector height h [mm]")
            ax.set_title(f"region {k + 1}: {s['region']}", fontsize=8)
            ax.legend(fontsize=7)
            if "bin_v" in s:
                bx.plot(s["bin_tau"], s["bin_v"] * 1e3, "x", ms=7, label="time bins")
                fit = s.get("fit")
                if fit:
                    x = np.linspace(min(fit["tau_c"], np.nanmin(s["bin_tau"])),
                                    np.nanmax(s["bin_tau"]), 50)
                    bx.plot(x, fit["k_d"] * (x - fit["tau_c"]) * 1e3, "r-",
                            label=f"v = k_d (tau - tau_c): tau_c = {fit['tau_c']:.3g} +- "
                            f"{fit['tau_c_se']:.2g} Pa, k_d = {fit['k_d']:.3g} +- "
                            f"{fit['k_d_se']:.2g} m^2 s/kg")
                tc, kd = THESIS_TAU_C[0], THESIS_K_D[0]
                top = (float(np.nanmax(s["bin_tau"])) if np.isfinite(s["bin_tau"]).any()
                       else tc)
                xt = np.array([tc, max(tc, top)])
                bx.plot(xt, kd * (xt - tc) * 1e3, "k:",
                        label=f"thesis: tau_c = {tc} Pa, k_d = {kd} m^2 s/kg")
            bx.set_xlabel("region mean streamwise wall shear stress tau [Pa]")
            bx.set_ylabel("erosion velocity v_er [mm/s]")
            if bx.get_legend_handles_labels()[0]:
                bx.legend(fontsize=6, loc="upper center", bbox_to_anchor=(0.5, -0.2))
            else:
                bx.text(0.5, 0.5, "no time bins: nothing to fit", transform=bx.transAxes,
                        ha="center", fontsize=8)
            reason = s.get("skipped") or s.get("verdict")
            if reason:
                bx.set_title(reason if len(reason) < 100 else reason[:97] + "...", fontsize=6)
        paths["regions"] = save(fig, out / "erosion_law.png")
    return paths
