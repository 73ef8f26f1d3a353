"""The HDF5 history of a coupled run: one row per coupling window, appended as the run goes.

Layout of ``history.h5`` (every dataset has ``units`` and ``description`` attributes):

- ``/static``: particle reference positions [m], anchored flags, the surface particles (the top
  layer, whose loads are kept every window), the scene (JSON attribute), the scales.
- ``/windows``: ``index``, ``time`` (fluid, T0), ``time_s`` [s], ``duration`` (T0), ``steps``,
  ``force`` (total force of the fluid on the plate, non-dimensional and [N]), ``eroded``,
  ``bonds_broken``, ``residual``, ``timing`` (fluid, solid, exchange, coupler) [s].
- ``/surface_loads``: (window, surface particle, 3) loads b [N/m^3] of the top layer.
- ``/surface_displacement``: (window, surface particle, 3) displacement [m] of the top layer.
- ``/exposed_particle``: (window, column) the particle the fluid sees in each column of the
  plate (its topmost intact particle; -1 where eroded through), columns in the order of
  ``static/surface``; ``/exposed_loads``: (window, column, 3) the loads b [N/m^3] on it. As the
  plate erodes these follow the surface down, where ``surface_loads`` keeps the original layer.
- ``/damage``: (window, particle) damage phi (float16).
- ``/broken_bonds``: rows (window, i, j, x, y, z): bonds that broke and their deformed bond
  vector [m].
- ``/detachments``: rows (window, time_s, particle, x, y, z, bx, by, bz): particles that reached
  damage 1, where, and the load on them in the window before.

The file is flushed after each window, so a run that dies keeps every finished window. A restart
truncates the history to its checkpoint's window.
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

__all__ = ["History"]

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


def _dataset(group: h5py.Group, name: str, shape: tuple, dtype: str, units: str,
             description: str, chunk_rows: int = 64) -> h5py.Dataset:
    ds = group.create_dataset(name, shape=(0, *shape), maxshape=(None, *shape), dtype=dtype,
                              chunks=(chunk_rows, *shape) if shape else (chunk_rows,),
                              compression="gzip" if np.prod(shape or (1,)) > 16 else None)
    ds.attrs["units"] = units
    ds.attrs["description"] = description
    return ds


def _append(ds: h5py.Dataset, rows: np.ndarray) -> None:
    rows = np.asarray(rows)
    n = ds.shape[0]
    ds.resize(n + len(rows), axis=0)
    ds[n:] = rows


def _exposed_datasets(h5: h5py.File, n_columns: int, missing_rows: int = 0) -> None:
    part = _dataset(h5, "exposed_particle", (n_columns,), "i4", "",
                    "per column the particle the fluid sees (topmost intact; -1: eroded "
                    "through), columns ordered as static/surface", chunk_rows=4)
    loads = _dataset(h5, "exposed_loads", (n_columns, 3), "f4", "N/m^3",
                     "loads b on the exposed particle of each column", chunk_rows=4)
    if missing_rows:  # windows recorded before: unknown
        _append(part, np.full((missing_rows, n_columns), -2, np.int32))
        _append(loads, np.full((missing_rows, n_columns, 3), np.nan, np.float32))


class History:
    """Open (create or continue) ``history.h5``."""

    def __init__(self, path: str | Path, static: dict | None = None,
                 truncate_to: int | None = None) -> None:
        self.path = Path(path)
        fresh = not self.path.exists()
        self.h5 = h5py.File(self.path, "a")
        if fresh:
            self._create(static or {})
        if truncate_to is not None:
            self.truncate(truncate_to)

    def _create(self, static: dict) -> None:
        g = self.h5.create_group("static")
        for name, (value, units, description) in static.get("arrays", {}).items():
            ds = g.create_dataset(name, data=value)
            ds.attrs["units"], ds.attrs["description"] = units, description
        for name, value in static.get("attrs", {}).items():
            g.attrs[name] = value if not isinstance(value, dict) else json.dumps(value)
        w = self.h5.create_group("windows")
        for name, (shape, dtype, units, description) in _WINDOW_FIELDS.items():
            _dataset(w, name, shape, dtype, units, description)
        n_surface = int(static.get("n_surface", 0))
        n_particles = int(static.get("n_particles", 0))
        _dataset(self.h5, "surface_loads", (n_surface, 3), "f4", "N/m^3",
                 "loads b of the top-layer particles (static/surface)", chunk_rows=4)
        _dataset(self.h5, "surface_displacement", (n_surface, 3), "f8", "m",
                 "displacement of the top-layer particles (static/surface)", chunk_rows=4)
        _dataset(self.h5, "damage", (n_particles,), "f2", "", "damage phi (3.14) per particle",
                 chunk_rows=4)
        _exposed_datasets(self.h5, n_surface)
        _dataset(self.h5, "broken_bonds", (6,), "f8", "window, i, j, m, m, m",
                 "bonds broken in a window: window, particles i and j, deformed vector x_j - x_i")
        _dataset(self.h5, "detachments", (9,), "f8", "window, s, particle, m, m, m, N/m^3 x3",
                 "particles that reached damage 1: window, time, particle, position, load")
        self.h5.flush()

    @property
    def windows(self) -> int:
        return int(self.h5["windows/index"].shape[0])

    def append(self, window: dict, surface_loads: np.ndarray,
               surface_displacement: np.ndarray, damage: np.ndarray, broken: np.ndarray,
               detachments: np.ndarray, exposed: tuple[np.ndarray, np.ndarray] | None = None
               ) -> None:
        """Add one window and flush; ``exposed`` = (particle per column, their loads)."""
        w = self.h5["windows"]
        if exposed is not None:
            if "exposed_particle" not in self.h5:  # a history begun before these existed
                _exposed_datasets(self.h5, len(exposed[0]), self.windows)
            _append(self.h5["exposed_particle"], exposed[0][None].astype(np.int32))
            _append(self.h5["exposed_loads"], exposed[1][None].astype(np.float32))
        for name in _WINDOW_FIELDS:
            _append(w[name], np.asarray([window[name]]))
        _append(self.h5["surface_loads"], surface_loads[None].astype(np.float32))
        _append(self.h5["surface_displacement"], surface_displacement[None])
        _append(self.h5["damage"], damage[None].astype(np.float16))
        if len(broken):
            _append(self.h5["broken_bonds"], broken)
        if len(detachments):
            _append(self.h5["detachments"], detachments)
        self.h5.flush()

    def truncate(self, windows: int) -> None:
        """Drop everything after the first ``windows`` windows (a restart from a checkpoint)."""
        for name in _WINDOW_FIELDS:
            self.h5["windows"][name].resize(windows, axis=0)
        for name in ("surface_loads", "surface_displacement", "damage", "exposed_particle",
                     "exposed_loads"):
            if name in self.h5:
                self.h5[name].resize(min(windows, self.h5[name].shape[0]), axis=0)
        for name in ("broken_bonds", "detachments"):
            ds = self.h5[name]
            keep = ds[:][:, 0] < windows if ds.shape[0] else np.zeros(0, bool)
            rows = ds[:][keep]
            ds.resize(len(rows), axis=0)
            if len(rows):
                ds[:] = rows
        self.h5.flush()

    def close(self) -> None:
        self.h5.close()
