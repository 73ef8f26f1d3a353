"""The x-momentum budget of a channel over an immersed-boundary plate, and where it goes.

The box of a plate case is the plate's cells (0 <= z <= h_p) and the fluid above them. Three
things act on the fluid's streamwise momentum:

- the driving pressure gradient G, a body force on the **fluid outside the plate only**: the
  case selects ``meanVelocityForce`` on the cell zone ``fluid``, the cells above the plate's
  top face h_p (``coupler.foam.case``), and holds the bulk velocity there;
- the immersed-boundary force, a body force the option spreads inside the box within 1.5 cells
  of every active marker (the Roma kernel's support), so partly into the fluid above h_p and
  into the cells below the markers; its total is minus the force on the plate F_plate that the
  option records (``postProcessing/ibm/forces.dat``);
- the two no-slip walls of the box, the top wall and the bottom wall under the plate.

So in a steady state (or averaged over a statistically steady run) the box's momentum balance
is

    G V_fluid = F_plate + tau_top A + tau_bottom A,     V_fluid = A (lz - h_p),  A = lx ly,

with V_fluid the volume on which G acts, not the whole box: the fluid inside the plate is not
driven; what it carries comes from above and leaves through the markers or through the bottom
wall under the plate (tau_bottom, the leak of a plate that does not force all of its cells).
The wall stresses are OpenFOAM's own (the ``wallShearStress`` function object the case writer
adds, written at every written time), as the solver applies them: nu times the wall-normal
gradient through the first cell. :func:`momentum_balance` closes this at one written time;
the storage term d/dt of the box's momentum is left out, so it applies to steady runs.
:func:`plate_stress_ratio` uses the same balance step by step over a turbulent run: the option
holds the bulk velocity of the fluid above the plate, so G(t) h = tau_plate(t) + tau_top(t) at
every step (h = lz - h_p, the bottom wall's share left out), and the ratio tau_plate / tau_top
over a span comes with its standard error.

Inside the plate, :func:`plate_layers` gives per cell layer the plane-mean velocity, its rms
about that mean, and (for a steady flow without mean wall-normal velocity, as the laminar
plate) the x-force per unit volume the immersed boundary gives the layer, from the layer's
plane-mean balance f_k = -(G_k + nu d2<u>/dz2) discretised as the solver does (central
differences, a wall half a cell below the first centre). :func:`marker_layer_forces` splits
F_plate by *marker* layer, from the force of every marker that the option writes at every
written time (``postProcessing/ibm/markerForces_<time>.dat``). :func:`wall_budget` puts it
together for a turbulent run: the per-step ratio, and over the written times the plate's and
the whole lower boundary's stress over the top wall's, the bottom wall's share and the plane-
mean velocity of the plate's cell layers, each with its standard error.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coupler.channel.errors import StatsError
from coupler.channel.geometry import load_channel_geometry
from coupler.foam.errors import FoamError
from coupler.foam.fields import read_internal_field, read_patch_field, read_scalar_entry
from coupler.foam.records import pressure_gradient_series, read_ibm_base_drag, read_ibm_forces
from coupler.foam.times import TIME_TOLERANCE, time_directories, time_directory

__all__ = ["MomentumBalance", "PlateLayers", "averaging_time", "describe_wall_budget",
           "marker_layer_forces",
           "momentum_balance", "plate_layers", "plate_stress_ratio", "wall_budget",
           "wall_shear_stresses"]

#: OpenFOAM's patch names of the box's walls.
WALL_PATCHES = ("bottomWall", "topWall")


@dataclass(frozen=True)
class MomentumBalance:
    """The terms of G V_fluid = F_plate + (tau_top + tau_bottom) A at one time (non-dimensional,
    per unit fluid density; stresses positive when the fluid drags the wall downstream)."""

    time: float
    gradient: float  # G, the driving pressure gradient on the fluid outside the plate
    fluid_volume: float  # V_fluid = A (lz - h_p)
    area: float  # A = lx ly
    plate_force: float  # F_plate, the x-force of the fluid on the markers
    top_stress: float  # tau_top, OpenFOAM's wall shear stress, area mean
    bottom_stress: float  # tau_bottom, under the plate

    @property
    def driving(self) -> float:
        """G V_fluid."""
        return self.gradient * self.fluid_volume

    @property
    def imbalance(self) -> float:
        """(F_plate + tau_top A + tau_bottom A - G V_fluid) / (G V_fluid)."""
        held = self.plate_force + (self.top_stress + self.bottom_stress) * self.area
        return (held - self.driving) / self.driving

    @property
    def plate_stress(self) -> float:
        """F_plate / A: the markers' share of the lower boundary's stress."""
        return self.plate_force / self.area

    @property
    def lower_stress(self) -> float:
        """(F_plate + tau_bottom A) / A: all that holds the fluid back below it, the stress to
        compare with a rigid wall's (the bottom wall's share is the leak through the plate)."""
        return self.plate_stress + self.bottom_stress

    @property
    def bottom_share(self) -> float:
        """tau_bottom A / (F_plate + tau_bottom A): the part of the lower boundary's stress
        that goes through the plate to the bottom wall."""
        return self.bottom_stress / self.lower_stress


def _time_folder(case: Path, time: float | None) -> tuple[float, Path]:
    times = time_directories(case)
    if not times:
        raise StatsError(f"{case}: no written time")
    if time is None:
        return times[-1]
    folder = time_directory(case, time)
    if folder is None:
        raise StatsError(f"{case}: no written time {time:g} (latest {times[-1][0]:g})")
    return float(folder.name), folder


def wall_shear_stresses(case: str | Path, time: float | None = None) -> dict[str, float]:
    """Area-mean streamwise wall shear stress of each wall at a written time (default: the
    latest), from OpenFOAM's ``wallShearStress`` field: the drag of the fluid on the wall,
    positive downstream (OpenFOAM writes the stress of the wall on the fluid, -tau here).

    Raises
    ------
    StatsError
        If the case has no such time; FoamFileError if the field was not written there (a
        case written before the writer added the function object: rewrite it).
    """
    case = Path(case)
    _, folder = _time_folder(case, time)
    stresses = {}
    for patch in WALL_PATCHES:
        values = read_patch_field(folder / "wallShearStress", patch)
        stresses[patch] = -float(np.mean(np.atleast_2d(values)[:, 0]))  # uniform faces
    return stresses


def momentum_balance(case: str | Path, time: float | None = None,
                     forces: np.ndarray | None = None) -> MomentumBalance:
    """The box's x-momentum balance of a plate case at a written time (default: the latest).

    G from ``<time>/uniform/momentumSourceProperties``, F_plate from the option's record at
    that time (``forces``: that record, already read, for many times of one case), the wall
    stresses from :func:`wall_shear_stresses`.
    """
    case = Path(case)
    t, folder = _time_folder(case, time)
    g = load_channel_geometry(case)
    gradient = read_scalar_entry(folder / "uniform" / "momentumSourceProperties", "gradient")
    if forces is None:
        forces = read_ibm_forces(case)
    times = forces[:, 0]  # the rows at t (same_time, over the whole record at once)
    row = np.flatnonzero(np.abs(times - t) <= TIME_TOLERANCE * np.maximum(
        1.0, np.maximum(np.abs(times), abs(t))))
    if not row.size:
        raise StatsError(f"{case}: the option's force record has no step at t = {t:g}")
    stress = wall_shear_stresses(case, t)
    area = g.lx * g.ly
    return MomentumBalance(t, gradient, area * (g.top_z - g.bottom_z), area,
                           float(forces[row[-1], 1]), stress["topWall"], stress["bottomWall"])


@dataclass(frozen=True)
class PlateLayers:
    """Per cell layer of the box (k = 0 at the bottom wall), at one written time.

    ``mean`` and ``rms`` are (nz, 3): the plane mean of each velocity component and the rms
    about it; ``force`` (nz,) the steady layer budget's immersed-boundary x-force per unit
    volume on the fluid (negative where it holds the fluid back); ``plate_layers`` the cell
    layers inside the plate (k < plate_layers).
    """

    time: float
    z: np.ndarray
    mean: np.ndarray
    rms: np.ndarray
    force: np.ndarray
    plate_layers: int


def plate_layers(case: str | Path, time: float | None = None) -> PlateLayers:
    """The velocity and the immersed-boundary force per cell layer at a written time (default:
    the latest), inside the plate and above it."""
    case = Path(case)
    t, folder = _time_folder(case, time)
    g = load_channel_geometry(case)
    u = read_internal_field(folder / "U", g.n_cells).reshape(g.nz, g.ny * g.nx, 3)
    mean = u.mean(axis=1)
    rms = np.sqrt(((u - mean[:, None, :]) ** 2).mean(axis=1))
    inside = round(g.bottom_z / g.dx)
    gradient = read_scalar_entry(folder / "uniform" / "momentumSourceProperties", "gradient")
    ux = mean[:, 0]
    # face gradients: the walls half a cell beyond the first and last centres (u = 0 there)
    faces = np.concatenate([[ux[0] / (0.5 * g.dx)], np.diff(ux) / g.dx, [-ux[-1] / (0.5 * g.dx)]])
    viscous = g.nu * np.diff(faces) / g.dx
    driving = np.where(np.arange(g.nz) >= inside, gradient, 0.0)
    return PlateLayers(t, g.z, mean, rms, -(driving + viscous), inside)


def marker_layer_forces(case: str | Path, time: float | None = None,
                        option: str = "ibm") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The force of the fluid on the markers per marker layer at a written time (default: the
    latest): (heights of the layers, x-force of each layer's markers, active markers in each),
    from the option's ``postProcessing/<option>/markerForces_<time>.dat``; layers are the
    markers' distinct heights (1e-9 apart), lowest first.

    Raises
    ------
    StatsError
        If the option wrote no marker forces at that time (an option built before it wrote
        them, or no active marker).
    """
    case = Path(case)
    _, folder = _time_folder(case, time)
    path = case / "postProcessing" / option / f"markerForces_{folder.name}.dat"
    if not path.is_file():
        raise StatsError(f"{path}: no marker forces at t = {folder.name} (rebuild the option: "
                         "bash workflows/build_fvoptions.sh)")
    data = np.atleast_2d(np.loadtxt(path, comments="#"))
    levels, layer = np.unique(np.round(data[:, 2], 9), return_inverse=True)
    return (levels, np.bincount(layer, weights=data[:, 3]),
            np.bincount(layer, weights=data[:, 6]).astype(int))


