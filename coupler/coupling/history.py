"""The HDF5 history of a coupled run: one row per coupling window, appended as the run goes.

Layout of ``history.h5`` (every dataset has ``units`` and ``description`` attributes):

- ``/static``: particle reference positions [m], anchored flags, the surface particles (the top
  layer, whose loads are kept every window), the scene (JSON attribute), the scales, the
  fluid's cell ``dx`` (L0) and the solid lattice: ``solid_spacing`` (L0) and ``solid_shape``
  (particles per axis, the thickness last with the anchored layers; plane strain: two axes).
  Histories written before the solid lattice could differ from the fluid's have neither: their
  solid spacing is ``dx`` (:func:`solid_lattice`).
- ``/windows``: ``index``, ``time`` (fluid, T0), ``time_s`` [s], ``duration`` (T0), ``steps``,
  ``coupled`` (1 once the solid moves), ``force`` and ``force_n`` (total force of the fluid on
  the plate, non-dimensional and [N]), ``solid_load_n`` (the total load the solid received
  [N]), ``eroded``, ``bonds_broken``, ``residual``, ``timing`` (fluid, solid, exchange,
  coupler) [s]; the coupler's part is the rest of the window, the writing of the window's own
  row included (histories written before 2026-12-18 leave that out).
- ``/surface_loads``: (window, surface particle, 3) loads b [N/m^3] of the top layer.
- ``/surface_displacement``: (window, surface particle, 3) displacement [m] of the top layer.
- ``/exposed_particle``: (window, column) the particle the fluid sees in each column of the
  plate (its topmost intact particle; -1 where eroded through), columns in the order of
  ``static/surface``; ``/exposed_loads``: (window, column, 3) the loads b [N/m^3] on it. As the
  plate erodes these follow the surface down, where ``surface_loads`` keeps the original layer.
  On a plate whose solid lattice is finer than the fluid's cells, the loads of both are the
  column's, summed through the thickness (a surface cell's force is shared out over the
  particles it overlaps, about dx / ds layers deep): b ds is the column's traction, as it is
  the top particle's on a matching plate.
- ``/damage``: (window, particle) damage phi (float16).
- ``/broken_bonds``: rows (window, i, j, x, y, z): bonds that broke and their deformed bond
  vector [m] (:data:`BROKEN_BOND` names the columns).
- ``/detachments``: rows (window, time_s, particle, x, y, z, bx, by, bz): particles that reached
  damage 1, the solid's clock at the window's end, where, and the load on them in the window
  before (:data:`DETACHMENT` names the columns).

The row tables and the window fields with columns (``timing``, the forces) carry a ``columns``
attribute with their column names (files written before it have none; the layout is the same).
Readers take columns by name: ``rows[:, DETACHMENT.position]``, ``timing[:, TIMING.fluid]``.

Time since coupling. The thesis counts time from the start of the solid (t = 0). In a history
that is :func:`coupling_start_time`: the fluid time at the end of the last spin-up window (the
start of the first window with ``coupled`` = 1). :func:`time_since_coupling` gives every
window's end on that clock (negative during the spin-up); every reader uses these two. The
``time_s`` column of ``detachments`` is the solid's own clock instead: the same in the
serial-explicit scheme, one window behind in the parallel-explicit one (its solid integrates a
window's loads during the next window).

The file is flushed after each window, so a run that dies keeps every finished window. A restart
truncates the history to its checkpoint's window.

A full or read-only disk. HDF5 cannot be trusted to fail cleanly: on "No space left on device"
(HDF5 2.0 through h5py 3.16, seen) its write errors surface in dataset closes whose exceptions
are only printed, and the process then aborts with a corrupted heap. So HDF5 never meets a full
disk here: before a window is written, :meth:`History.append` has the file system allocate the
blocks that window can take (``fallocate`` beyond the end of the file, the file's size
unchanged; where that is not supported, the free space is checked instead). When they cannot be
had, the append raises ``OSError`` (ENOSPC, EROFS...) before anything is written, and the file
holds the windows before it, whole. The window's rows go in with ``windows/index`` last, and a
history opened to continue whose datasets differ in length (a writer killed inside a window) is
cut back to its last whole window.
"""

from __future__ import annotations

import ctypes
import errno
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

import h5py
import numpy as np

from coupler.scaling import Scaling

