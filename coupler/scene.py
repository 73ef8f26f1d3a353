"""Scene files: the TOML schema of an erosim run, its defaults and its validation.

A scene is a TOML file with the sections below. Every key has a default set here, so a scene
names only what differs; ``base = "other.toml"`` at the top starts from another scene and
states what differs from it (``peridynamics.schema`` says how bases merge). Loading validates
everything in one pass before anything runs; an error names the file, the section and key, the
value found and what was expected. The key table of ``docs/scenes.md`` is made from ``SCHEMA``
(``python -m coupler.scene_doc docs/scenes.md``).

The ``[solid]`` section is the standalone solid scenes' ``[solid]`` (``peridynamics.scene``):
one set of keys and defaults for both.

All fluid quantities are non-dimensional: lengths by the channel height scale L0, velocities by
the bulk velocity U0, times by T0 = L0/U0, so the bulk velocity is 1 and nu = 1/Re.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from coupler.scaling import damping_from_number
from peridynamics.scene import SOLID_KEYS
from peridynamics.schema import (
    NUMBER,
    Key,
    SceneError,
    merge_base,
    read_scene_file,
    type_name,
    validate_sections,
)

__all__ = ["SCHEMA", "Key", "Scene", "SceneError", "load_scene", "scene_from_dict",
           "schema_markdown", "z_faces"]


def _positive(v: Any) -> bool:
    return v > 0


def _at_least_one(v: Any) -> bool:
    return v >= 1


def _positive_int(v: Any) -> bool:
    return isinstance(v, int) and v >= 1


_NUM = NUMBER

#: The schema: section -> key -> Key. Defaults give a small laminar channel.
SCHEMA: dict[str, dict[str, Key]] = {
    "scene": {
        "name": Key(str, "channel", "short name of the scene, used in logs and outputs"),
        "description": Key(str, "", "one line saying what the scene is for"),
    },
    "domain": {
        "lx": Key(_NUM, 1.0, "streamwise box length (periodic), in channel heights", _positive, "> 0"),
        "ly": Key(_NUM, 0.5, "spanwise box width (periodic), in channel heights", _positive, "> 0"),
        "lz": Key(_NUM, 1.0, "wall-normal height between the walls (1 for the rigid channel)",
                  _positive, "> 0"),
        "nx": Key(int, 8, "cells in x", _positive_int, "an integer >= 1"),
        "ny": Key(int, 4, "cells in y", _positive_int, "an integer >= 1"),
        "nz": Key(int, 8, "cells in z", _positive_int, "an integer >= 1"),
        "wall_grading": Key(_NUM, 1.0, "a body-fitted channel's cells in z graded towards both "
                            "walls: the middle cells' height over the wall cells' (1: uniform "
                            "cubes; > 1: the wall-resolved reference of a channel, no plate; "
                            "its G only, erosim stats needs uniform cells)", _at_least_one,
                            ">= 1"),
    },
    "flow": {
        "reynolds_bulk": Key(_NUM, 100.0, "bulk Reynolds number U0 h_c / nu (thesis: 4500)",
                             _positive, "> 0"),
        "initial": Key(str, "thesis", "initial velocity: 'thesis' (eq. 4.18), 'laminar' (parabola), "
                       "'uniform' (plug u = 1), 'rest', or 'state' (from initial_state)",
                       choices=("thesis", "laminar", "uniform", "rest", "state")),
        "perturbation_y": Key(_NUM, 6.0, "A_y of eq. 4.18 (spanwise perturbation amplitude)"),
        "perturbation_z": Key(_NUM, 1.0, "A_z of eq. 4.18 (wall-normal perturbation amplitude)"),
        "noise_amplitude": Key(_NUM, 0.0, "amplitude of seeded uniform random noise added to every "
                               "velocity component of the initial field (breaks the x-invariance "
                               "of eq. 4.18 so that turbulence develops sooner)",
                               lambda v: v >= 0, ">= 0"),
        "noise_seed": Key(int, 1, "seed of that noise"),
        "initial_state": Key(str, "", "path of a saved flow state (.npz, see workflows/states/), "
                             "relative to the scene file that states it; used when initial = "
                             "'state'", path=True),
    },
    "time": {
        "end_time": Key(_NUM, 10.0, "simulated time to stop at, in T0", _positive, "> 0"),
        "max_courant": Key(_NUM, 0.5, "maximum Courant number for the adjustable time step",
                           lambda v: 0 < v <= 1.0, "in (0, 1]"),
        "initial_dt": Key(_NUM, 1e-3, "first time step, in T0 (then set by max_courant)",
                          _positive, "> 0"),
        "max_dt": Key(_NUM, 0.05, "upper bound of the time step, in T0", _positive, "> 0"),
        "write_interval": Key(_NUM, 1.0, "simulated time between written fields", _positive, "> 0"),
        "purge_write": Key(int, 0, "keep only this many written times (0 keeps all)",
                           lambda v: v >= 0, ">= 0"),
    },
    "solver": {
        "outer_correctors": Key(int, 1, "PIMPLE outer correctors", _positive_int, ">= 1"),
        "pressure_correctors": Key(int, 2, "PIMPLE pressure correctors (PISO loops)",
                                   _positive_int, ">= 1"),
        "pressure_solver": Key(str, "GAMG", "linear solver for p: GAMG or PCG",
                               choices=("GAMG", "PCG")),
        "pressure_tolerance": Key(_NUM, 1e-6, "absolute tolerance of the final p solve",
                                  _positive, "> 0"),
        "velocity_tolerance": Key(_NUM, 1e-6, "absolute tolerance of the U solve", _positive, "> 0"),
    },
    "plate": {
        "enabled": Key(bool, False, "an immersed-boundary plate on the bottom wall (rigid unless "
                       "coupled): markers fill 0 <= z <= height, one per fluid cell"),
        "height": Key(_NUM, 0.125, "plate thickness h_p in channel heights, a whole number of "
                      "cells (thesis: 0.125 = 12 cells of 0.0104)", _positive, "> 0"),
        "solid_layers": Key(int, None, "particles through the plate's thickness (coupled): the "
                            "solid spacing is height / solid_layers; unset: one per fluid cell "
                            "(the fluid's lattice); more gives a finer lattice than the fluid "
                            "grid (thesis: 12 under 0.125)", _positive_int,
                            "an integer >= height / dx"),
        "walls": Key(str, "bottom", "where the plate lies: 'bottom' (on the bottom wall) or "
                     "'both' (a rigid plate on each wall, the top one the bottom's mirror: a "
                     "channel whose two walls are immersed, against the body-fitted channel "
                     "of its fluid height through the mean pressure gradient G)",
                     choices=("bottom", "both")),
        "forcing": Key(str, "every_layer", "which of a rigid plate's markers force the flow: "
                       "'every_layer', or 'as_coupled' (as a coupled plate at rest forces: "
                       "[coupling] marker_layers, held_interior_from and "
                       "held_interior_components say which; the others are written inactive)",
                       choices=("every_layer", "as_coupled")),
        "velocity": Key(list, [0.0, 0.0, 0.0], "velocity of the rigid plate's markers [u, v, w] "
                        "(a translating plate gives Couette-Poiseuille flow)", items=_NUM,
                        length=(3,)),
        "iterations": Key(int, 4, "multidirect forcing iterations per time step (erosim bench: "
                          "no-slip residual 1.8e-2, 1.0e-2, 6.5e-3 U_b at 2, 3, 4 for the same "
                          "cost on small plates, +3 % per iteration at the thesis's size)",
                          _positive_int, "an integer >= 1"),
        "predictor": Key(str, "solve", "u* for the forcing: 'solve' (momentum predictor without "
                         "the IBM force) or 'jacobi' (one Jacobi sweep, cheaper)",
                         choices=("solve", "jacobi")),
        "initial_guess": Key(str, "predicted", "where the solver's momentum predictor starts: "
                             "'predicted' (u* + du, the option's own answer, so that the solve "
                             "takes no sweep) or 'previous' (the previous step's velocity)",
                             choices=("predicted", "previous")),
        "markers": Key(str, "file", "where the markers come from: 'file' (a rigid or translating "
                       "plate written with the case) or 'coupler' (each coupling window)",
                       choices=("file", "coupler")),
        "interface_offset": Key(_NUM, 0.0, "shift of the surface markers (those the fluid sees) "
                                "into the plate (-z), in fluid cell widths: 0 leaves them at the "
                                "centres of the plate's top cells (half a cell below its top face "
                                "h_p), > 0 moves them deeper (the thesis's retraction, 3.3.2), "
                                "< 0 towards the fluid (docs/physics.md, 'The effective wall'); "
                                "rigid and coupled plates",
                                lambda v: -1 < v < 1, "in (-1, 1) (less than one cell)"),
        "base": Key(str, "no_slip", "the fluid's bottom wall under the plate (z = 0, inside it): "
                    "'no_slip' (a wall, which the fluid inside the plate drags on: part of the "
                    "plate's stress leaks to it) or 'slip' (no shear: the markers carry the "
                    "whole stress the flow exerts; docs/physics.md, 'The fluid inside the "
                    "plate')", choices=("no_slip", "slip")),
    },
    "units": {
        "length": Key(_NUM, 0.1, "L0 [m]: the length scale (channel height; thesis 0.1)",
                      _positive, "> 0"),
        "velocity": Key(_NUM, 0.5, "U0 [m/s]: the bulk velocity (thesis 0.5)", _positive, "> 0"),
        "fluid_density": Key(_NUM, 1000.0, "rho_f [kg/m^3] (thesis 1000)", _positive, "> 0"),
    },
    "solid": SOLID_KEYS,  # shared with the standalone solid scenes (peridynamics.scene)
    "coupling": {
        "enabled": Key(bool, False, "two-way coupling with the peridynamic plate (needs [plate])"),
        "window_steps": Key(int, 10, "fluid steps per coupling window", _positive_int, ">= 1"),
        "scheme": Key(str, "serial-explicit", "how a window advances the two solvers: "
                      "'serial-explicit' (the fluid, then the solid with the loads of that "
                      "window) or 'parallel-explicit' (both at once, the solid one window "
                      "behind, on the loads of the window before)",
                      choices=("serial-explicit", "parallel-explicit"),
                      renamed={"serial": "serial-explicit", "parallel": "parallel-explicit"}),
        "spinup_windows": Key(int, 0, "fluid-only windows first (rigid plate at rest)",
                              lambda v: v >= 0, ">= 0"),
        "checkpoint_every": Key(int, 10, "windows between checkpoints of all three processes",
                                _positive_int, ">= 1"),
        "marker_layers": Key(int, 1, "particle layers under the exposed surface that force the "
                             "flow (thesis: the interface points, 1); 0 makes every particle "
                             "a marker (the solid's interior then fights the incompressible "
                             "fluid inside it, unstable in explicit coupling)",
                             lambda v: v >= 0, ">= 0"),
        "held_interior_from": Key(int, 0, "with marker_layers > 0: the markers that many fluid "
                                  "cells or more below the exposed surface force the flow too, "
                                  "holding the fluid inside the plate to the solid (0: none, "
                                  "the interior fluid free, the thesis's forcing; 2: every layer "
                                  "but the one under the surface, so the surface markers' "
                                  "kernel and the interior's share no cell centre; "
                                  "docs/physics.md, 'The fluid inside the plate')",
                                  lambda v: v >= 0, ">= 0"),
        "held_interior_components": Key(str, "all", "what the held interior's markers hold: "
                                        "'all' (the whole velocity) or 'tangential' (x and y "
                                        "only, the wall-normal velocity left free, so the "
                                        "interior stays open to wall-normal motion)",
                                        choices=("all", "tangential")),
        "marker_velocity": Key(str, "displacement", "marker velocity for the fluid: "
                               "'displacement' (the particles' displacement over the last "
                               "window / its duration) or 'particle' (the particles' velocity "
                               "at the window's end, which carries the lattice's vibration)",
                               choices=("displacement", "particle")),
        "load_ramp_windows": Key(int, 0, "coupled windows over which the solid's loads rise "
                                 "from 1/N to all of the fluid's after the spin-up, so that the "
                                 "plate is loaded gradually instead of released at once under "
                                 "the flow (0: at once, as the thesis); the fluid still gets "
                                 "the markers' motion in full", lambda v: v >= 0, ">= 0"),
        "load_relaxation": Key(_NUM, 1.0, "omega of b = omega b_fluid + (1 - omega) b_previous "
                               "(1: the loads as the fluid gives them; below 1 damps the explicit "
                               "coupling's added-mass instability at the cost of a lag of about "
                               "1/omega windows)", lambda v: 0 < v <= 1, "in (0, 1]"),
        "added_mass": Key(_NUM, 4.0, "added-mass coefficient C_a: the particles the fluid loads "
                          "get the inertia rho_s + C_a rho_f, and their loads carry C_a rho_f "
                          "times the acceleration the fluid saw (a correction of the explicit "
                          "coupling's lag, exact at constant acceleration; the fluid a marker "
                          "drags weighs 1 to 8 rho_f dx^3). It delays the added-mass instability "
                          "of light solids but does not remove the lag's feeding of the solid's "
                          "fastest modes: keep windows short (omega dt_window < 0.6, omega the "
                          "fastest motion the markers show) or the plate damped "
                          "(docs/coupling.md, 'Two limits of explicit coupling'); 0 switches "
                          "it off",
                          lambda v: v >= 0, ">= 0"),
        "stop_when_eroded_through": Key(bool, True, "end the run when a column of the plate has "
                                        "eroded down to the anchored layers (the erosion depth "
                                        "reached the plate's thickness, as the thesis stops)"),
        "remove_mean_normal_load": Key(bool, True, "subtract the plate-mean wall-normal load "
                                       "(the undetermined pressure level of a closed "
                                       "incompressible channel; needed for stable explicit "
                                       "coupling); false gives the solid the exact reaction"),
        "solid_load": Key(str, "markers", "what the solid carries: 'markers', the reaction to "
                          "the markers' forces; 'lower_boundary', that plus the drag of the "
                          "fluid inside the plate on the wall under it, spread evenly over the "
                          "active markers (that fluid is the model's: a free interior, pushed "
                          "back by the surface markers' kernel and held by the wall, makes the "
                          "markers carry more than the flow exerts, 7 % on the reduced scene's "
                          "wall at rest; the two together are the flow's drag on the plate)",
                          choices=("markers", "lower_boundary")),
        "wall_motion": Key(str, "follows", "what the fluid sees of the plate: 'follows', the "
                           "markers at the particles, moving with them; 'fixed', the markers at "
                           "the particles' rest positions, at rest, less the eroded particles' "
                           "(a one-way wall: the solid still takes the flow's loads; for a "
                           "stiff solid whose deformation the flow cannot tell from none)",
                           choices=("follows", "fixed")),
        "growth_factor": Key(_NUM, 10.0, "the growth watch stops a run when, over the last "
                             "growth_windows coupled windows (or any block up to 8 times as long), the "
                             "kinetic energy of the undamaged particles rises above this factor "
                             "times its largest value before them, or the median no-slip "
                             "residual likewise while that energy grew by its square root (an "
                             "oscillation that explicit coupling feeds "
                             "but that grows too slowly to jump past the horizon in one window); "
                             "a plate loaded from rest grows 4x at most, the stable runs of "
                             "erosim bench below 3", lambda v: v > 1, "> 1"),
        "growth_windows": Key(int, 20, "the shortest block of coupled windows the growth watch "
                              "compares with all windows before it (longer than the plate's "
                              "fundamental period in windows keeps a whole oscillation in a "
                              "block); 0 switches the watch off", lambda v: v >= 0, ">= 0"),
    },
    "exchange": {
        "transport": Key(str, "socket", "fluid-coupler channel: 'socket' (Unix domain socket) or "
                         "'file' (frame files, for file systems shared between machines)",
                         choices=("socket", "file")),
        "address": Key(str, "exchange/fluid.sock", "socket path, relative to the case folder"),
        "directory": Key(str, "exchange", "frame folder for transport 'file', relative to the case"),
        "timeout": Key(_NUM, 600.0, "seconds either side waits for the other before giving up",
                       _positive, "> 0"),
    },
    "parallel": {
        "ranks": Key(int, 1, "MPI ranks for the fluid (overridden by --np)", _positive_int, ">= 1"),
        "method": Key(str, "simple",
                      "decomposition method: simple or hierarchical (Debian's scotch is a stub)",
                      choices=("simple", "hierarchical")),
    },
}


@dataclass
class Scene:
    """A validated scene: ``values[section][key]`` with every default filled in."""

    values: dict[str, dict[str, Any]]
    source: Path | None = None
    raw: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, section: str) -> dict[str, Any]:
        return self.values[section]

    @property
    def name(self) -> str:
        return self.values["scene"]["name"]

    @property
    def cell_size(self) -> float:
        """The uniform cell size dx = dy = dz."""
        d = self.values["domain"]
        return d["lx"] / d["nx"]

    @property
    def z_faces(self) -> np.ndarray:
        """The nz + 1 cell faces' heights: uniform, or graded towards both walls
        (``[domain] wall_grading``, blockMesh's two halves of geometric growth)."""

        d = self.values["domain"]
        return z_faces(d["lz"], d["nz"], d["wall_grading"])

    @property
    def ncells(self) -> int:
        d = self.values["domain"]
        return d["nx"] * d["ny"] * d["nz"]

    @property
    def nu(self) -> float:
        """Non-dimensional kinematic viscosity 1/Re."""
        return 1.0 / self.values["flow"]["reynolds_bulk"]

    def digest(self) -> str:
        """A hash of the validated values: equal scenes give equal digests."""
        text = repr(sorted((s, sorted(v.items())) for s, v in self.values.items()))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def resolve(self, path: str) -> Path:
        """A path from the scene, relative to the scene file's folder."""
        p = Path(path)
        if not p.is_absolute() and self.source is not None:
            p = self.source.parent / p
        return p


def scene_from_dict(raw: dict[str, Any], source: Path | None = None,
                    check_files: bool = True) -> Scene:
    """Validate a scene given as a nested dict (as read from TOML).

    A ``base`` in ``raw`` is read relative to ``source``'s folder (the current folder without
    one). ``check_files=False`` skips the existence of files the scene names (for a scene read
    back from a case that has used them already). Errors name ``source`` when it is given.
    """
    merged, origins = merge_base(raw, source, SCHEMA)
    return _validated(merged, origins, source, source, check_files)


def _validated(raw: dict[str, Any], origins: dict, source: Path | None,
               label: Path | str | None, check_files: bool) -> Scene:
    values = validate_sections(raw, SCHEMA, origins, label)
    try:
        _damping_from_number(values, raw)
    except SceneError as exc:
        raise SceneError(f"{label}: {exc}" if label else str(exc)) from None
    scene = Scene(values=values, source=source, raw=raw)
    try:
        _check_consistency(scene, check_files)
    except SceneError as exc:
        raise SceneError(f"{label}: {exc}" if label else str(exc)) from None
    return scene


def _damping_from_number(values: dict[str, dict[str, Any]], raw: dict[str, Any]) -> None:
    """``[solid] damping_number`` (Phic) sets ``damping`` (c in SI, :mod:`coupler.scaling`).

    A file that states one of the two replaces its bases' statement of the other
    (``peridynamics.schema.ALTERNATIVE_KEYS``); both in one file are refused, unless they agree
    (a scene read back from its case holds both, the one derived from the other).
    """
    solid = values["solid"]
    given = raw.get("solid", {}) if isinstance(raw.get("solid"), dict) else {}
    if solid["damping_number"] is None:
        return
    u = values["units"]
    derived = damping_from_number(solid["damping_number"], solid["density"], u["velocity"],
                                  u["length"])
    if "damping" in given and not math.isclose(solid["damping"], derived, rel_tol=1e-12):
        raise SceneError(f"[solid] damping = {solid['damping']!r} and damping_number = "
                         f"{solid['damping_number']!r} both given: state the damping one "
                         "way (damping in kg/(m^3 s), or damping_number, Phic)")
    solid["damping"] = derived


def z_faces(lz: float, nz: int, grading: float = 1.0) -> np.ndarray:
    """Heights of the nz + 1 faces of a channel lz high: uniform for ``grading`` 1, else as
    blockMesh grades ``((0.5 0.5 grading) (0.5 0.5 1/grading))``: each half's nz/2 cells grow
    geometrically from the wall, the last ``grading`` times the first."""
    if grading == 1.0:
        return np.linspace(0.0, lz, nz + 1)
    half = nz // 2
    sizes = grading ** (np.arange(half) / (half - 1)) if half > 1 else np.ones(1)
    lower = np.concatenate([[0.0], np.cumsum(sizes)]) * (0.5 * lz / sizes.sum())
    return np.concatenate([lower, lz - lower[-2::-1]])


def _check_consistency(scene: Scene, check_files: bool = True) -> None:
    d = scene["domain"]
    dx, dy, dz = d["lx"] / d["nx"], d["ly"] / d["ny"], d["lz"] / d["nz"]
    # 1e-9 relative: the grid spacings are ratios of user decimals, so equal spacings agree to
    # round-off; anything larger is a real non-cubic cell.
    graded = d["wall_grading"] != 1.0
    if graded and (scene["plate"]["enabled"] or scene["coupling"]["enabled"] or d["nz"] % 2):
        raise SceneError(f"[domain] wall_grading = {d['wall_grading']:g} grades a body-fitted "
                         "channel: it needs [plate] enabled = false, [coupling] enabled = false "
                         f"and an even nz (found nz = {d['nz']}); the immersed boundary needs "
                         "uniform cubes")
    if graded:
        wall = float(z_faces(d["lz"], d["nz"], d["wall_grading"])[1])
        if dx / wall > 4.0:
            raise SceneError(
                f"[domain] wall_grading = {d['wall_grading']:g} makes the wall cells {wall:.4g} "
                f"high, {dx / wall:.2g} times flatter than wide (dx = {dx:.4g}): above 4 the "
                "solver's G drifts from step to step (docs/running.md); raise nz or lower "
                "wall_grading")
    if not (math.isclose(dx, dy, rel_tol=1e-9) and (graded or math.isclose(dx, dz, rel_tol=1e-9))):
        raise SceneError(
            f"[domain] cells must be uniform cubes (dx = dy = dz), found dx = lx/nx = {dx:.6g}, "
            f"dy = ly/ny = {dy:.6g}, dz = lz/nz = {dz:.6g}; change nx, ny or nz "
            f"(for example ny = {round(d['ly'] / dx)}, nz = {round(d['lz'] / dx)})"
        )
    t = scene["time"]
    if t["initial_dt"] > t["max_dt"]:
        raise SceneError(f"[time] initial_dt = {t['initial_dt']} exceeds max_dt = {t['max_dt']}")
    p = scene["plate"]
    if p["enabled"]:
        layers = p["height"] / dx
        if not math.isclose(layers, round(layers), rel_tol=1e-9) or round(layers) < 1:
            raise SceneError(
                f"[plate] height = {p['height']:g} is {layers:.4g} cells of dx = {dx:.6g}: "
                "the plate must be a whole number of cells (particles sit at cell centres)")
        plates = 2 if p["walls"] == "both" else 1
        if plates * round(layers) > d["nz"] - 4:
            raise SceneError(f"[plate] height = {p['height']:g} leaves fewer than 4 fluid cells "
                             f"{'between the plates' if plates == 2 else 'above the plate'} "
                             f"(nz = {d['nz']})")
        if p["walls"] == "both" and p["base"] != "no_slip":
            raise SceneError(f"[plate] walls = 'both' takes the no-slip walls under both plates: "
                             f"[plate] base = {p['base']!r} is for the bottom plate alone")
        if p["walls"] == "both" and p["markers"] != "file":
            raise SceneError("[plate] walls = 'both' is a rigid plate on each wall: it needs "
                             "[plate] markers = 'file' (a coupled plate lies on the bottom wall)")
    s = scene["solid"]
    if s["dimension"] == "plane_stress":
        raise SceneError("[solid] dimension = 'plane_stress': expected '3d' or 'plane_strain' in "
                         "a coupled scene (plane stress is for standalone solid scenes)")
    if s["anchored_layers"] < 1:
        raise SceneError(f"[solid] anchored_layers = {s['anchored_layers']}: expected >= 1 in a "
                         "coupled scene (the plate stands on its anchored layers)")
    c = scene["coupling"]
    if c["held_interior_from"] and not 0 < c["marker_layers"] < c["held_interior_from"]:
        raise SceneError(
            f"[coupling] held_interior_from = {c['held_interior_from']} needs 0 < marker_layers "
            f"< held_interior_from (found marker_layers = {c['marker_layers']}; marker_layers = 0 "
            "already forces every layer)")
    if c["held_interior_components"] != "all" and not c["held_interior_from"]:
        raise SceneError(f"[coupling] held_interior_components = "
                         f"{c['held_interior_components']!r} needs a held interior: "
                         "held_interior_from >= 2")
    if c["enabled"]:
        if not p["enabled"]:
            raise SceneError("[coupling] enabled = true needs a plate: [plate] enabled = true")
        if p["markers"] != "coupler":
            raise SceneError("[coupling] enabled = true needs [plate] markers = 'coupler'")
        if scene["solid"]["dimension"] == "plane_strain" and d["ny"] != 1:
            raise SceneError(f"[solid] dimension = 'plane_strain' needs one cell in y: "
                             f"[domain] ny = 1 (found {d['ny']})")
        from coupler.coupling.lattice import plate_lattice  # the solid lattice's own checks

        plate_lattice(d, p, s)
    f = scene["flow"]
    if f["initial"] == "state":
        if not f["initial_state"]:
            raise SceneError("[flow] initial = 'state' needs initial_state = 'path/to/state.npz'")
        p = scene.resolve(f["initial_state"])
        if check_files and not p.is_file():
            raise SceneError(f"[flow] initial_state = {f['initial_state']!r}: no such file {p}")


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene TOML file, merged over the scenes its ``base`` names.

    Raises
    ------
    SceneError
        With a message that names the file, the key, the value and what was expected.
    """
    path = Path(path)
    raw, origins = read_scene_file(path, SCHEMA)
    return _validated(raw, origins, path.resolve(), path, check_files=True)


def _toml(value: Any) -> str:
    """A default as a scene would write it ('unset' for None)."""
    if value is None:
        return "unset"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return repr(value)


def _allowed(spec: Key) -> str:
    if spec.choices:
        text = ", ".join(f"`{_toml(c)}`" for c in spec.choices)
    else:
        text = spec.expected.replace("|", "\\|")
    if spec.renamed:
        old = ", ".join(f"`{_toml(o)}` (now `{_toml(n)}`)" for o, n in spec.renamed.items())
        text += f"; old names still load: {old}"
    return text


def schema_markdown(schema: dict[str, dict[str, Key]] | None = None) -> str:
    """A schema (default: ``SCHEMA``) as a Markdown table: section, key, type, default, what it
    is, allowed values."""
    rows = ["| section | key | type | default | what it is | allowed |",
            "|---|---|---|---|---|---|"]
    for section, keys in (SCHEMA if schema is None else schema).items():
        for key, spec in keys.items():
            kind = type_name(spec).removeprefix("an ").removeprefix("a ")
            rows.append(f"| `[{section}]` | `{key}` | {kind} | `{_toml(spec.default)}` | "
                        f"{spec.doc} | {_allowed(spec)} |")
    return "\n".join(rows)
