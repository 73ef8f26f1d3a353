"""Scene files of the solid: the ``[solid]`` keys, standalone solid scenes, and scene loading.

A scene is a TOML file of sections of keys. Every key has a type, a default, a check and a line
of documentation here (``Key``); a scene states only what differs from the defaults. Loading
checks everything in one pass before anything runs, and every error names the file, the
section and key, the value found and what was expected.

``SOLID_KEYS`` is the ``[solid]`` section: the peridynamic material and its integrator. The same
keys, with the same defaults, make the ``[solid]`` section of a standalone solid scene (run by
``erosim-solid``, sections ``SCHEMA`` below) and of a coupled scene (``coupler.scene``, which
imports them from here: this package imports nothing from the coupler).

A standalone solid scene::

    [solid]    the material and its integrator (SOLID_KEYS)
    [lattice]  shape, spacing, periodic axes, 2D thickness
    [load]     the traction on the top layer
    [run]      duration, output, time step

Scene inheritance: a top-level ``base = "other.toml"`` (relative to the scene's folder) loads
that scene first, then the keys given here replace its keys one by one (sections are merged,
not replaced). A base may have a base; a cycle or a missing file is an error naming the file.
A relative path that a key holds (``Key.path``) is relative to the file that states it.

A key may rename its values (``Key.renamed``, old -> new): a scene with an old value loads
with the new one and one notice line on stderr. The old layout of standalone scenes
(``[material]`` and ``[solver]``, ``anchored_layers`` in ``[lattice]``) loads the same way, with
its old default ``calibration = "lattice"`` when it does not state one.
"""

from __future__ import annotations

import difflib
import math
import os
import sys
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "DEFAULTS",
    "NUMBER",
    "SCHEMA",
    "SOLID_KEYS",
    "Key",
    "Origins",
    "SceneError",
    "check_value",
    "expected_text",
    "load_scene",
    "merge_base",
    "notice",
    "read_scene_file",
    "type_name",
    "validate_scene",
    "validate_sections",
]

#: the TOML types a number key takes (a bool is refused although Python counts it as an int)
NUMBER = (int, float)

#: which file set each (section, key) of a merged scene
Origins = dict[tuple[str, str], Path]


class SceneError(ValueError):
    """A scene that cannot be used; the message names the file, the key, the value found and
    what was expected."""


@dataclass(frozen=True)
class Key:
    """One scene key.

    Parameters
    ----------
    kind : type or tuple of types
        The TOML type: ``NUMBER``, ``int``, ``str``, ``bool`` or ``list``.
    default : Any
        The value when the scene does not state the key (``None``: not set).
    doc : str
        What the key is, in one sentence or a few.
    check : callable or None
        Extra condition on the value (after the type check).
    expected : str
        What ``check`` asks for, as the error message says it.
    choices : tuple of str
        The allowed values of a string key.
    renamed : mapping
        Old values that still load, each to its new value (with a notice).
    items : type or tuple of types or None
        Type of a list's entries.
    length : tuple of int
        Allowed lengths of a list.
    path : bool
        The value is a path, relative to the scene file that states it.
    """

    kind: type | tuple[type, ...]
    default: Any
    doc: str
    check: Callable[[Any], bool] | None = None
    expected: str = ""
    choices: tuple[str, ...] = ()
    renamed: Mapping[str, str] = field(default_factory=dict)
    items: type | tuple[type, ...] | None = None
    length: tuple[int, ...] = ()
    path: bool = False


def _positive(v: float) -> bool:
    return v > 0


def _non_negative(v: float) -> bool:
    return v >= 0