__all__ = ["BROKEN_BOND", "DETACHMENT", "TIMING", "BrokenBondColumns", "DetachmentColumns",
           "History", "TimingColumns", "coupling_start_time", "solid_lattice",
           "time_since_coupling"]


class DetachmentColumns(NamedTuple):
    """Columns of a ``detachments`` row (solid axes, SI)."""

    window: int = 0  #: window number
    time_s: int = 1  #: the solid's clock at the window's end [s]
    particle: int = 2  #: particle index
    position: slice = slice(3, 6)  #: position at detachment [m]
    load: slice = slice(6, 9)  #: load b in the window before [N/m^3]


class BrokenBondColumns(NamedTuple):
    """Columns of a ``broken_bonds`` row (solid axes, SI)."""

    window: int = 0  #: window number
    i: int = 1  #: first particle
    j: int = 2  #: second particle
    vector: slice = slice(3, 6)  #: deformed bond vector x_j - x_i at breaking [m]


class TimingColumns(NamedTuple):
    """Columns of ``windows/timing``: wall time [s] of each part of a window."""

    fluid: int = 0
    solid: int = 1
    exchange: int = 2
    coupler: int = 3


#: Where each quantity sits in a ``detachments`` row.
DETACHMENT = DetachmentColumns()
#: Where each quantity sits in a ``broken_bonds`` row.
BROKEN_BOND = BrokenBondColumns()
#: Where each part's wall time sits in a ``windows/timing`` row.
TIMING = TimingColumns()


def _column_names(layout: NamedTuple, vectors: dict[str, tuple[str, str, str]]) -> list[str]:
    """The ``columns`` attribute of a row table: a name per column, ``vectors`` naming the
    components of the layout's slices."""
    names: list[str] = []
    for name, where in zip(layout._fields, layout, strict=True):
        names += list(vectors[name]) if isinstance(where, slice) else [name]
    return names

_WINDOW_FIELDS = {
    "index": ((), "i8", "", "window number from the start of the run"),
    "time": ((), "f8", "T0", "fluid time at the end of the window"),
    "time_s": ((), "f8", "s", "physical time at the end of the window"),
    "duration": ((), "f8", "T0", "window length"),
    "steps": ((), "i4", "", "fluid steps in the window"),
    "coupled": ((), "i1", "", "1 once the solid moves (after the spin-up)"),
    "force": ((3,), "f8", "rho_f U0^2 L0^2", "total window-mean force of the fluid on the plate"),
    "force_n": ((3,), "f8", "N", "the same in newtons"),
    "solid_load_n": ((3,), "f8", "N", "total load the solid received, sum b_i V_i"),
    "eroded": ((), "i8", "", "eroded particles so far"),
    "bonds_broken": ((), "i8", "", "bonds broken so far"),
    "residual": ((), "f8", "U0", "largest no-slip residual at the markers in the window"),
    "timing": ((4,), "f8", "s", "wall time: fluid, solid, exchange, coupler"),
}
#: Column names of the window fields with several columns (the ``columns`` attribute).
_WINDOW_COLUMNS = {"timing": TimingColumns._fields, "force": ("x", "y", "z"),
                   "force_n": ("x", "y", "z"), "solid_load_n": ("x", "y", "z")}


def _dataset(group: h5py.Group, name: str, shape: tuple, dtype: str, units: str,
             description: str, chunk_rows: int = 64, compress: bool = True) -> h5py.Dataset:
    """An appendable dataset of rows of ``shape``.

    Rows of more than 16 values are compressed with LZF (h5py's own filter: 6x faster to write
    than gzip at about the same size; files written with gzip before read the same), one window
    a chunk (``chunk_rows`` = 1 for them): a compressed chunk that later rows join is
    rewritten, and may move, at every flush, so a writer killed inside a flush can leave the
    chunk of earlier windows unreadable ("filter returned failure during read", seen); a chunk
    written once is never touched again. ``compress`` False leaves out rows LZF cannot shrink
    (on the thesis lattice: the surface displacements 1.09x, the exposed particles' indices
    1.01x, against 4.7x for the damage and 1.6x for the loads): compressing them cost time in
    every window's flush for no space. Small rows stay uncompressed, their chunks rewritten in
    place with the earlier rows' bytes unchanged.
    """
    ds = group.create_dataset(name, shape=(0, *shape), maxshape=(None, *shape), dtype=dtype,
                              chunks=(chunk_rows, *shape) if shape else (chunk_rows,),
                              compression="lzf" if compress and np.prod(shape or (1,)) > 16
                              else None)
    ds.attrs["units"] = units
    ds.attrs["description"] = description
    return ds


