"""Scene files of the solid: the ``[solid]`` keys, standalone solid scenes, and their loading
(the files' machinery, typed keys and bases, is :mod:`peridynamics.schema`'s).

``SOLID_KEYS`` is the ``[solid]`` section: the peridynamic material and its integrator. The same
keys, with the same defaults, make the ``[solid]`` section of a standalone solid scene (run by
``erosim-solid``, sections ``SCHEMA`` below) and of a coupled scene (``coupler.scene``, which
imports them from here: this package imports nothing from the coupler).

A standalone solid scene::

    [solid]    the material and its integrator (SOLID_KEYS)
    [lattice]  shape, spacing, periodic axes, 2D thickness
    [load]     the traction on the top layer
    [run]      duration, output, time step

The old layout of standalone scenes (``[material]`` and ``[solver]``, ``anchored_layers`` in
``[lattice]``) loads with a notice, with its old default ``calibration = "lattice"`` when it
does not state one.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .schema import (
    NUMBER,
    Key,
    SceneError,
    file_prefix,
    merge_base,
    non_negative,
    notice,
    positive,
    read_scene_file,
    unknown_name,
    validate_sections,
)

__all__ = ["DEFAULTS", "SCHEMA", "SOLID_KEYS", "SceneError", "load_scene", "validate_scene"]

#: The [solid] section of every scene, standalone and coupled (SI units).
SOLID_KEYS: dict[str, Key] = {
    "youngs_modulus": Key(NUMBER, 50.0, "E [Pa] of the PMB solid (thesis 50)", positive, "> 0"),
    "density": Key(NUMBER, 5000.0, "rho_s [kg/m^3] (thesis 5000)", positive, "> 0"),
    "fracture_energy": Key(NUMBER, 1.32e-3, "G0 [J/m^2] (thesis 1.32e-3)", positive, "> 0"),
    "horizon_ratio": Key(NUMBER, 2.0, "m = delta/dx, the horizon in lattice spacings (thesis 2)",
                         lambda v: 1 <= v <= 10, "1 <= m <= 10"),
    "calibration": Key(str, "continuum", "how c0 and s0 are set: 'continuum' (the thesis's "
                       "integrals, 3.8-3.13) or 'lattice' (rescaled to the discrete lattice's "
                       "bulk and fracture energies, about 13 % apart at m = 2)",
                       choices=("continuum", "lattice")),
    "dimension": Key(str, "3d", "'3d', or a 2D lattice: 'plane_strain' (a coupled scene's plate "
                     "with one cell in y) or 'plane_stress' (standalone scenes only)",
                     choices=("3d", "plane_strain", "plane_stress")),
    "damping": Key(NUMBER, 1000.0, "c of eq. 4.7 [kg/(m^3 s)], damping of the velocity relative "
                   "to the family's mean (thesis 1000)", non_negative, ">= 0"),
    "background_damping": Key(NUMBER, 0.0, "absolute damping -c_b v [kg/(m^3 s)] for relaxing "
                              "to a static state (0: the thesis's model)", non_negative, ">= 0"),
    "damping_number": Key(NUMBER, None, "Phi_c = c L0 / (rho_s U0), the damping as the "
                          "non-dimensional coefficient of (4.15) (the thesis's c = 1000 read "
                          "that way: docs/physics.md, 'Two readings of the damping'); when set, "
                          "c = Phi_c rho_s U0 / L0 and damping is not given beside it (coupled "
                          "scenes: it needs [units])", non_negative, ">= 0"),
    "damping_scheme": Key(str, "explicit", "how the damping is integrated: 'explicit' (in the "
                          "step's forces; the step must resolve its rate 2c / rho_s) or 'split' "
                          "(the damping alone, one Runge-Kutta-Legendre step over half a step "
                          "before and after each undamped step: any c at the undamped step)",
                          choices=("explicit", "split")),
    "anchored_layers": Key(int, 2, "the lowest particle layers (z in 3D, y in 2D), held fixed: "
                           "the solid stands on them (thesis 2; a coupled plate needs >= 1)",
                           non_negative, ">= 0"),
    "integrator": Key(str, "verlet", "time integrator: 'verlet' (velocity Verlet) or 'rk3' (the "
                      "low-storage Runge-Kutta of CaNS)", choices=("verlet", "rk3")),
    "safety_factor": Key(NUMBER, 0.9, "the solid's step as a fraction of its computed stability "
                         "bound", lambda v: 0 < v <= 1, "in (0, 1]"),
    "bond_kernel": Key(str, "stencil", "the bond pass: 'stencil' (the lattice's bonds as fixed "
                       "index offsets, vectorised) or 'csr' (the bond list); the same forces to "
                       "round-off and the same breaks", choices=("stencil", "csr")),
    "dynamics": Key(str, "inertial", "how the solid moves: 'inertial' (integrated in time) or "
                    "'quasi-static' (each window in equilibrium under its loads, then what that "
                    "stretches beyond s0 breaks and what comes loose detaches; no step, no "
                    "inertia: a stiff solid such as a soil)", choices=("inertial", "quasi-static")),
    "quasi_static_iterations": Key(int, 50, "quasi-static: conjugate-gradient iterations per "
                                   "Newton step at most (a step stopped there is taken as it "
                                   "is); 5-10 serve the undamaged plate", lambda v: v >= 1,
                                   ">= 1"),
    "quasi_static_rounds": Key(int, 100, "quasi-static: rounds of breaking and re-equilibrating "
                               "a window at most; a window still breaking bonds after them stops "
                               "the run as a cascade", lambda v: v >= 1, ">= 1"),
}

#: The sections of a standalone solid scene (``erosim-solid``).
SCHEMA: dict[str, dict[str, Key]] = {
    "solid": SOLID_KEYS,
    "lattice": {
        "shape": Key(list, [24, 12, 14], "particles per axis [nx, ny, nz] (2D: [nx, ny]), the "
                     "anchored layers included", lambda v: all(n >= 1 for n in v),
                     "entries >= 1", items=int, length=(2, 3)),
        "spacing": Key(NUMBER, 1.04e-3, "lattice spacing dx [m]", positive, "> 0"),
        "periodic": Key(list, [True, True, False], "periodic axes [x, y, z]", items=bool,
                        length=(3,)),
        "thickness": Key(NUMBER, None, "out-of-plane thickness h [m] of a 2D lattice (unset: the "
                         "spacing; ignored in 3D)", positive, "> 0"),
    },
    "load": {
        "surface_traction": Key(list, [0.0, 0.0, 0.0], "traction [Pa] on the top layer, applied "
                                "as the load tau/dx per unit volume", items=NUMBER, length=(3,)),
    },
    "run": {
        "duration": Key(NUMBER, 1.0, "physical time to run [s] (--duration overrides)",
                        positive, "> 0"),
        "output_interval": Key(NUMBER, 0.1, "time between particle frames [s]", positive, "> 0"),
        "output_dir": Key(str, "solid_out", "output folder, relative to the scene file that "
                          "states it (--output overrides)", path=True),
        "progress_every": Key(int, 100, "steps between progress lines", lambda v: v >= 1, ">= 1"),
        "time_step": Key(NUMBER, None, "dt [s] (unset: [solid] safety_factor x the critical "
                         "step)", positive, "> 0"),
        "force_time_step": Key(bool, False, "accept a time_step above the critical step"),
    },
}

#: ``SCHEMA``'s defaults, section -> key -> value
DEFAULTS: dict[str, dict[str, Any]] = {
    s: {k: spec.default for k, spec in keys.items()} for s, keys in SCHEMA.items()
}


# -- messages ------------------------------------------------------------------------------------
# -- standalone solid scenes ---------------------------------------------------------------------
#: the old layout's keys, (section, key) -> their section now
_OLD_LAYOUT = {
    **{("material", k): "solid" for k in ("youngs_modulus", "density", "fracture_energy",
                                          "horizon_ratio", "dimension", "calibration")},
    ("material", "thickness"): "lattice",
    ("lattice", "anchored_layers"): "solid",
    **{("solver", k): "solid" for k in ("integrator", "safety_factor", "damping",
                                        "background_damping")},
    ("solver", "time_step"): "run",
    ("solver", "force_time_step"): "run",
}


def _upgrade_old_layout(raw: dict[str, Any], file: Path) -> dict[str, Any]:
    """A standalone scene in the old layout ([material], [solver]) in the new one."""
    old = [(s, k) for s, k in _OLD_LAYOUT if isinstance(raw.get(s), dict) and k in raw[s]]
    if not old and not ({"material", "solver"} & raw.keys()):
        return raw
    raw = {s: dict(t) if isinstance(t, dict) else t for s, t in raw.items()}
    for section in ("material", "solver"):
        table = raw.get(section)
        if isinstance(table, dict):
            for key in table:
                if (section, key) not in _OLD_LAYOUT:
                    known = [k for s, k in _OLD_LAYOUT if s == section]
                    raise unknown_name(key, known, f"key in [{section}]", file, table[key])
    for section, key in old:
        new = _OLD_LAYOUT[(section, key)]
        target = raw.setdefault(new, {})
        if not isinstance(target, dict):
            raise SceneError(f"{file}: [{new}] = {target!r}: expected a table of keys")
        if key in target:
            raise SceneError(f"{file}: [{section}] {key} and [{new}] {key} both given: "
                             f"expected [{new}] {key} only")
        target[key] = raw[section].pop(key)
    for section in ("material", "solver"):
        if raw.get(section) == {}:
            del raw[section]
    moved: dict[str, list[str]] = {}
    for section, key in old:
        moved.setdefault(_OLD_LAYOUT[(section, key)], []).append(f"{section}.{key}")
    text = "; ".join(f"[{s}] now holds {', '.join(keys)}" for s, keys in moved.items())
    if "base" not in raw and isinstance(raw.get("solid"), dict) \
            and "calibration" not in raw["solid"]:
        raw["solid"]["calibration"] = "lattice"
        text += "; calibration = 'lattice' (the old layout's default; now 'continuum')"
    notice(f"{file}: the old layout of solid scenes, loaded in the new one: {text}")
    return raw


def _check_standalone(values: dict[str, dict[str, Any]]) -> None:
    if values["solid"]["damping_number"] is not None:
        raise SceneError(f"[solid] damping_number = {values['solid']['damping_number']!r}: a "
                         "standalone solid scene has no [units] to make it c; give damping "
                         "in kg/(m^3 s)")
    shape, dim = values["lattice"]["shape"], values["solid"]["dimension"]
    is_2d = len(shape) == 2 or shape[2] == 1
    if is_2d != (dim != "3d"):
        wanted = (f"a 2D shape [nx, ny] for [solid] dimension = {dim!r}" if dim != "3d"
                  else "three axes with nz > 1 for [solid] dimension = '3d'")
        raise SceneError(f"[lattice] shape = {shape!r}: expected {wanted}")


def validate_scene(scene: Mapping[str, Any], source: Path | None = None) -> dict[str, Any]:
    """A standalone solid scene given as a dict, checked, with every default filled in.

    Raises
    ------
    SceneError
        Naming the file (``source``, if given), the key, the value and what was expected.
    """
    raw, origins = merge_base(scene, source, SCHEMA, _upgrade_old_layout)
    values = validate_sections(raw, SCHEMA, origins, source)
    try:
        _check_standalone(values)
    except SceneError as exc:
        raise SceneError(f"{file_prefix(source)}{exc}") from None
    return values


def load_scene(path: str | Path) -> dict[str, Any]:
    """Read and check a standalone solid scene; ``[run] output_dir`` is made absolute or
    relative to the current folder (it is relative to the scene file's folder)."""
    path = Path(path)
    raw, origins = read_scene_file(path, SCHEMA, _upgrade_old_layout)
    values = validate_sections(raw, SCHEMA, origins, path)
    try:
        _check_standalone(values)
    except SceneError as exc:
        raise SceneError(f"{path}: {exc}") from None
    out = Path(values["run"]["output_dir"])
    values["run"]["output_dir"] = str(out if out.is_absolute() else path.parent / out)
    return values