#: The [solid] section of every scene, standalone and coupled (SI units).
SOLID_KEYS: dict[str, Key] = {
    "youngs_modulus": Key(NUMBER, 50.0, "E [Pa] of the PMB solid (thesis 50)", _positive, "> 0"),
    "density": Key(NUMBER, 5000.0, "rho_s [kg/m^3] (thesis 5000)", _positive, "> 0"),
    "fracture_energy": Key(NUMBER, 1.32e-3, "G0 [J/m^2] (thesis 1.32e-3)", _positive, "> 0"),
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
                   "to the family's mean (thesis 1000)", _non_negative, ">= 0"),
    "background_damping": Key(NUMBER, 0.0, "absolute damping -c_b v [kg/(m^3 s)] for relaxing "
                              "to a static state (0: the thesis's model)", _non_negative, ">= 0"),
    "damping_number": Key(NUMBER, None, "Phi_c = c L0 / (rho_s U0), the damping as the "
                          "non-dimensional coefficient of (4.15) (the thesis's c = 1000 read "
                          "that way: docs/physics.md, 'Two readings of the damping'); when set, "
                          "c = Phi_c rho_s U0 / L0 and damping is not given beside it (coupled "
                          "scenes: it needs [units])", _non_negative, ">= 0"),
    "damping_scheme": Key(str, "explicit", "how the damping is integrated: 'explicit' (in the "
                          "step's forces; the step must resolve its rate 2c / rho_s) or 'split' "
                          "(the damping alone, one Runge-Kutta-Legendre step over half a step "
                          "before and after each undamped step: any c at the undamped step)",
                          choices=("explicit", "split")),
    "anchored_layers": Key(int, 2, "the lowest particle layers (z in 3D, y in 2D), held fixed: "
                           "the solid stands on them (thesis 2; a coupled plate needs >= 1)",
                           _non_negative, ">= 0"),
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
        "spacing": Key(NUMBER, 1.04e-3, "lattice spacing dx [m]", _positive, "> 0"),
        "periodic": Key(list, [True, True, False], "periodic axes [x, y, z]", items=bool,
                        length=(3,)),
        "thickness": Key(NUMBER, None, "out-of-plane thickness h [m] of a 2D lattice (unset: the "
                         "spacing; ignored in 3D)", _positive, "> 0"),
    },
    "load": {
        "surface_traction": Key(list, [0.0, 0.0, 0.0], "traction [Pa] on the top layer, applied "
                                "as the load tau/dx per unit volume", items=NUMBER, length=(3,)),
    },
    "run": {
        "duration": Key(NUMBER, 1.0, "physical time to run [s] (--duration overrides)",
                        _positive, "> 0"),
        "output_interval": Key(NUMBER, 0.1, "time between particle frames [s]", _positive, "> 0"),
        "output_dir": Key(str, "solid_out", "output folder, relative to the scene file that "
                          "states it (--output overrides)", path=True),
        "progress_every": Key(int, 100, "steps between progress lines", lambda v: v >= 1, ">= 1"),
        "time_step": Key(NUMBER, None, "dt [s] (unset: [solid] safety_factor x the critical "
                         "step)", _positive, "> 0"),
        "force_time_step": Key(bool, False, "accept a time_step above the critical step"),
    },
}

#: ``SCHEMA``'s defaults, section -> key -> value
DEFAULTS: dict[str, dict[str, Any]] = {
    s: {k: spec.default for k, spec in keys.items()} for s, keys in SCHEMA.items()
}


# -- messages ------------------------------------------------------------------------------------
def type_name(spec: Key) -> str:
    """The key's type in words ('a number', 'a list of 3 numbers', ...)."""

    def one(kind: Any) -> str:
        if kind == NUMBER:
            return "a number"
        return {int: "an integer", str: "a string", bool: "true or false", list: "a list"}.get(
            kind, str(kind)
        )

    if spec.kind is list and spec.items is not None:
        plural = {"a number": "numbers", "an integer": "integers", "true or false": "booleans"}
        count = " or ".join(str(n) for n in spec.length)
        return f"a list of {count + ' ' if count else ''}{plural.get(one(spec.items), 'values')}"
    return one(spec.kind)


def expected_text(spec: Key) -> str:
    """What the key takes beyond its type ('> 0', "'verlet' or 'rk3'", ...), or ''."""
    if spec.choices:
        quoted = [repr(c) for c in spec.choices]
        if len(quoted) == 2:
            return " or ".join(quoted)
        return "one of " + ", ".join(quoted)
    return spec.expected