def _append(ds: h5py.Dataset, rows: np.ndarray) -> None:
    rows = np.asarray(rows)
    n = ds.shape[0]
    ds.resize(n + len(rows), axis=0)
    ds[n:] = rows


#: The datasets that get one row per window.
_PER_WINDOW = ("surface_loads", "surface_displacement", "damage", "exposed_particle",
               "exposed_loads")
#: Bytes reserved for HDF5's own records (object headers, chunk indices) per dataset written.
_METADATA_BYTES = 8 << 10

_FALLOC_FL_KEEP_SIZE = 1
_libc = ctypes.CDLL(None, use_errno=True)  # the C library the interpreter runs on
_fallocate = getattr(_libc, "fallocate", None)
if _fallocate is not None:
    _fallocate.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_longlong, ctypes.c_longlong]
    _fallocate.restype = ctypes.c_int


def reserve_space(path: Path, nbytes: int) -> None:
    """Have the file system allocate ``nbytes`` past the end of the file ``path`` (its size
    unchanged), so that writes up to there cannot meet a full disk.

    Raises
    ------
    OSError
        ENOSPC (or EDQUOT) when the blocks cannot be had, EROFS on a read-only file system, ...
        Where ``fallocate`` is not supported, ENOSPC when less than ``nbytes`` are free.
    """
    fd = os.open(path, os.O_RDWR)
    try:
        size = os.fstat(fd).st_size
        if _fallocate is not None:
            if _fallocate(fd, _FALLOC_FL_KEEP_SIZE, size, nbytes) == 0:
                return
            code = ctypes.get_errno()
            if code not in (errno.EOPNOTSUPP, errno.ENOSYS, errno.EINVAL):
                raise OSError(code, os.strerror(code), str(path))
        fs = os.statvfs(fd)
        if fs.f_bavail * fs.f_frsize < nbytes:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
    finally:
        os.close(fd)


def _chunk_bytes(ds: h5py.Dataset) -> int:
    """The bytes of one chunk of ``ds`` (uncompressed: a bound on what a row can add)."""
    return int(np.prod(ds.chunks)) * ds.dtype.itemsize


def _exposed_datasets(h5: h5py.File, n_columns: int, missing_rows: int = 0) -> None:
    part = _dataset(h5, "exposed_particle", (n_columns,), "i4", "",
                    "per column the particle the fluid sees (topmost intact; -1: eroded "
                    "through), columns ordered as static/surface", chunk_rows=1, compress=False)
    loads = _dataset(h5, "exposed_loads", (n_columns, 3), "f4", "N/m^3",
                     "loads b on the exposed particle of each column", chunk_rows=1)
    if missing_rows:  # windows recorded before: unknown
        _append(part, np.full((missing_rows, n_columns), -2, np.int32))
        _append(loads, np.full((missing_rows, n_columns, 3), np.nan, np.float32))


