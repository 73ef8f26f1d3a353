"""The run a report reads: its history (streamed), scene, scales and particle lattice.

``history.h5`` may be growing while the report reads it (a run in progress): it is opened
read-only without HDF5 file locking, and every per-window dataset is read in blocks of rows
(:meth:`RunData.blocks`), never whole. The datasets the run appends to may differ by one row
while a window is being written: :attr:`RunData.n_windows` is the shortest of them, and only
rows below it are read. The writer is not in SWMR mode, so a read may meet chunks written
after the file was opened ("addr overflow"): :meth:`RunData.read` then reopens the file and
tries again.

Axes: the history keeps the solid's axes; a plane-strain plate's solid y is the fluid's z.
Everything here is returned in the fluid's axes (x streamwise, y spanwise, z wall-normal).
Units: SI, converted by the run's :class:`~coupler.scaling.Scaling`; times are counted from the
start of the solid as the history defines it (:func:`coupler.coupling.history.coupling_start_time`).
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from coupler.coupling.history import BROKEN_BOND, DETACHMENT, coupling_start_time, solid_lattice
from coupler.scaling import Scaling

__all__ = ["RunData", "open_run"]

#: Rows per block when streaming per-window datasets (damage, loads): small enough for the
#: thesis plate (580 608 particles, 4 rows ~ 5 MB of float16), large enough for few reads.
BLOCK_ROWS = 16
#: Rows per block for the broken-bond table (6 float64 each: 1e6 rows = 48 MB).
BOND_BLOCK_ROWS = 1_000_000
#: Reopen-and-retry attempts for a read that meets data written after the file was opened.
READ_RETRIES = 5


@dataclass
class RunData:
    """What the analyses need from one coupled run.

    Attributes
    ----------
    run_dir : Path
    h5 : h5py.File
        The open history (read-only, no locking).
    scene : dict
        The scene's values (as ``erosim_case.json`` / the history recorded them).
    scaling : Scaling
        The run's scales L0, U0, T0, rho_f (the history's, else the scene's).
    dx : float
        The fluid's cell size in L0.
    spacing : float
        The solid lattice's spacing [m] (the fluid's cell on a matching plate; a history from
        before non-matching plates records none, and has the fluid's).
    plane_strain : bool
        A 2D plate (solid x-y is fluid x-z).
    reference : numpy.ndarray
        ``(n, 3)`` particle positions at rest [m], fluid axes.
    anchored : numpy.ndarray
        Fixed particles.
    surface : numpy.ndarray
        Indices of the top layer at rest (the particles whose loads the history keeps).
    n_windows : int
        Complete windows in the history.
    window_index, time_s, coupled, eroded_count, bonds_broken : numpy.ndarray
        Per window: number, fluid time [s], 1 once the solid moves, eroded particles so far,
        bonds broken so far.
    t0_solid : float
        Fluid time [s] at which the solid starts (end of the spin-up): the thesis's t = 0
        (:func:`~coupler.coupling.history.coupling_start_time`).
    detachments : numpy.ndarray
        ``(n_eroded, 9)`` rows, columns as
        :data:`~coupler.coupling.history.DETACHMENT`, vectors in the fluid's axes.
    notes : list of str
        What the data lacked, for the report's "missing" list.
    """

    run_dir: Path
    h5: h5py.File
    scene: dict
    scaling: Scaling
    dx: float
    spacing: float
    plane_strain: bool
    reference: np.ndarray
    anchored: np.ndarray
    surface: np.ndarray
    n_windows: int
    window_index: np.ndarray
    time_s: np.ndarray
    coupled: np.ndarray
    eroded_count: np.ndarray
    bonds_broken: np.ndarray
    t0_solid: float
    detachments: np.ndarray
    n_bonds: int = 0
    notes: list[str] = field(default_factory=list)
    _lattice: tuple | None = field(default=None, repr=False)

    @property
    def spacing_l0(self) -> float:
        """The solid lattice's spacing in L0."""
        return float(self.scaling.position_to_fluid(self.spacing))

    @property
    def cell(self) -> float:
        """The fluid's cell size [m] (a plane-strain plate's out-of-plane thickness)."""
        return float(self.scaling.position_to_solid(self.dx))

    # -- axes ------------------------------------------------------------------------------
    def to_fluid(self, v: np.ndarray) -> np.ndarray:
        """Solid-axes vectors ``(..., 3)`` in the fluid's axes."""
        if not self.plane_strain:
            return v
        out = np.zeros_like(v)
        out[..., 0], out[..., 2] = v[..., 0], v[..., 1]
        return out

    # -- derived per-window quantities ----------------------------------------------------------
    @property
    def t_solid(self) -> np.ndarray:
        """Time since the solid started [s] per window (negative during the spin-up)."""
        return self.time_s - self.t0_solid

    @property
    def lengths(self) -> tuple[float, float, float]:
        """Box lengths lx, ly, lz [m]."""
        d = self.scene["domain"]
        lx, ly, lz = self.scaling.position_to_solid(np.array([d["lx"], d["ly"], d["lz"]]))
        return float(lx), float(ly), float(lz)

    @property
    def lengths_l0(self) -> tuple[float, float, float]:
        """Box lengths lx, ly, lz in L0 (from :attr:`lengths`)."""
        lx, ly, lz = self.scaling.position_to_fluid(np.array(self.lengths))
        return float(lx), float(ly), float(lz)

    @property
    def plate_height(self) -> float:
        """h_p [m]."""
        return float(self.scaling.position_to_solid(self.scene["plate"]["height"]))

    @property
    def area(self) -> float:
        """Plate area lx ly [m^2] (plane strain: lx times one fluid cell)."""
        lx, ly, _ = self.lengths
        return lx * (self.cell if self.plane_strain else ly)

    @property
    def plate_stress(self) -> np.ndarray:
        """Per window the fluid's streamwise force on the plate over its area [Pa]: the bed
        shear stress, form drag of an eroded surface included."""
        return self.read("windows/force_n", np.s_[:self.n_windows, 0]) / self.area

    @property
    def detachment_window(self) -> np.ndarray:
        """Per particle the window number of its detachment (max int64 if intact)."""
        out = np.full(len(self.reference), np.iinfo(np.int64).max)
        if len(self.detachments):
            particles = self.detachments[:, DETACHMENT.particle].astype(np.int64)
            np.minimum.at(out, particles,
                          self.detachments[:, DETACHMENT.window].astype(np.int64))
        return out

    @property
    def lattice(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[int, int, int]]:
        """Column indices ix, iy and layer index iz (0 = lowest) of every particle, and the
        lattice shape (nx, ny, nz); from the rest positions (plane strain: ny = 1)."""
        if getattr(self, "_lattice", None) is None:
            r = self.reference
            ix = np.floor(r[:, 0] / self.spacing + 1e-6).astype(np.int64)
            iy = np.floor(r[:, 1] / self.spacing + 1e-6).astype(np.int64)
            iz = np.rint((r[:, 2] - r[:, 2].min()) / self.spacing).astype(np.int64)
            for a in (ix, iy):
                a -= a.min()
            shape = (int(ix.max()) + 1, int(iy.max()) + 1, int(iz.max()) + 1)
            self._lattice = (ix, iy, iz, shape)
        return self._lattice

    def column_heights(self, eroded: np.ndarray) -> np.ndarray:
        """``(nx, ny)`` plate height [m] per particle column: the top face of its highest
        intact free particle (0: the column is eroded down to the anchored layers)."""
        ix, iy, _, shape = self.lattice
        top = self.reference[:, 2] + 0.5 * self.spacing
        keep = ~eroded & ~self.anchored
        height = np.zeros(shape[:2])
        np.maximum.at(height, (ix[keep], iy[keep]), top[keep])
        return height

    def eroded_mask(self, window: int) -> np.ndarray:
        """Particles detached at or before window number ``window``."""
        return self.detachment_window <= window

    @property
    def first_detachment(self) -> int | None:
        """Row position (0-based) of the first window with a detachment, None if none."""
        if not len(self.detachments):
            return None
        first = int(self.detachments[:, DETACHMENT.window].min())
        hits = np.flatnonzero(self.window_index == first)
        return int(hits[0]) if hits.size else None

    # -- reading -----------------------------------------------------------------------------
    def read(self, name: str, selection: Any = ()) -> np.ndarray:
        """``h5[name][selection]``, reopening the file when a run in progress moved it on."""
        for attempt in range(READ_RETRIES):
            try:
                return np.asarray(self.h5[name][selection])
            except (OSError, KeyError):
                if attempt == READ_RETRIES - 1:
                    raise
                self.h5.close()
                time.sleep(0.2 * (attempt + 1))
                self.h5 = h5py.File(self.run_dir / "history.h5", "r", locking=False)
        raise AssertionError("unreachable")

    @property
    def has_exposed_loads(self) -> bool:
        """Whether the history records the loads of the exposed surface for every window."""
        h5 = self.h5
        return ("exposed_loads" in h5 and h5["exposed_loads"].shape[0] >= self.n_windows
                and self.n_windows > 0
                and bool((h5["exposed_particle"][:self.n_windows, 0] > -2).all()))

    # -- streaming ---------------------------------------------------------------------------
    def blocks(self, name: str, rows: np.ndarray | None = None,
               block: int = BLOCK_ROWS) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """Yield ``(row positions, data)`` of a per-window dataset, ``block`` rows at a time.

        Parameters
        ----------
        name : str
            ``damage``, ``surface_loads``, ``surface_displacement``, ``exposed_loads`` or
            ``exposed_particle``.
        rows : numpy.ndarray, optional
            Sorted row positions to read (default: every complete window).
        """
        if rows is None:
            rows = np.arange(self.n_windows)
        rows = np.asarray(rows, dtype=np.int64)
        rows = rows[rows < self.n_windows]
        i = 0
        while i < len(rows):
            start = rows[i]
            stop = min(start + block, rows[-1] + 1)
            chunk = self.read(name, np.s_[start:stop])
            take = rows[(rows >= start) & (rows < stop)]
            yield take, chunk[take - start]
            i += len(take)

    def bond_blocks(self, block: int = BOND_BLOCK_ROWS) -> Iterator[np.ndarray]:
        """Yield blocks of ``broken_bonds`` rows (columns as
        :data:`~coupler.coupling.history.BROKEN_BOND`, the deformed vector in fluid axes)."""
        total = self.n_bonds
        last = self.window_index[-1] if self.n_windows else -1
        for start in range(0, total, block):
            rows = self.read("broken_bonds", np.s_[start:min(start + block, total)])
            rows = rows[rows[:, BROKEN_BOND.window] <= last]
            rows[:, BROKEN_BOND.vector] = self.to_fluid(rows[:, BROKEN_BOND.vector])
            yield rows

    def close(self) -> None:
        """Close the history."""
        self.h5.close()