def _where(file: Path | str | None) -> str:
    return f"{file}: " if file else ""


def _unknown(name: str, known: list[str], what: str, file: Path | str | None,
             value: Any = None) -> SceneError:
    close = difflib.get_close_matches(name, known, n=1)
    given = f" = {value!r}" if value is not None else ""
    hint = f" (did you mean '{close[0]}'?)" if close else ""
    return SceneError(f"{_where(file)}unknown {what} '{name}'{given}{hint}; expected one of: "
                      f"{', '.join(known)}")


def notice(text: str) -> None:
    """One notice line on stderr (an old name that still loads)."""
    print(f"notice: {text}", file=sys.stderr)


# -- one value -----------------------------------------------------------------------------------
def check_value(section: str, key: str, spec: Key, value: Any, file: Path | str | None) -> Any:
    """``value`` checked against ``spec``; numbers as floats, old names as the new ones."""
    where = f"{_where(file)}[{section}] {key} = {value!r}: expected"
    if isinstance(value, str) and value in spec.renamed:
        new = spec.renamed[value]
        notice(f"{_where(file)}[{section}] {key} = {value!r} is now called {new!r} "
               f"(loaded as {key} = {new!r})")
        value = new
    if isinstance(value, bool) and spec.kind is not bool:
        raise SceneError(f"{where} {type_name(spec)}")
    if not isinstance(value, spec.kind):
        raise SceneError(f"{where} {type_name(spec)}")
    if isinstance(value, float) and not math.isfinite(value):
        raise SceneError(f"{where} a finite number")
    if spec.kind is list and spec.items is not None and (
        (spec.length and len(value) not in spec.length)
        or not all(
            isinstance(v, spec.items)
            and (spec.items is bool or not isinstance(v, bool))
            and (not isinstance(v, float) or math.isfinite(v))
            for v in value
        )
    ):
        raise SceneError(f"{where} {type_name(spec)}")
    if spec.choices and value not in spec.choices:
        old = f" (old names: {', '.join(map(repr, spec.renamed))})" if spec.renamed else ""
        raise SceneError(f"{where} {expected_text(spec)}{old}")
    if spec.check is not None and not spec.check(value):
        raise SceneError(f"{where} {expected_text(spec)}")
    if spec.kind is list and spec.items == NUMBER:
        return [float(v) for v in value]
    return float(value) if spec.kind == NUMBER else value


def validate_sections(
    raw: Mapping[str, Any],
    schema: Mapping[str, Mapping[str, Key]],
    origins: Origins | None = None,
    file: Path | str | None = None,
) -> dict[str, dict[str, Any]]:
    """Every section and key of ``raw`` checked against ``schema``, the defaults filled in.

    ``origins`` names the file that set each key (errors name it); ``file`` is the scene file
    otherwise (``None``: a scene given as a dict).
    """
    origins = origins or {}

    def origin(section: str, key: str | None = None) -> Path | str | None:
        if key is not None:
            return origins.get((section, key), file)
        return next((f for (s, _), f in origins.items() if s == section), file)

    for section, table in raw.items():
        if section not in schema:
            raise _unknown(section, list(schema), "section", origin(section))
        if not isinstance(table, dict):
            raise SceneError(f"{_where(origin(section))}[{section}] = {table!r}: expected a "
                             "table of keys")
        for key in table:
            if key not in schema[section]:
                raise _unknown(key, list(schema[section]), f"key in [{section}]",
                               origin(section, key), table[key])
    values: dict[str, dict[str, Any]] = {}
    for section, keys in schema.items():
        given = raw.get(section, {})
        values[section] = {  # None for a key that may be unset (a case's JSON of a scene) is unset
            key: check_value(section, key, spec, given[key], origin(section, key))
            if key in given and not (given[key] is None and spec.default is None)
            else spec.default
            for key, spec in keys.items()
        }
    return values


# -- files and their bases -----------------------------------------------------------------------
def _parse(path: Path) -> dict[str, Any]:
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{path}: not valid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"{path}: cannot be read: {exc}") from None


Upgrade = Callable[[dict[str, Any], Path], dict[str, Any]]