class History:
    """Open (create or continue) ``history.h5``."""

    def __init__(self, path: str | Path, static: dict | None = None,
                 truncate_to: int | None = None) -> None:
        self.path = Path(path)
        self._fixed_window_bytes: int | None = None
        self._datasets: dict[str, h5py.Dataset] = {}
        fresh = not self.path.exists()
        self.h5 = h5py.File(self.path, "a")
        try:
            if fresh:
                reserve_space(self.path, _static_bytes(static or {}))
                self._create(static or {})
            else:
                reserve_space(self.path, self._window_bytes(0, 0))
                whole = self.whole_windows
                if whole < self.windows or any(
                        self.h5[name].shape[0] > whole for name in _PER_WINDOW
                        if name in self.h5):
                    self.truncate(whole)  # a writer killed inside a window
            if truncate_to is not None:
                self.truncate(truncate_to)
        except BaseException:
            self.h5.close()
            if fresh:  # nothing of it is of use
                self.path.unlink(missing_ok=True)
            raise

    def _create(self, static: dict) -> None:
        g = self.h5.create_group("static")
        for name, (value, units, description) in static.get("arrays", {}).items():
            ds = g.create_dataset(name, data=value)
            ds.attrs["units"], ds.attrs["description"] = units, description
        for name, value in static.get("attrs", {}).items():
            g.attrs[name] = value if not isinstance(value, dict) else json.dumps(value)
        w = self.h5.create_group("windows")
        for name, (shape, dtype, units, description) in _WINDOW_FIELDS.items():
            ds = _dataset(w, name, shape, dtype, units, description)
            if name in _WINDOW_COLUMNS:
                ds.attrs["columns"] = list(_WINDOW_COLUMNS[name])
        n_surface = int(static.get("n_surface", 0))
        n_particles = int(static.get("n_particles", 0))
        _dataset(self.h5, "surface_loads", (n_surface, 3), "f4", "N/m^3",
                 "loads b of the top-layer particles (static/surface)", chunk_rows=1)
        _dataset(self.h5, "surface_displacement", (n_surface, 3), "f8", "m",
                 "displacement of the top-layer particles (static/surface)", chunk_rows=1,
                 compress=False)
        _dataset(self.h5, "damage", (n_particles,), "f2", "", "damage phi (3.14) per particle",
                 chunk_rows=1)
        _exposed_datasets(self.h5, n_surface)
        bonds = _dataset(self.h5, "broken_bonds", (6,), "f8", "window, i, j, m, m, m",
                         "bonds broken in a window: window, particles i and j, deformed vector "
                         "x_j - x_i")
        bonds.attrs["columns"] = _column_names(BROKEN_BOND, {"vector": ("x", "y", "z")})
        detached = _dataset(self.h5, "detachments", (9,), "f8",
                            "window, s, particle, m, m, m, N/m^3 x3",
                            "particles that reached damage 1: window, time, particle, position, "
                            "load")
        detached.attrs["columns"] = _column_names(
            DETACHMENT, {"position": ("x", "y", "z"), "load": ("bx", "by", "bz")})
        self.h5.flush()

    def _ds(self, name: str) -> h5py.Dataset:
        """The dataset ``name``, its handle kept (a lookup in the file costs more than a small
        row's write)."""
        ds = self._datasets.get(name)
        if ds is None:
            ds = self._datasets[name] = self.h5[name]
        return ds

    @property
    def windows(self) -> int:
        """Windows recorded so far."""
        return int(self._ds("windows/index").shape[0])

    @property
    def whole_windows(self) -> int:
        """Windows every per-window dataset holds (``windows`` unless a write was cut short)."""
        lengths = [self.h5["windows"][name].shape[0] for name in _WINDOW_FIELDS]
        lengths += [self.h5[name].shape[0] for name in ("surface_loads", "surface_displacement",
                                                        "damage")]
        return int(min(lengths))

    def _window_bytes(self, broken_rows: int, detachment_rows: int) -> int:
        """A bound on what one window's rows add to the file: a chunk of every dataset (a
        compressed chunk is rewritten, and may move, as rows join it), the row tables' new
        rows, and HDF5's own records."""
        if self._fixed_window_bytes is None:  # the datasets' chunks do not change
            names = [f"windows/{name}" for name in _WINDOW_FIELDS]
            names += [name for name in _PER_WINDOW if name in self.h5]
            self._fixed_window_bytes = sum(_chunk_bytes(self.h5[name]) + _METADATA_BYTES
                                           for name in names)
        total = self._fixed_window_bytes
        for name, rows in (("broken_bonds", broken_rows), ("detachments", detachment_rows)):
            ds = self._ds(name)
            total += (rows + ds.chunks[0]) * ds.dtype.itemsize * ds.shape[1] + _METADATA_BYTES
        return 2 * total  # compressed data may exceed its raw size a little; a wide margin

    def append(self, window: dict, surface_loads: np.ndarray,
               surface_displacement: np.ndarray, damage: np.ndarray, broken: np.ndarray,
               detachments: np.ndarray, exposed: tuple[np.ndarray, np.ndarray] | None = None
               ) -> None:
        """Add one window and flush; ``exposed`` = (particle per column, their loads).

        Raises
        ------
        OSError
            When the disk cannot take the window (full, read-only): raised before anything of
            the window is written, the file keeping the windows before it.
        """
        reserve_space(self.path, self._window_bytes(len(broken), len(detachments)))
        if exposed is not None:
            if "exposed_particle" not in self.h5:  # a history begun before these existed
                _exposed_datasets(self.h5, len(exposed[0]), self.windows)
                self._fixed_window_bytes = None
            _append(self._ds("exposed_particle"), exposed[0][None].astype(np.int32))
            _append(self._ds("exposed_loads"), exposed[1][None].astype(np.float32))
        _append(self._ds("surface_loads"), surface_loads[None].astype(np.float32))
        _append(self._ds("surface_displacement"), surface_displacement[None])
        _append(self._ds("damage"), damage[None].astype(np.float16))
        if len(broken):
            _append(self._ds("broken_bonds"), broken)
        if len(detachments):
            _append(self._ds("detachments"), detachments)
        for name in (*[f for f in _WINDOW_FIELDS if f != "index"], "index"):  # index last
            _append(self._ds(f"windows/{name}"), np.asarray([window[name]]))
        self.h5.flush()

    def add_to_last_timing(self, part: int, seconds: float) -> None:
        """Add ``seconds`` to column ``part`` of the last window's ``timing`` (the time the
        coupler spent writing that row, known only once it is written; flushed with the next
        window, or at close)."""
        ds = self._ds("windows/timing")
        ds[ds.shape[0] - 1, part] += seconds

    def truncate(self, windows: int) -> None:
        """Drop everything after the first ``windows`` windows (a restart from a checkpoint)."""
        for name in _WINDOW_FIELDS:
            self.h5["windows"][name].resize(windows, axis=0)
        for name in _PER_WINDOW:
            if name in self.h5:
                self.h5[name].resize(min(windows, self.h5[name].shape[0]), axis=0)
        for name, window_column in (("broken_bonds", BROKEN_BOND.window),
                                    ("detachments", DETACHMENT.window)):
            ds = self.h5[name]
            keep = ds[:][:, window_column] < windows if ds.shape[0] else np.zeros(0, bool)
            rows = ds[:][keep]
            ds.resize(len(rows), axis=0)
            if len(rows):
                ds[:] = rows
        self.h5.flush()

    def close(self) -> None:
        self.h5.close()


