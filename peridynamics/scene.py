"""Standalone solid scenes (TOML): defaults in code, one validation pass, errors naming the key.

Keys (SI units) and defaults::

    [material]
    youngs_modulus  = 50.0        # E [Pa]
    density         = 5000.0      # rho_s [kg/m^3]
    fracture_energy = 1.32e-3     # G0 [J/m^2]
    horizon_ratio   = 2.0         # m = delta/dx
    dimension       = "3d"        # "3d" | "plane_stress" | "plane_strain"
    thickness       = none        # h [m] for 2D (default dx)
    calibration     = "lattice"   # "lattice" | "continuum"

    [lattice]
    shape           = [24, 12, 14]        # particles per axis (2D: [nx, ny])
    spacing         = 1.04e-3             # dx [m]
    periodic        = [true, true, false] # x, y, z
    anchored_layers = 2                   # lowest layers (z in 3D, y in 2D) held fixed

    [solver]
    integrator          = "verlet"  # "verlet" | "rk3"
    time_step           = none      # dt [s]; none: safety_factor x critical step
    safety_factor       = 0.9
    force_time_step     = false     # accept a dt above the critical step
    damping             = 1000.0    # c of 4.7 [kg/(m^3 s)]
    background_damping  = 0.0       # c_b [kg/(m^3 s)]

    [load]
    surface_traction = [0.0, 0.0, 0.0]  # traction on the top layer [Pa], as tau/dx per volume

    [run]
    duration        = 1.0         # physical time [s]
    output_interval = 0.1         # time between particle frames [s]
    output_dir      = "solid_out" # relative to the scene file
    progress_every  = 100         # steps between progress lines
"""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path
from typing import Any

__all__ = ["DEFAULTS", "load_scene", "validate_scene"]

DEFAULTS: dict[str, dict[str, Any]] = {
    "material": {
        "youngs_modulus": 50.0,
        "density": 5000.0,
        "fracture_energy": 1.32e-3,
        "horizon_ratio": 2.0,
        "dimension": "3d",
        "thickness": None,
        "calibration": "lattice",
    },
    "lattice": {
        "shape": [24, 12, 14],
        "spacing": 1.04e-3,
        "periodic": [True, True, False],
        "anchored_layers": 2,
    },
    "solver": {
        "integrator": "verlet",
        "time_step": None,
        "safety_factor": 0.9,
        "force_time_step": False,
        "damping": 1000.0,
        "background_damping": 0.0,
    },
    "load": {"surface_traction": [0.0, 0.0, 0.0]},
    "run": {
        "duration": 1.0,
        "output_interval": 0.1,
        "output_dir": "solid_out",
        "progress_every": 100,
    },
}


def _fail(key: str, value: Any, expected: str) -> None:
    raise ValueError(f"scene key {key} = {value!r}: expected {expected}")


def validate_scene(scene: dict[str, Any]) -> dict[str, Any]:
    """Merge ``scene`` over the defaults and check every key; returns the full scene."""
    full = copy.deepcopy(DEFAULTS)
    for section, values in scene.items():
        if section not in full:
            _fail(section, "...", f"one of the sections {sorted(full)}")
        if not isinstance(values, dict):
            _fail(section, values, "a table")
        for key, value in values.items():
            if key not in full[section]:
                _fail(f"{section}.{key}", value, f"one of {sorted(full[section])}")
            full[section][key] = value

    def positive(section: str, key: str, allow_none: bool = False, zero: bool = False) -> None:
        v = full[section][key]
        if v is None and allow_none:
            return
        ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
        if not ok or v < 0 or (v == 0 and not zero):
            _fail(f"{section}.{key}", v, "a non-negative number" if zero else "a positive number")

    for k in ("youngs_modulus", "density", "fracture_energy", "horizon_ratio"):
        positive("material", k)
    positive("material", "thickness", allow_none=True)
    positive("lattice", "spacing")
    positive("solver", "time_step", allow_none=True)
    positive("solver", "safety_factor")
    positive("solver", "damping", zero=True)
    positive("solver", "background_damping", zero=True)
    positive("run", "duration")
    positive("run", "output_interval")
    lat = full["lattice"]
    shape = lat["shape"]
    if (
        not isinstance(shape, list)
        or len(shape) not in (2, 3)
        or not all(isinstance(n, int) and n >= 1 for n in shape)
    ):
        _fail("lattice.shape", shape, "[nx, ny, nz] (or [nx, ny] in 2D) of positive integers")
    per = lat["periodic"]
    if not isinstance(per, list) or len(per) != 3 or not all(isinstance(p, bool) for p in per):
        _fail("lattice.periodic", per, "three booleans [x, y, z]")
    if not isinstance(lat["anchored_layers"], int) or lat["anchored_layers"] < 0:
        _fail("lattice.anchored_layers", lat["anchored_layers"], "an integer >= 0")
    tr = full["load"]["surface_traction"]
    if not isinstance(tr, list) or len(tr) != 3 or not all(isinstance(t, int | float) for t in tr):
        _fail("load.surface_traction", tr, "three numbers [tau_x, tau_y, tau_z] in Pa")
    if full["solver"]["integrator"] not in ("verlet", "rk3"):
        _fail("solver.integrator", full["solver"]["integrator"], "'verlet' or 'rk3'")
    if not isinstance(full["solver"]["force_time_step"], bool):
        _fail("solver.force_time_step", full["solver"]["force_time_step"], "true or false")
    pe = full["run"]["progress_every"]
    if not isinstance(pe, int) or pe < 1:
        _fail("run.progress_every", pe, "an integer >= 1")
    dim = full["material"]["dimension"]
    if dim not in ("3d", "plane_stress", "plane_strain"):
        _fail("material.dimension", dim, "'3d', 'plane_stress' or 'plane_strain'")
    is_2d = len(shape) == 2 or shape[2] == 1
    if is_2d != (dim != "3d"):
        _fail(
            "lattice.shape",
            shape,
            f"a 2D shape for dimension {dim!r}"
            if dim != "3d"
            else "three axes with nz > 1 for dimension '3d'",
        )
    return full


def load_scene(path: str | Path) -> dict[str, Any]:
    """Read and validate a TOML scene; ``run.output_dir`` is resolved against its folder."""
    path = Path(path)
    with path.open("rb") as f:
        scene = validate_scene(tomllib.load(f))
    out = Path(scene["run"]["output_dir"])
    scene["run"]["output_dir"] = str(out if out.is_absolute() else path.parent / out)
    return scene
