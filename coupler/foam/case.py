"""Scene -> OpenFOAM case: mesh, transport, schemes, solver settings, driving force, initial field.

The case is an ordinary OpenFOAM case with its own ``Allrun``/``Allclean``. erosim copies the
template dictionaries (``openfoam_case/template``) once and then *edits* them with PyFoam: it
sets only the entries it owns (listed in :data:`OWNED_ENTRIES`), so every other entry a user
edits by hand (schemes, extra solver settings, function objects) survives regeneration. The
initial fields are written by Python (thesis eq. 4.18, or a saved turbulent state) the first
time a case is written and never overwritten after that unless asked.

The mesh is one blockMesh block of uniform cubic cells, so cell index = i + nx*(j + ny*k) and
the centre of cell (i, j, k) is ((i+1/2) dx, (j+1/2) dx, (k+1/2) dx).
"""

from __future__ import annotations

import json
import math
import re
import shutil
import stat
from pathlib import Path
from typing import Any

import numpy as np
from PyFoam.Basics.DataStructures import Vector
from PyFoam.RunDictionary.ParsedParameterFile import ParsedParameterFile

from coupler import __version__
from coupler.exchange.protocol import write_marker_file
from coupler.foam.rigid_plate import fluid_top, plate_top, scene_markers
from coupler.foam.times import time_directories
from coupler.scene import Scene, SceneError


class ExactVector(Vector):
    """A PyFoam Vector written with every digit (PyFoam's own writes '%g': 6 significant digits,
    so a box of 4/24 became 0.166667 and its cells missed the cubic-mesh check by 2e-6)."""

    def __str__(self) -> str:
        return "(" + " ".join(repr(float(v)) if isinstance(v, float) else str(v)
                              for v in self.vals) + ")"

__all__ = [
    "CASE_INFO",
    "OWNED_ENTRIES",
    "TEMPLATE_DIR",
    "case_scene",
    "cell_centres",
    "initial_velocity",
    "load_state",
    "read_case_info",
    "save_state",
    "write_case",
]

TEMPLATE_DIR = Path(__file__).resolve().parents[2] / "openfoam_case" / "template"
CASE_INFO = "erosim_case.json"

#: Entries erosim sets from the scene (file -> dotted keys); everything else is the user's.
OWNED_ENTRIES: dict[str, list[str]] = {
    "system/controlDict": ["endTime", "deltaT", "writeControl", "writeInterval", "purgeWrite",
                           "writePrecision", "timePrecision", "maxCo", "maxDeltaT", "libs",
                           "functions.wallShearStress"],
    "system/blockMeshDict": ["vertices", "blocks"],
    "system/fvSolution": ["solvers.p", "solvers.pFinal.tolerance", "solvers.U.tolerance",
                          "PIMPLE.nOuterCorrectors", "PIMPLE.nCorrectors"],
    "system/decomposeParDict": ["numberOfSubdomains", "method", "coeffs.n"],
    "constant/transportProperties": ["nu"],
    "constant/fvOptions": ["momentumSource.Ubar", "momentumSource.selectionMode",
                           "momentumSource.cellZone", "ibm"],
    "system/topoSetDict": ["actions"],
}
_TEMPLATE_FILES = [*OWNED_ENTRIES, "system/fvSchemes", "constant/turbulenceProperties"]
MARKER_FILE = "constant/ibmMarkers"
#: OpenFOAM's wall shear stress on both walls, computed and written at the written times only
#: (no cost between them): ``<time>/wallShearStress``, read by :mod:`coupler.immersed_wall.budget`.
WALL_SHEAR_STRESS = {"type": "wallShearStress", "libs": ['"libfieldFunctionObjects.so"'],
                     "patches": ["bottomWall", "topWall"], "executeControl": "writeTime",
                     "writeControl": "writeTime", "log": "no"}