def _static_bytes(static: dict) -> int:
    """A bound on what a new history's static part and empty datasets take."""
    arrays = sum(np.asarray(value).nbytes for value, _, _ in static.get("arrays", {}).values())
    attrs = sum(len(json.dumps(v)) if isinstance(v, dict) else 64
                for v in static.get("attrs", {}).values())
    return 2 * (arrays + attrs) + 24 * _METADATA_BYTES


def coupling_start_time(h5: h5py.File, windows: int | None = None,
                        scaling: Scaling | None = None) -> float:
    """Fluid time [s] at which the solid started: t = 0 of the thesis's time axis.

    The end of the last spin-up window, i.e. the start of the first window with ``coupled`` = 1
    (a run coupled from its first window: that window's start). While the solid has not started
    yet, the end of the last window (every window then lies at t <= 0).

    Parameters
    ----------
    h5 : h5py.File
        An open history.
    windows : int, optional
        Read only the first ``windows`` rows (a history still being written); default all.
    scaling : Scaling, optional
        The run's scales (default: the history's own, :meth:`Scaling.from_history_attrs`).
    """
    w = h5["windows"]
    n = w["time_s"].shape[0] if windows is None else int(windows)
    if n == 0:
        return float("nan")
    time_s = w["time_s"][:n]
    coupled = w["coupled"][:n].astype(bool)
    if not coupled.any():
        return float(time_s[-1])
    first = int(np.argmax(coupled))
    if first > 0:
        return float(time_s[first - 1])
    if scaling is None:
        scaling = Scaling.from_history_attrs(h5["static"].attrs)
    return float(time_s[0] - scaling.time_to_solid(w["duration"][0]))


def time_since_coupling(h5: h5py.File, windows: int | None = None,
                        scaling: Scaling | None = None) -> np.ndarray:
    """Per window the time [s] from the start of the solid to the window's end (negative
    during the spin-up); see :func:`coupling_start_time` for the parameters."""
    n = h5["windows/time_s"].shape[0] if windows is None else int(windows)
    return h5["windows/time_s"][:n] - coupling_start_time(h5, n, scaling)


def solid_lattice(attrs: Mapping[str, Any], scene: Mapping[str, Any]
                  ) -> tuple[float, tuple[int, ...] | None]:
    """(spacing in L0, shape or None) of the solid lattice a history's ``static`` attributes
    record; a history from before the non-matching plates: the fluid's cell and no shape."""
    d = scene["domain"]
    dx = float(attrs.get("dx", d["lx"] / d["nx"]))
    shape = attrs.get("solid_shape")
    return (float(attrs.get("solid_spacing", dx)),
            tuple(int(n) for n in shape) if shape is not None else None)