def plate_stress_ratio(case: str | Path, t_from: float, t_to: float | None = None,
                       batches: int = 8, sample: float = 0.05, with_base: bool = False,
                       forces: np.ndarray | None = None,
                       gradient: tuple[np.ndarray, np.ndarray] | None = None) -> dict:
    """The plate's stress over the top wall's, tau_plate / tau_top, over t_from < t <= t_to
    (default: to the end), with its standard error, and the statistics of G h, the two walls'
    stresses together (``pressure_gradient``: its mean, standard deviation, integral time,
    standard error and the averaging time for a standard error of 1.5 % of it).
    ``with_base``: the plate's markers and the fluid's drag on the wall under the plate
    together (the option's base drag record), the whole lower boundary, so that the top wall
    is the top wall alone; over the steps that
    record covers (``window`` says which: a run continued by an option that records it covers
    its continuation only). ``forces``, ``gradient``: the option's record and the logs'
    pressure gradient series, already read (for several ratios of one case).

    Per solver step tau_plate = F_x / A (the option's force record) and the mean pressure
    gradient G (the solver's logs); the top wall's stress is G h - tau_plate (h the fluid's
    height above the plate). A plate that moves (a coupled one) counts its whole streamwise
    drag, form drag included. Two error estimates, the larger kept as ``standard_error``:
    batch means (the span cut into ``batches`` equal parts; valid when a part is longer than
    the wall stress's correlation time; 4 batches given as a check) and the autocorrelation of
    the instantaneous ratio sampled every ``sample`` time units
    (:func:`coupler.timeseries.mean_with_error`).

    Raises
    ------
    StatsError
        When the span holds fewer than 4 samples or no step.
    """
    from coupler.timeseries import mean_with_error

    case = Path(case)
    g = load_channel_geometry(case)
    area, height = g.lx * g.ly, g.top_z - g.bottom_z
    forces = read_ibm_forces(case) if forces is None else forces
    t_g, grad = pressure_gradient_series(case) if gradient is None else gradient
    t = forces[:, 0]
    end = t[-1] if t_to is None else t_to
    sel = (t > t_from + 1e-9) & (t <= end + 1e-9)
    if with_base:  # the steps the base record covers (a run continued by a newer option)
        base = read_ibm_base_drag(case)
        sel &= (t >= base[0, 0] - 1e-9) & (t <= base[-1, 0] + 1e-9)
        t_from = max(t_from, float(base[0, 0]) - 1e-9) if sel.any() else t_from
    if sel.sum() < 2 or t_g.size == 0:
        raise StatsError(f"{case}: no solver steps with forces and a pressure gradient in "
                         f"{t_from:g} < t <= {end:g}")
    t, tau = t[sel], forces[sel, 1] / area
    if with_base:
        tau = tau + np.interp(t, base[:, 0], base[:, 1]) / area
    g_at = np.interp(t, t_g, grad) * height
    dt = np.diff(t, prepend=t_from)
    out: dict = {"window": [float(t_from), float(t[-1])], "steps": int(t.size),
                 "fluid_height": float(height), "area": float(area)}
    for n in sorted({batches, 4}):
        edges = np.linspace(t_from, t[-1] + 1e-12, n + 1)
        ratios = []
        for a, b in itertools.pairwise(edges):
            m = (t > a) & (t <= b)
            tp = np.sum(tau[m] * dt[m]) / np.sum(dt[m])
            gb = np.sum(g_at[m] * dt[m]) / np.sum(dt[m])
            ratios.append(tp / (gb - tp))
        out[f"batch_ratios_{n}"] = [float(r) for r in ratios]
        out[f"standard_error_{n}"] = float(np.std(ratios, ddof=1) / math.sqrt(n))
    tp = np.sum(tau * dt) / np.sum(dt)
    gm = np.sum(g_at * dt) / np.sum(dt)
    out["tau_plate"], out["tau_top"] = float(tp), float(gm - tp)
    out["ratio"] = float(tp / (gm - tp))
    grid = np.arange(t_from, t[-1], sample)
    if grid.size < 4:
        raise StatsError(f"{case}: {t_from:g} < t <= {t[-1]:g} holds {grid.size} samples of "
                         f"{sample:g}; at least 4 are needed for an error")
    series = mean_with_error(np.interp(grid, t, tau / (g_at - tau)), sample)
    out["instantaneous_ratio_sd"] = series["sd"]
    out["integral_time"] = series["integral_time"]
    out["standard_error_autocorrelation"] = series["standard_error"]
    # averaging time for a standard error of 1 % of the ratio
    out["time_for_1_percent_error"] = averaging_time(series, 0.01, out["ratio"])
    out["standard_error"] = max(out[f"standard_error_{batches}"], series["standard_error"])
    # the sum of the two walls' stresses, G h: the reference that cannot wander from one wall
    # to the other; how long a run its mean needs sets the cost of comparing through it
    total = mean_with_error(np.interp(grid, t, g_at), sample)
    out["pressure_gradient"] = {
        "g_h": total["mean"], "sd": total["sd"], "integral_time": total["integral_time"],
        "standard_error": total["standard_error"],
        "time_for_1_5_percent_error": averaging_time(total, 0.015, total["mean"])}
    return out


