"""Scene -> OpenFOAM case: mesh, transport, schemes, solver settings, driving force, initial field.

The case is an ordinary OpenFOAM case with its own ``Allrun``/``Allclean``. erosim copies the
template dictionaries (``coupler/foam/template``, package data) once and then *edits* them with PyFoam: it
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
from coupler.foam.case_info import CASE_INFO
from coupler.foam.flow_state import initial_velocity, load_state
from coupler.foam.rigid_plate import fluid_top, plate_top, scene_markers
from coupler.foam.run import project_root
from coupler.foam.times import time_directories
from coupler.scene import Scene, SceneError


class ExactVector(Vector):
    """A PyFoam Vector written with every digit (PyFoam's own writes '%g': 6 significant digits,
    so a box of 4/24 became 0.166667 and its cells missed the cubic-mesh check by 2e-6)."""

    def __str__(self) -> str:
        return "(" + " ".join(repr(float(v)) if isinstance(v, float) else str(v)
                              for v in self.vals) + ")"

__all__ = [
    "OWNED_ENTRIES",
    "TEMPLATE_DIR",
    "write_case",
]

TEMPLATE_DIR = Path(__file__).resolve().parent / "template"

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
                       _grading(d["wall_grading"])],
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


def _grading(wall_grading: float) -> Any:
    """blockMesh's simpleGrading: uniform, or z graded towards both walls (the two halves of
    :func:`coupler.scene.z_faces`)."""
    if wall_grading == 1.0:
        return Vector(1, 1, 1)
    return [1, 1, [[0.5, 0.5, wall_grading], [0.5, 0.5, 1.0 / wall_grading]]]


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
    for name, text in (("Allrun", _ALLRUN.format(root=project_root())), ("Allclean", _ALLCLEAN)):
        path = case_dir / name
        if not path.exists():
            path.write_text(text)
            path.chmod(path.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)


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
        "mesh": {**{k: d[k] for k in ("nx", "ny", "nz", "lx", "ly", "lz")}, "dx": scene.cell_size,
                 **({"wall_grading": d["wall_grading"]} if d["wall_grading"] != 1.0 else {})},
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