#: keys that state one thing in two ways: a file that gives one of a group replaces what its
#: bases give of the group (both in one file is the loader's to refuse)
ALTERNATIVE_KEYS: dict[str, tuple[frozenset[str], ...]] = {
    "solid": (frozenset({"damping", "damping_number"}),),
}


def _merged(
    raw: dict[str, Any],
    file: Path,
    chain: list[Path],
    path_keys: frozenset[tuple[str, str]],
    upgrade: Upgrade | None,
) -> tuple[dict[str, Any], Origins]:
    """``raw`` (read from ``file``) over the merged chain of its bases."""
    raw = upgrade(dict(raw), file) if upgrade else dict(raw)
    base = raw.pop("base", None)
    own: Origins = {(s, k): file for s, t in raw.items() if isinstance(t, dict) for k in t}
    if base is None:
        return raw, own
    if not isinstance(base, str) or not base:
        raise SceneError(f"{file}: base = {base!r}: expected the path of a scene file, "
                         "relative to this file's folder")
    base_path = Path(base) if Path(base).is_absolute() else file.parent / base
    chain = [*chain, file.resolve()]
    if base_path.resolve() in chain:
        names = [p.name for p in chain[chain.index(base_path.resolve()):]] + [base_path.name]
        raise SceneError(f"{file}: base = {base!r}: a cycle of bases: {' -> '.join(names)}")
    if not base_path.is_file():
        raise SceneError(f"{file}: base = {base!r}: expected an existing scene file; there is "
                         f"no file {base_path}")
    under, origins = _merged(_parse(base_path), base_path, chain, path_keys, upgrade)
    if base_path.parent.resolve() != file.parent.resolve():
        for section, key in path_keys:  # the base's paths: relative to the base's folder
            value = under.get(section, {}).get(key) if isinstance(under.get(section), dict) \
                else None
            if isinstance(value, str) and value and not Path(value).is_absolute():
                under[section][key] = os.path.relpath(base_path.parent / value, file.parent)
    merged = {s: dict(t) if isinstance(t, dict) else t for s, t in under.items()}
    for section, table in raw.items():
        if isinstance(table, dict) and isinstance(merged.get(section), dict):
            for group in ALTERNATIVE_KEYS.get(section, ()):
                if group & table.keys():  # this file's statement replaces its bases' one
                    for key in group - table.keys():
                        merged[section].pop(key, None)
                        origins.pop((section, key), None)
            merged[section].update(table)
        else:
            merged[section] = table
    origins.update(own)
    return merged, origins


def _path_keys(schema: Mapping[str, Mapping[str, Key]]) -> frozenset[tuple[str, str]]:
    return frozenset((s, k) for s, keys in schema.items() for k, spec in keys.items() if spec.path)


def read_scene_file(
    path: str | Path,
    schema: Mapping[str, Mapping[str, Key]],
    upgrade: Upgrade | None = None,
) -> tuple[dict[str, Any], Origins]:
    """A scene file's keys merged over the chain of its bases, and the file of each key.

    Raises
    ------
    SceneError
        A missing or unreadable file, bad TOML, a bad or missing base, a cycle of bases.
    """
    path = Path(path)
    if not path.is_file():
        raise SceneError(f"scene file {path} does not exist")
    return _merged(_parse(path), path, [], _path_keys(schema), upgrade)


def merge_base(
    raw: Mapping[str, Any],
    source: Path | None,
    schema: Mapping[str, Mapping[str, Key]],
    upgrade: Upgrade | None = None,
) -> tuple[dict[str, Any], Origins]:
    """A scene given as a dict (as read from ``source``, if known) merged over its bases."""
    file = Path(source) if source is not None else Path("scene")
    merged, origins = _merged(dict(raw), file, [], _path_keys(schema), upgrade)
    if source is None:
        origins = {k: f for k, f in origins.items() if f != file}
    return merged, origins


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
                    raise _unknown(key, known, f"key in [{section}]", file, table[key])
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
        raise SceneError(f"{_where(source)}{exc}") from None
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
