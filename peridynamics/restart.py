"""The solid's HDF5 restart file: everything needed to continue a run bit-for-bit.

Layout: ``/body`` (lattice_index, anchored, volume; attrs spacing, shape, periodic, origin),
``/state`` (the arrays of ``RESTART_ARRAYS`` and ``bond_state``, the bonds' states as packed
bits), and attrs material (JSON), options (JSON, ``RESTART_OPTIONS``), the scalars of
``RESTART_SCALARS`` and a bond checksum (CRC32 of the bond list, checked on load). The bonds
themselves are rebuilt from the body on load; only their states are stored. ``Solid.save`` and
``Solid.load`` call ``write_state`` and ``read_state``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from .body import Body
from .material import PMBMaterial

__all__ = ["RESTART_ARRAYS", "RESTART_FORMAT", "RESTART_OPTIONS", "RESTART_SCALARS",
           "RESTART_VERSION", "read_state", "state_file_problem", "write_state"]

#: restart files: their format name and version
RESTART_FORMAT, RESTART_VERSION = "erosim-peridynamics-state", 1
#: the per-particle arrays a restart file holds
RESTART_ARRAYS = ("displacement", "velocity", "acceleration", "force", "damping_force", "load",
                  "prescribed_velocity", "intact_volume", "damage", "eroded", "free", "inertia")
#: the scalars it holds (clock, energy bookkeeping)
RESTART_SCALARS = ("step_count", "time", "time_step", "external_work", "damping_work",
                   "anchor_work", "initial_energy", "fracture_energy_released", "bonds_broken",
                   "strain_energy", "_energy_floor")
#: the constructor options it holds (a file without one of them gets the default)
RESTART_OPTIONS = ("integrator", "damping", "background_damping", "safety_factor",
                   "energy_growth_limit", "check_interval", "threads", "bond_kernel",
                   "damping_scheme", "dynamics", "quasi_static_iterations", "quasi_static_rounds")


def write_state(solid: Any, path: str | os.PathLike) -> None:
    """Write ``solid``'s full state to ``path`` (atomically, via a temporary file)."""
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")
    with h5py.File(tmp, "w") as f:
        f.attrs["format"] = RESTART_FORMAT
        f.attrs["format_version"] = RESTART_VERSION
        f.attrs["material"] = json.dumps(solid.material.to_dict())
        f.attrs["options"] = json.dumps({k: getattr(solid, k) for k in RESTART_OPTIONS})
        for k in RESTART_SCALARS:
            f.attrs[k] = getattr(solid, k)
        f.attrs["bond_checksum"] = solid.bond_checksum()
        b = f.create_group("body")
        b["lattice_index"] = solid.body.lattice_index
        b["anchored"] = solid.anchored
        b["volume"] = solid.volume
        b.attrs["spacing"] = solid.body.spacing
        b.attrs["shape"] = np.array(solid.body.shape)
        b.attrs["periodic"] = np.array(solid.body.periodic)
        b.attrs["origin"] = solid.body.origin
        s = f.create_group("state")
        for k in RESTART_ARRAYS:
            s.create_dataset(k, data=getattr(solid, k), compression="gzip", compression_opts=1)
        s.create_dataset("bond_state", data=np.packbits(solid.bonds.bond[:, 3] != 0),
                         compression="gzip", compression_opts=1)
        s["bond_state"].attrs["n_bonds"] = solid.bonds.n_bonds
    os.replace(tmp, path)


def read_state(cls: type, path: str | os.PathLike) -> Any:
    """Rebuild the solid (of class ``cls``) that ``write_state`` wrote to ``path``."""
    with h5py.File(path, "r") as f:
        if f.attrs.get("format") != RESTART_FORMAT:
            raise ValueError(f"{path}: not a peridynamics state file")
        if int(f.attrs["format_version"]) != RESTART_VERSION:
            raise ValueError(f"{path}: format_version {f.attrs['format_version']}, "
                             f"expected {RESTART_VERSION}")
        material = PMBMaterial(**json.loads(f.attrs["material"]))
        b = f["body"]
        body = Body(b["lattice_index"][...], float(b.attrs["spacing"]),
                    tuple(int(n) for n in b.attrs["shape"]),
                    tuple(bool(p) for p in b.attrs["periodic"]), b["anchored"][...],
                    b.attrs["origin"][...], b["volume"][...])
        solid = cls(body, material, time_step=float(f.attrs["time_step"]),
                    force_time_step=True, **json.loads(f.attrs["options"]))
        if solid.bond_checksum() != int(f.attrs["bond_checksum"]):
            raise ValueError(f"{path}: the rebuilt bond list differs from the saved one")
        s = f["state"]
        nb = int(s["bond_state"].attrs["n_bonds"])
        solid.set_bond_states(np.unpackbits(s["bond_state"][...], count=nb))
        for k in RESTART_ARRAYS:
            if k in s:  # files written before a field existed keep its default
                getattr(solid, k)[...] = s[k][...]
        for k in RESTART_SCALARS:
            v = f.attrs[k]
            setattr(solid, k, v.item() if hasattr(v, "item") else v)
        solid._new_breaks = 0
        solid._anchors_move = bool(np.any(solid.prescribed_velocity != 0.0))
    return solid


def state_file_problem(path: str | os.PathLike) -> str | None:
    """What keeps ``path`` from restarting a solid, in a few words, or None when it is whole.

    Reads the file through: its format, every attribute and dataset ``write_state`` writes,
    each dataset's length against the body's particle count (and the bond states' against
    their bond count). A file cut short or zeroed does not open or fails a read (HDF5's
    checks, the gzip filter's); a missing dataset is named.
    """
    try:
        with h5py.File(path, "r") as f:
            if f.attrs.get("format") != RESTART_FORMAT:
                return "not a peridynamics state file"
            missing = [k for k in ("format_version", "material", "options", "bond_checksum",
                                   *RESTART_SCALARS) if k not in f.attrs]
            if missing:
                return f"no attribute {missing[0]}"
            for name in ("body/lattice_index", "body/anchored", "body/volume",
                         *(f"state/{k}" for k in (*RESTART_ARRAYS, "bond_state"))):
                if name not in f:
                    return f"no dataset {name}"
            n = f["body/lattice_index"].shape[0]
            for name in ("body/anchored", "body/volume", *(f"state/{k}" for k in RESTART_ARRAYS)):
                data = f[name][...]
                if data.shape[:1] != (n,):
                    return f"dataset {name} holds {data.shape[:1]} rows for {n} particles"
            bonds = f["state/bond_state"]
            packed = (int(bonds.attrs["n_bonds"]) + 7) // 8
            if bonds[...].shape != (packed,):
                return f"dataset state/bond_state holds {bonds.shape} bytes, expected {packed}"
            json.loads(f.attrs["material"])
            json.loads(f.attrs["options"])
    except (OSError, KeyError, ValueError, TypeError, RuntimeError) as exc:
        return f"unreadable ({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})"
    return None