def _scene(run_dir: Path, h5: h5py.File) -> dict:
    info = run_dir / "erosim_case.json"
    if info.is_file():
        return json.loads(info.read_text())["scene"]
    raw = h5["static"].attrs.get("scene")
    if raw is None:
        raise FileNotFoundError(f"{run_dir}: neither erosim_case.json nor a scene in history.h5")
    return json.loads(raw)


def open_run(run_dir: str | Path) -> RunData:
    """Open a coupled run folder for reading (it may still be running).

    Raises
    ------
    FileNotFoundError
        If the folder has no ``history.h5``.
    ValueError
        If the history holds no complete window.
    """
    run_dir = Path(run_dir)
    path = run_dir / "history.h5"
    if not path.is_file():
        raise FileNotFoundError(f"{run_dir}: no history.h5 (is it a coupled run by 'erosim run'?)")
    h5 = h5py.File(path, "r", locking=False)
    scene = _scene(run_dir, h5)
    static = h5["static"]
    w = h5["windows"]
    lengths = [w[name].shape[0] for name in ("index", "time_s", "coupled", "eroded")]
    lengths += [h5[name].shape[0] for name in ("damage", "surface_loads")]
    n = min(lengths)
    if n == 0:
        h5.close()
        raise ValueError(f"{path}: no complete coupling window yet")
    plane_strain = scene["solid"]["dimension"] == "plane_strain"
    scaling = Scaling.from_history_attrs(static.attrs, scene["units"])
    d = scene["domain"]
    dx = float(static.attrs.get("dx", d["lx"] / d["nx"]))
    solid_spacing, _ = solid_lattice(static.attrs, scene)
    data = RunData(
        run_dir=run_dir, h5=h5, scene=scene, scaling=scaling, dx=dx,
        spacing=float(scaling.position_to_solid(solid_spacing)),
        plane_strain=plane_strain, reference=np.zeros((0, 3)),
        anchored=static["anchored"][:].astype(bool), surface=static["surface"][:],
        n_windows=n, window_index=w["index"][:n], time_s=w["time_s"][:n],
        coupled=w["coupled"][:n].astype(bool), eroded_count=w["eroded"][:n],
        bonds_broken=w["bonds_broken"][:n], t0_solid=0.0, detachments=np.zeros((0, 9)))
    data.reference = data.to_fluid(static["reference_positions"][:])
    data.t0_solid = coupling_start_time(h5, n, scaling)
    if not data.coupled.any():
        data.notes.append("the solid never moved (every window is spin-up): damage, erosion "
                          "and elastic-wall loads are those of a rigid plate")
    data.n_bonds = int(h5["broken_bonds"].shape[0])
    n_det = int(h5["detachments"].shape[0])
    det = data.read("detachments", np.s_[:n_det]) if n_det else np.zeros((0, 9))
    det = det[det[:, DETACHMENT.window] <= data.window_index[-1]] if len(det) else det
    if len(det):
        det[:, DETACHMENT.position] = data.to_fluid(det[:, DETACHMENT.position])
        det[:, DETACHMENT.load] = data.to_fluid(det[:, DETACHMENT.load])
    data.detachments = det
    return data