IBM_LIBRARY = "libimmersedBoundaryForce.so"
#: ``writePrecision``/``timePrecision`` of a coupled case (its written times are checkpoints):
#: 17 digits read back to the same double, so a restart reads the fields, ``uniform/time``'s
#: step, the pressure gradient and the time (from the folder's name) as the run held them.
CHECKPOINT_PRECISION = 17
_DELETE = object()  # an owned entry that must not be there


def cell_centres(scene: Scene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cell-centre coordinates (x, y, z), each of shape (ncells,), in blockMesh order."""
    d = scene["domain"]
    dx = scene.cell_size
    k, j, i = np.meshgrid(np.arange(d["nz"]), np.arange(d["ny"]), np.arange(d["nx"]), indexing="ij")
    return ((i.ravel() + 0.5) * dx, (j.ravel() + 0.5) * dx, (k.ravel() + 0.5) * dx)


def initial_velocity(scene: Scene) -> np.ndarray:
    """The initial velocity field, shape (ncells, 3).

    ``thesis`` is eq. 4.18 with z from the bottom wall and L_z the fluid height:
    u = 6 z (L_z - z) / L_z^2 (bulk velocity 1; the thesis's form for L_z = 1),
    v = A_y cos(pi z / 2) sin(2 pi y / L_y), w = A_z sin(pi z / 2) cos(2 pi y / L_y).
    """
    f, d = scene["flow"], scene["domain"]
    x, y, z = cell_centres(scene)
    ly = d["ly"]
    bottom = plate_top(scene)
    z = z - bottom  # from the bottom wall of the fluid (the plate's top)
    lz = fluid_top(scene) - bottom
    u = np.zeros((x.size, 3))
    kind = f["initial"]
    if kind in ("thesis", "laminar"):
        u[:, 0] = 6.0 * z * (lz - z) / lz**2
    elif kind == "uniform":
        u[:, 0] = 1.0
    if kind == "thesis":
        u[:, 1] = f["perturbation_y"] * np.cos(np.pi * z / 2) * np.sin(2 * np.pi * y / ly)
        u[:, 2] = f["perturbation_z"] * np.sin(np.pi * z / 2) * np.cos(2 * np.pi * y / ly)
    u[(z < 0) | (z > lz)] = 0.0  # inside the plate(s)
    if kind == "state":
        u = load_state(scene.resolve(f["initial_state"]), scene)["U"].astype(np.float64)
    if f["noise_amplitude"] > 0:
        rng = np.random.default_rng(f["noise_seed"])
        u += f["noise_amplitude"] * rng.uniform(-1.0, 1.0, size=u.shape)
    return u


def save_state(case_dir: Path, time_name: str, path: Path) -> dict[str, Any]:
    """Save the velocity and pressure of one written time of a case as a compressed .npz."""
    from coupler.foam.fields import read_internal_field

    info = read_case_info(case_dir)
    mesh = info["mesh"]
    n = mesh["nx"] * mesh["ny"] * mesh["nz"]
    u = read_internal_field(case_dir / time_name / "U", n)
    p = read_internal_field(case_dir / time_name / "p", n)
    meta = {**mesh, "reynolds_bulk": info["reynolds_bulk"], "time": float(time_name)}
    np.savez_compressed(path, U=u.astype(np.float32), p=p.astype(np.float32),
                        meta=json.dumps(meta))
    return meta


def resample_state(path: Path, out: Path, nx: int, ny: int, nz: int,
                   lx: float, ly: float, lz: float) -> dict[str, Any]:
    """Write the state at ``path`` resampled onto another uniform channel mesh as ``out``.

    For starting a run on a finer (or other) grid from turbulence: the box is mapped by its
    fractions (x / lx, y / ly, z / lz; a box of another size is stretched), the velocity is
    interpolated trilinearly, periodic in x and y and zero at the walls z = 0 and lz, and
    rescaled to the original bulk velocity; the pressure is interpolated the same way. The
    field is not divergence-free on the new mesh: the solver's first pressure step projects it.
    """
    with np.load(path) as data:
        meta = json.loads(str(data["meta"]))
        u, p = data["U"].astype(np.float64), data["p"].astype(np.float64)
    sx, sy, sz = meta["nx"], meta["ny"], meta["nz"]
    u = u.reshape(sz, sy, sx, 3)
    p = p.reshape(sz, sy, sx)

    def along(n_src: int, n_dst: int, periodic: bool) -> tuple[np.ndarray, np.ndarray,
                                                               np.ndarray]:
        x = (np.arange(n_dst) + 0.5) / n_dst * n_src - 0.5  # source cell-centre coordinates
        i0 = np.floor(x).astype(int)
        w = x - i0
        if periodic:
            return i0 % n_src, (i0 + 1) % n_src, w
        return i0, i0 + 1, w  # -1 and n_src are the walls (index into a padded array)

    def interpolate(f: np.ndarray, wall_value: float | None) -> np.ndarray:
        for axis, (n_src, n_dst, periodic) in enumerate(((sz, nz, False), (sy, ny, True),
                                                         (sx, nx, True))):
            a, b, w = along(n_src, n_dst, periodic)
            if not periodic:  # pad with the wall value (no slip) or the nearest cell
                first = np.take(f, [0], axis) * 0 + wall_value if wall_value is not None \
                    else np.take(f, [0], axis)
                last = np.take(f, [-1], axis) * 0 + wall_value if wall_value is not None \
                    else np.take(f, [-1], axis)
                f = np.concatenate([first, f, last], axis=axis)
                a, b = a + 1, b + 1
            shape = [1] * f.ndim
            shape[axis] = len(w)
            w = w.reshape(shape)
            f = np.take(f, a, axis) * (1 - w) + np.take(f, b, axis) * w
        return f

    u_new = interpolate(u, 0.0)
    u_new *= u[..., 0].mean() / u_new[..., 0].mean()
    p_new = interpolate(p, None)
    new_meta = {**meta, "nx": nx, "ny": ny, "nz": nz, "lx": lx, "ly": ly, "lz": lz,
                "dx": lx / nx, "resampled_from": {k: meta[k] for k in
                                                  ("nx", "ny", "nz", "lx", "ly", "lz")}}
    np.savez_compressed(out, U=u_new.reshape(-1, 3).astype(np.float32),
                        p=p_new.reshape(-1).astype(np.float32), meta=json.dumps(new_meta))
    return new_meta


def load_state(path: Path, scene: Scene) -> dict[str, np.ndarray]:
    """Load a state saved by :func:`save_state` onto the scene's mesh.

    The state must have the scene's box and grid; or, for a scene with a plate, the box and grid
    of the channel above the plate (a rigid-wall state then starts the flow over the plate, and
    the plate's cells start at rest).
    """
    with np.load(path) as data:
        meta = json.loads(str(data["meta"]))
        u, p = data["U"], data["p"]
    d = scene["domain"]
    layers = round(plate_top(scene) / scene.cell_size)
    top_layers = round((d["lz"] - fluid_top(scene)) / scene.cell_size)
    above = {**d, "nz": d["nz"] - layers - top_layers,
             "lz": fluid_top(scene) - plate_top(scene)}
    for target, shift in ((d, 0), (above, layers)):
        if all(np.isclose(meta[k], target[k]) for k in ("nx", "ny", "nz", "lx", "ly", "lz")):
            break
    else:
        raise SceneError(
            f"[flow] initial_state = {path.name}: its mesh ({meta['nx']} x {meta['ny']} x "
            f"{meta['nz']} cells, box {meta['lx']} x {meta['ly']} x {meta['lz']}) fits neither "
            f"the scene's ({d['nx']} x {d['ny']} x {d['nz']}) nor the channel above its plate"
        )
    per_layer = d["nx"] * d["ny"]
    u_full = np.zeros((scene.ncells, 3), dtype=u.dtype)
    p_full = np.zeros(scene.ncells, dtype=p.dtype)
    top = top_layers if shift else 0  # the top plate's cells start at rest too
    end = scene.ncells - top * per_layer
    u_full[shift * per_layer:end] = u
    p_full[shift * per_layer:end] = p
    p_full[:shift * per_layer] = np.tile(p[:per_layer], shift) if shift else p_full[:0]
    if top:
        p_full[end:] = np.tile(p[-per_layer:], top)
    return {"U": u_full, "p": p_full, "meta": meta}


def _get(d: Any, dotted: str) -> Any:
    for part in dotted.split("."):
        d = d[part]
    return d


def _set(d: Any, dotted: str, value: Any) -> None:
    *head, last = dotted.split(".")
    for part in head:
        if part not in d:
            d[part] = {}
        d = d[part]
    d[last] = value


def _owned_values(scene: Scene, nranks: int) -> dict[str, dict[str, Any]]:
    """The value of every owned entry for this scene."""
    d, t, s, par = scene["domain"], scene["time"], scene["solver"], scene["parallel"]
    lx, ly, lz = d["lx"], d["ly"], d["lz"]
    vertices = [ExactVector(*v) for v in [(0, 0, 0), (lx, 0, 0), (lx, ly, 0), (0, ly, 0),
                                     (0, 0, lz), (lx, 0, lz), (lx, ly, lz), (0, ly, lz)]]
    if s["pressure_solver"] == "GAMG":
        p_solver = {"solver": "GAMG", "smoother": "DIC"}
    else:
        p_solver = {"solver": "PCG", "preconditioner": "DIC"}
    p_solver.update({"tolerance": s["pressure_tolerance"], "relTol": 0.01})
    plate = scene["plate"]
    if plate["enabled"]:
        ibm = {
            "type": "immersedBoundaryForce", "active": "yes", "fields": ["U"],
            "nIterations": plate["iterations"], "predictor": plate["predictor"],
            "initialGuess": plate["initial_guess"],
            "markerSource": plate["markers"], "periodic": Vector(1, 1, 0),
            "baseWalls": ["bottomWall"],  # the drag of the plate's interior fluid on its base
        }
        if plate["markers"] == "file":
            ibm["markerFile"] = f'"{MARKER_FILE}"'
        else:
            ex = scene["exchange"]
            ibm["coupling"] = {"transport": ex["transport"], "address": f'"{ex["address"]}"',
                               "directory": f'"{ex["directory"]}"', "timeout": ex["timeout"]}
        selection = {"momentumSource.selectionMode": "cellZone",
                     "momentumSource.cellZone": "fluid", "ibm": ibm}
        libs = [f'"{IBM_LIBRARY}"']
    else:
        selection = {"momentumSource.selectionMode": "all", "momentumSource.cellZone": _DELETE,
                     "ibm": _DELETE}
        libs = []
    c = scene["coupling"]
    if c["enabled"]:  # the fluid writes at the window ends of the coupler's checkpoints,
        # every number with the digits that read back to the same double
        write = {"writeControl": "timeStep",
                 "writeInterval": c["window_steps"] * c["checkpoint_every"],
                 "writePrecision": CHECKPOINT_PRECISION, "timePrecision": CHECKPOINT_PRECISION}
    else:
        write = {"writeControl": "adjustableRunTime", "writeInterval": t["write_interval"]}
    big = 10 * max(lx, ly, lz)
    top = fluid_top(scene) if fluid_top(scene) < lz else big
    fluid_box = f"({-big:g} {-big:g} {plate_top(scene):.12g}) ({big:g} {big:g} {top:.12g})"
    return {
        "system/controlDict": {
            "endTime": t["end_time"], "deltaT": t["initial_dt"], **write,
            "purgeWrite": t["purge_write"], "maxCo": t["max_courant"], "maxDeltaT": t["max_dt"],
            "libs": libs, "functions.wallShearStress": WALL_SHEAR_STRESS,
        },
        "system/topoSetDict": {"actions": _topo_actions(fluid_box)},
        "system/blockMeshDict": {
            "vertices": vertices,
            "blocks": ["hex", list(range(8)), Vector(d["nx"], d["ny"], d["nz"]), "simpleGrading",
                       Vector(1, 1, 1)],
        },
        "system/fvSolution": {
            "solvers.p": p_solver,
            "solvers.pFinal.tolerance": s["pressure_tolerance"],
            "solvers.U.tolerance": s["velocity_tolerance"],
            "PIMPLE.nOuterCorrectors": s["outer_correctors"],
            "PIMPLE.nCorrectors": s["pressure_correctors"],
        },
        "system/decomposeParDict": {
            "numberOfSubdomains": nranks, "method": par["method"],
            "coeffs.n": Vector(*decomposition(scene, nranks)),
        },
        "constant/transportProperties": {"nu": scene.nu},
        "constant/fvOptions": {"momentumSource.Ubar": Vector(1, 0, 0), **selection},
    }


def _topo_actions(box: str) -> list[dict[str, Any]]:
    """topoSet actions: the cellZone 'fluid' of the cells above the plate."""
    return [
        {"name": "fluidCells", "type": "cellSet", "action": "new", "source": "boxToCell",
         "box": box},
        {"name": "fluid", "type": "cellZoneSet", "action": "new", "source": "setToCellZone",
         "set": "fluidCells"},
    ]


def decomposition(scene: Scene, nranks: int) -> tuple[int, int, int]:
    """Split into ``nranks`` slabs along the direction with the most cells per rank."""
    d = scene["domain"]
    counts = [d["nx"], d["ny"], d["nz"]]
    axis = int(np.argmax(counts))
    if counts[axis] < 2 * nranks:
        raise SceneError(
            f"--np {nranks}: the largest direction has only {counts[axis]} cells; "
            f"each rank needs at least 2 (use fewer ranks)"
        )
    n = [1, 1, 1]
    n[axis] = nranks
    return n[0], n[1], n[2]


def _canonical(v: Any) -> Any:
    """A value as OpenFOAM reads it: dictionaries without key order, lists and vectors as
    plain token sequences (PyFoam may parse a written value into lists or strings)."""
    if isinstance(v, dict):
        return tuple(sorted((str(k), _canonical(x)) for k, x in v.items()))
    if isinstance(v, Vector):  # every digit (PyFoam's str has 6)
        return tuple(repr(float(x)) for x in v.vals)
    if isinstance(v, (list, tuple)):
        return tuple(_canonical(x) for x in v)
    return str(v)


def _tokens(v: Any) -> list[str]:
    return [t for t in re.split(r"[\s\[\]()',\"]+", str(_canonical(v))) if t]


def _same(a: Any, b: Any) -> bool:
    """Equal as OpenFOAM would read them: the same tokens, numbers equal to round-off (1e-12)
    however they are written (1000, 1000.0, 1e+03)."""
    ta, tb = _tokens(a), _tokens(b)
    if len(ta) != len(tb):
        return False
    for x, y in zip(ta, tb, strict=True):
        if x == y:
            continue
        try:
            fx, fy = float(x), float(y)
        except ValueError:
            return False
        if not math.isclose(fx, fy, rel_tol=1e-12, abs_tol=1e-300):
            return False
    return True


def _edit_dictionaries(case_dir: Path, scene: Scene, nranks: int) -> list[str]:
    """Copy missing template files, then set the owned entries; return the entries changed."""
    changed = []
    for rel, entries in _owned_values(scene, nranks).items():
        target = case_dir / rel
        if not target.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(TEMPLATE_DIR / rel, target)
        dictionary = ParsedParameterFile(str(target))
        edits = []
        for dotted, value in entries.items():
            try:
                old = _get(dictionary.content, dotted)
            except (KeyError, TypeError):
                old = None
            if value is _DELETE:
                if old is not None:
                    *head, last = dotted.split(".")
                    parent = _get(dictionary.content, ".".join(head)) if head else \
                        dictionary.content
                    del parent[last]
                    edits.append(f"{rel}:{dotted} (removed)")
            elif old is None or not _same(old, value):
                _set(dictionary.content, dotted, value)
                edits.append(f"{rel}:{dotted}")
        if edits:
            dictionary.writeFile()
            changed += edits
    for rel in _TEMPLATE_FILES:
        if not (case_dir / rel).exists():
            shutil.copyfile(TEMPLATE_DIR / rel, case_dir / rel)
    return changed


def _write_field(path: Path, values: np.ndarray, template: Path,
                 patches: dict[str, dict] | None = None) -> None:
    """Write a field file: the template's header and boundaryField (``patches``: these
    patches' conditions instead), the given internalField."""
    field = ParsedParameterFile(str(template))
    for name, condition in (patches or {}).items():
        field["boundaryField"][name] = condition
    field["internalField"] = "uniform 0"  # placeholder replaced below: PyFoam is slow on lists
    text = str(field)
    n = values.shape[0]
    if values.ndim == 2:
        body = "\n".join(f"({a:.10g} {b:.10g} {c:.10g})" for a, b, c in values)
        kind = "vector"
    else:
        body = "\n".join(f"{a:.10g}" for a in values)
        kind = "scalar"
    text = text.replace("internalField uniform 0;",
                        f"internalField nonuniform List<{kind}>\n{n}\n(\n{body}\n)\n;", 1)
    path.write_text(text)


def _write_initial_fields(case_dir: Path, scene: Scene) -> None:
    zero = case_dir / "0"
    zero.mkdir(exist_ok=True)
    u = initial_velocity(scene)
    p = scene["plate"]
    # [plate] base = "slip": the bottom wall, inside the plate, holds the plate's interior
    # fluid by no shear (docs/physics.md, "The fluid inside the plate")
    base = {"bottomWall": {"type": "slip"}} if p["enabled"] and p["base"] == "slip" else None
    _write_field(zero / "U", u, TEMPLATE_DIR / "0/U", base)
    if scene["flow"]["initial"] == "state":
        pressure = load_state(scene.resolve(scene["flow"]["initial_state"]), scene)["p"]
        _write_field(zero / "p", pressure.astype(np.float64), TEMPLATE_DIR / "0/p")
    else:
        shutil.copyfile(TEMPLATE_DIR / "0/p", zero / "p")


_ALLRUN = """#!/usr/bin/env bash
# Run this case as erosim does: mesh, (decompose), pimpleFoam, (reconstruct); logs: log.<app>.
# The sequence is erosim's own (python -m coupler.foam.run), so this script and every other way
# of starting the fluid do the same. EROSIM_ROOT: the erosim checkout (default: the one that
# wrote this case). The number of ranks is the case's numberOfSubdomains.
set -euo pipefail
cd "$(dirname "$0")"
root="${{EROSIM_ROOT:-{root}}}"
[ -f "$root/workflows/env.sh" ] || {{ echo "no erosim checkout at $root: set EROSIM_ROOT" >&2; exit 1; }}
. "$root/workflows/env.sh"
n=$(foamDictionary -entry numberOfSubdomains -value system/decomposeParDict 2>/dev/null || echo 1)
exec "$root/.venv/bin/python" -m coupler.foam.run run . --np "$n"
"""

_ALLCLEAN = """#!/usr/bin/env bash
# Remove everything a run wrote; keep the dictionaries and the initial fields in 0/.
set -euo pipefail
cd "$(dirname "$0")"
rm -rf processor* constant/polyMesh postProcessing log.*
for d in [0-9]* ; do
    case "$d" in 0) ;; *) [ -d "$d" ] && rm -rf "$d" ;; esac
done
"""


def _write_scripts(case_dir: Path) -> None:
    for name, text in (("Allrun", _ALLRUN.format(root=TEMPLATE_DIR.parents[1])), ("Allclean", _ALLCLEAN)):
        path = case_dir / name
        if not path.exists():
            path.write_text(text)
            path.chmod(path.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)


def case_scene(case_dir: Path) -> Scene:
    """The validated scene a case was written from (as recorded in ``erosim_case.json``)."""
    from coupler.scene import scene_from_dict

    info = read_case_info(case_dir)
    source = Path(info["scene_file"]) if info.get("scene_file") else None
    return scene_from_dict(info["scene"], source=source, check_files=False)


def read_case_info(case_dir: Path) -> dict[str, Any]:
    """The erosim record of a case (``erosim_case.json``)."""
    path = Path(case_dir) / CASE_INFO
    if not path.is_file():
        raise FileNotFoundError(f"{case_dir} is not an erosim case: {CASE_INFO} is missing")
    return json.loads(path.read_text())


def write_case(scene: Scene, case_dir: str | Path, nranks: int | None = None,
               new_initial_fields: bool = False) -> list[str]:
    """Write or update the OpenFOAM case for ``scene`` in ``case_dir``.

    Parameters
    ----------
    scene
        The validated scene.
    case_dir
        Target folder; created if missing. An existing case is edited in place: only the owned
        entries change, hand edits elsewhere are kept.
    nranks
        MPI ranks to decompose for (default: the scene's ``[parallel] ranks``).
    new_initial_fields
        Rewrite ``0/U`` and ``0/p`` even if they exist.

    Returns
    -------
    list of str
        The owned entries whose values changed ("file:entry"), empty if the case was up to date.
    """
    case_dir = Path(case_dir)
    nranks = nranks or scene["parallel"]["ranks"]
    if nranks > 1:
        decomposition(scene, nranks)  # raises a SceneError if the grid cannot be split
    fresh = not (case_dir / CASE_INFO).exists()
    old = json.loads((case_dir / CASE_INFO).read_text()) if not fresh else {}
    # the plate's base is the bottom wall's condition in the velocity fields themselves
    base = scene["plate"]["base"] if scene["plate"]["enabled"] else "no_slip"
    old_plate = old.get("scene", {}).get("plate", {})
    old_base = old_plate.get("base", "no_slip") if old_plate.get("enabled") else "no_slip"
    base_changed = bool(old) and old_base != base
    if base_changed and any(t > 0 for t, _ in time_directories(case_dir)):
        raise SceneError(f"[plate] base = {base!r}: {case_dir} was run with {old_base!r}, and "
                         "its written times hold that bottom wall; write the case to a new "
                         "folder")
    case_dir.mkdir(parents=True, exist_ok=True)
    changed = _edit_dictionaries(case_dir, scene, nranks)
    if fresh or new_initial_fields or base_changed or not (case_dir / "0" / "U").exists():
        _write_initial_fields(case_dir, scene)
        if base_changed:
            changed.append(f"0/U:boundaryField.bottomWall ([plate] base = {base!r})")
    if scene["plate"]["enabled"]:
        write_marker_file(case_dir / MARKER_FILE, scene_markers(scene))
    _write_scripts(case_dir)
    d = scene["domain"]
    if old and (any(old["mesh"][k] != d[k] for k in ("nx", "ny", "nz", "lx", "ly", "lz"))
                or old["scene"].get("plate") != scene["plate"]):
        shutil.rmtree(case_dir / "constant" / "polyMesh", ignore_errors=True)
    info = {
        "erosim_version": __version__,
        "scene_name": scene.name,
        "scene_file": str(scene.source) if scene.source else None,
        "scene_digest": scene.digest(),
        "scene": scene.values,
        "mesh": {**{k: d[k] for k in ("nx", "ny", "nz", "lx", "ly", "lz")}, "dx": scene.cell_size},
        "reynolds_bulk": scene["flow"]["reynolds_bulk"],
        "nu": scene.nu,
        "bulk_velocity": 1.0,
        "walls": {"bottom_z": plate_top(scene), "top_z": fluid_top(scene)},
        "plate": ({**scene["plate"], "marker_file": MARKER_FILE,
                   "layers": round(scene["plate"]["height"] / scene.cell_size)}
                  if scene["plate"]["enabled"] else None),
        "ranks": nranks,
    }
    (case_dir / CASE_INFO).write_text(json.dumps(info, indent=2))
    return changed
