"""The channel box, grid, walls and viscosity of a case, as ``erosim case`` records them.

The channel is periodic in x (streamwise) and y (spanwise) with walls normal to z. Everything
is non-dimensional as the case generator writes it: lengths in channel heights, velocities in
bulk velocities, kinematic stresses in ``U_b**2`` (rho = 1), ``nu = 1/Re``. The grid is
uniform and cubic; cell ``i + nx*(j + ny*k)`` (z slowest) has its centre at height
``(k + 0.5) dx``. The walls default to the mesh ends; a case over a plate records the plate's
top face as ``walls.bottom_z``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from coupler.channel.errors import StatsError

__all__ = ["CASE_FILE", "ChannelGeometry", "fluid_height", "load_channel_geometry"]

#: The case's metadata file, written by ``erosim case``.
CASE_FILE = "erosim_case.json"


@dataclass(frozen=True)
class ChannelGeometry:
    """The channel box, grid and viscosity read from ``erosim_case.json``.

    Attributes
    ----------
    nx, ny, nz : int
        Cells in x, y, z.
    lx, ly, lz : float
        Box lengths (channel heights).
    dx : float
        Uniform cubic cell size.
    nu : float
        Kinematic viscosity, 1/Re.
    reynolds_bulk : float
        Bulk Reynolds number on the full height.
    bottom_z, top_z : float
        Wall positions.
    """

    nx: int
    ny: int
    nz: int
    lx: float
    ly: float
    lz: float
    dx: float
    nu: float
    reynolds_bulk: float
    bottom_z: float
    top_z: float

    @property
    def n_cells(self) -> int:
        """Number of cells, nx*ny*nz."""
        return self.nx * self.ny * self.nz

    @property
    def half_height(self) -> float:
        """Half the wall-to-wall distance, h."""
        return 0.5 * (self.top_z - self.bottom_z)

    @property
    def z(self) -> np.ndarray:
        """Cell-centre heights ``(k + 0.5) dx``."""
        return (np.arange(self.nz) + 0.5) * self.dx


def _require(table: dict, key: str, kind: type, path: Path) -> Any:
    """Fetch ``table[key]`` as ``kind`` or raise a StatsError naming the key."""
    if key not in table:
        raise StatsError(f"{path}: missing key '{key}'")
    value = table[key]
    if kind is int and not (isinstance(value, int) and not isinstance(value, bool)):
        raise StatsError(f"{path}: key '{key}' = {value!r}, expected an integer")
    if kind is float and not (isinstance(value, (int, float)) and not isinstance(value, bool)):
        raise StatsError(f"{path}: key '{key}' = {value!r}, expected a number")
    return kind(value)


def fluid_height(case_dir: str | Path) -> float:
    """The height between a case's walls (its plates' faces, where it has plates), from
    ``erosim_case.json``; any grid, graded in z too."""
    path = Path(case_dir) / CASE_FILE
    if not path.is_file():
        raise StatsError(f"{path}: not found; is {case_dir} a case written by 'erosim case'?")
    meta = json.loads(path.read_text())
    lz = _require(meta.get("mesh", {}), "lz", float, path)
    walls = meta.get("walls", {"bottom_z": 0.0, "top_z": lz})
    return _require(walls, "top_z", float, path) - _require(walls, "bottom_z", float, path)


def load_channel_geometry(case_dir: str | Path) -> ChannelGeometry:
    """Read the channel geometry from ``<case_dir>/erosim_case.json``.

    Parameters
    ----------
    case_dir : str or Path
        The case directory written by ``erosim case``.

    Returns
    -------
    ChannelGeometry

    Raises
    ------
    StatsError
        If the file is missing or unreadable, or a key is missing or inconsistent
        (``nz*dx`` must equal ``lz``, likewise in x and y).
    """
    path = Path(case_dir) / CASE_FILE
    if not path.is_file():
        raise StatsError(f"{path}: not found; is {case_dir} a case written by 'erosim case'?")
    try:
        meta = json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise StatsError(f"{path}: not valid JSON ({error})") from None
    mesh = meta.get("mesh")
    if not isinstance(mesh, dict):
        raise StatsError(f"{path}: missing table 'mesh'")
    if mesh.get("wall_grading", 1.0) != 1.0:
        raise StatsError(f"{path}: the cells are graded in z (wall_grading = "
                         f"{mesh['wall_grading']:g}); the plane statistics need uniform cubes "
                         "(the graded channel is a reference through its G: "
                         "coupler.immersed_wall.gradient)")
    counts = {key: _require(mesh, key, int, path) for key in ("nx", "ny", "nz")}
    lengths = {key: _require(mesh, key, float, path) for key in ("lx", "ly", "lz", "dx")}
    nu = _require(meta, "nu", float, path)
    reynolds = _require(meta, "reynolds_bulk", float, path)
    walls = meta.get("walls", {"bottom_z": 0.0, "top_z": lengths["lz"]})
    bottom_z = _require(walls, "bottom_z", float, path)
    top_z = _require(walls, "top_z", float, path)
    for axis in "xyz":
        n, length = counts[f"n{axis}"], lengths[f"l{axis}"]
        # 1e-9 relative: the JSON holds the generator's floats, written with full precision.
        if n < 1 or not math.isclose(n * lengths["dx"], length, rel_tol=1e-9):
            raise StatsError(
                f"{path}: mesh.n{axis} * mesh.dx = {n} * {lengths['dx']} != mesh.l{axis} = "
                f"{length}; expected a uniform cubic grid"
            )
    if counts["nz"] < 4:
        raise StatsError(f"{path}: mesh.nz = {counts['nz']}, need at least 4 cells across")
    if not 0.0 <= bottom_z < top_z <= lengths["lz"]:
        raise StatsError(
            f"{path}: walls.bottom_z = {bottom_z}, walls.top_z = {top_z}; "
            f"expected 0 <= bottom_z < top_z <= lz = {lengths['lz']}"
        )
    if nu <= 0:
        raise StatsError(f"{path}: key 'nu' = {nu}, expected a positive number")
    return ChannelGeometry(
        nx=counts["nx"],
        ny=counts["ny"],
        nz=counts["nz"],
        lx=lengths["lx"],
        ly=lengths["ly"],
        lz=lengths["lz"],
        dx=lengths["dx"],
        nu=nu,
        reynolds_bulk=reynolds,
        bottom_z=bottom_z,
        top_z=top_z,
    )