def averaging_time(series: dict, share: float, value: float) -> float:
    """The averaging time for a standard error of ``share`` of ``value``, from a
    :func:`~coupler.timeseries.mean_with_error` series: 2 T sd^2 / (share value)^2."""
    return float(2 * series["integral_time"] * (series["sd"] / (share * value)) ** 2)


#: the span of the blocks whose means :func:`wall_budget` lists [T0]
BLOCK = 15.0


def wall_budget(case: str | Path, t_from: float) -> dict:
    """The momentum budget of a plate case from ``t_from`` on: :func:`plate_stress_ratio`
    per step, and at the written times after ``t_from`` the plate / top-wall and the lower
    boundary (plate + bottom wall) / top-wall stress ratios, the bottom wall's share of the
    lower boundary's stress and the plane-mean u of each of the plate's cell layers (bottom
    first), each a mean with its standard error (neighbouring written times may be
    correlated: each series' own integral time, :func:`coupler.timeseries.mean_with_error`;
    from 4 written times on); and the lower boundary / top wall's mean over each :data:`BLOCK`
    T0 from ``t_from`` (how far the ratio wanders: in a small box the two walls' stresses
    drift apart for tens of T0)."""
    from coupler.timeseries import mean_with_error

    case = Path(case)
    forces = read_ibm_forces(case)  # once: every written time's F_plate is a row of it
    records = {"forces": forces, "gradient": pressure_gradient_series(case)}
    ratio = plate_stress_ratio(case, t_from, **records)
    try:  # the option's record of the base wall's drag (protocol 3 on): the steps it covers
        lower = plate_stress_ratio(case, t_from, with_base=True, **records)
    except (FoamError, StatsError):
        lower = None
    times = [t for t, _ in time_directories(case) if t > t_from + 1e-9]
    series: dict[str, list[float]] = {"bottom_share": [], "plate_over_top": [],
                                      "lower_over_top": []}
    interior = []
    for t in times:
        balance = momentum_balance(case, t, forces)
        layers = plate_layers(case, t)
        series["bottom_share"].append(balance.bottom_share)
        series["plate_over_top"].append(balance.plate_stress / balance.top_stress)
        series["lower_over_top"].append(balance.lower_stress / balance.top_stress)
        interior.append(layers.mean[:layers.plate_layers, 0])
    out = {"case": str(case), "averaged_from": t_from,
           "stress_ratio": {k: ratio[k] for k in ("ratio", "standard_error", "tau_plate",
                                                   "tau_top", "integral_time", "window")},
           "pressure_gradient": ratio["pressure_gradient"],
           # per step the top wall's stress is G h - tau_plate: with a no-slip base under the
           # plate, the top wall and the bottom wall together (lower_stress_ratio: the top alone)
           "stress_ratio_top": "G h - tau_plate (top wall + bottom wall under the plate)",
           "snapshots": len(times)}
    if lower is not None:
        out["lower_stress_ratio"] = {k: lower[k] for k in ("ratio", "standard_error",
                                                           "integral_time", "window")}
    if len(times) >= 4:
        spacing = float(np.mean(np.diff(times)))
        stats = {k: mean_with_error(np.array(v), spacing) for k, v in series.items()}
        u = np.array(interior)
        per_layer = [mean_with_error(u[:, k], spacing) for k in range(u.shape[1])]
        out.update(snapshot_spacing=spacing,
                   bottom_share=stats["bottom_share"]["mean"],
                   bottom_share_se=stats["bottom_share"]["standard_error"],
                   snapshot_plate_over_top=stats["plate_over_top"]["mean"],
                   snapshot_plate_over_top_se=stats["plate_over_top"]["standard_error"],
                   snapshot_lower_over_top=stats["lower_over_top"]["mean"],
                   snapshot_lower_over_top_se=stats["lower_over_top"]["standard_error"],
                   interior_u_per_layer_bottom_first=[m["mean"] for m in per_layer],
                   interior_u_se=[m["standard_error"] for m in per_layer])
        written, ratios = np.array(times), np.array(series["lower_over_top"])
        block = np.floor((written - t_from - 1e-9) / BLOCK)
        out["lower_over_top_blocks"] = {
            "span": BLOCK, "starts": [float(t_from + BLOCK * k) for k in np.unique(block)],
            "means": [float(ratios[block == k].mean()) for k in np.unique(block)]}
    return out


def describe_wall_budget(out: dict) -> str:
    """One line of :func:`wall_budget`'s result."""
    r = out["stress_ratio"]
    line = (f"{out['case']}: plate / top wall {r['ratio']:.3f} +- {r['standard_error']:.3f} "
            f"per step over t = {r['window'][0]:g}-{r['window'][1]:g}")
    if "lower_stress_ratio" in out:
        lower = out["lower_stress_ratio"]
        line += (f", lower boundary / top wall {lower['ratio']:.3f} +- "
                 f"{lower['standard_error']:.3f} per step over t = {lower['window'][0]:g}-"
                 f"{lower['window'][1]:g}")
    g = out["pressure_gradient"]
    line += (f"; G h = {g['g_h']:.5g} +- {g['standard_error']:.2g} (sd {g['sd'] / g['g_h']:.1%}, "
             f"integral time {g['integral_time']:.2g}: 1.5 % needs "
             f"{g['time_for_1_5_percent_error']:.3g})")
    if "snapshot_plate_over_top" in out:
        line += (f"; at {out['snapshots']} written times plate / top "
                 f"{out['snapshot_plate_over_top']:.3f} +- {out['snapshot_plate_over_top_se']:.3f}"
                 f", lower boundary / top {out['snapshot_lower_over_top']:.3f} +- "
                 f"{out['snapshot_lower_over_top_se']:.3f}, bottom wall's share "
                 f"{out['bottom_share']:+.2%}, interior u (bottom layer first) "
                 + " ".join(f"{v:+.3f}" for v in out["interior_u_per_layer_bottom_first"]))
    return line
