"""State and output: HDF5 restart files (h5py) and particle time series for ParaView (meshio).

Restart file layout (``save_state``), everything needed to continue bit-for-bit:

``/body``      lattice_index, anchored, volume; attrs spacing, shape, periodic, origin
``/state``     displacement, velocity, acceleration, force, damping_force, load,
               prescribed_velocity, intact_volume, damage, eroded, free, inertia,
               bond_state (packed bits)
attrs          material (JSON), solver options, step, time, time_step, energy bookkeeping,
               bond checksum (CRC32 of the partner array, checked on load)

The bonds themselves are rebuilt deterministically from the body on load; only their states
are stored (one bit each).

Particle output (``ParticleWriter``): one VTU per frame (vertex cells at the current positions,
point data displacement, velocity, damage, load, eroded, anchored) and a ``.pvd`` collection
listing the frames with their times; open the ``.pvd`` in ParaView.
"""

from __future__ import annotations

import json
import os
import zlib
from pathlib import Path

import h5py
import numpy as np

from .body import Body
from .material import PMBMaterial
from .solid import Solid

__all__ = ["ParticleWriter", "load_state", "save_state"]

FORMAT_VERSION = 1
_ARRAYS = (
    "displacement",
    "velocity",
    "acceleration",
    "force",
    "damping_force",
    "load",
    "prescribed_velocity",
    "intact_volume",
    "damage",
    "eroded",
    "free",
    "inertia",
)
_SCALARS = (
    "step_count",
    "time",
    "time_step",
    "external_work",
    "damping_work",
    "anchor_work",
    "initial_energy",
    "fracture_energy_released",
    "bonds_broken",
    "strain_energy",
    "_energy_floor",
)
_OPTIONS = (
    "integrator",
    "damping",
    "background_damping",
    "safety_factor",
    "energy_growth_limit",
    "check_interval",
    "threads",
)


def _checksum(solid: Solid) -> int:
    return zlib.crc32(solid.bonds.partner.tobytes()) ^ zlib.crc32(solid.bonds.bond[:, :3].tobytes())


def save_state(solid: Solid, path: str | os.PathLike) -> None:
    """Write ``solid``'s full state to the HDF5 file ``path`` (atomically, via a temp file)."""
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")
    with h5py.File(tmp, "w") as f:
        f.attrs["format"] = "erosim-peridynamics-state"
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["material"] = json.dumps(solid.material.to_dict())
        f.attrs["options"] = json.dumps({k: getattr(solid, k) for k in _OPTIONS})
        for k in _SCALARS:
            f.attrs[k] = getattr(solid, k)
        f.attrs["bond_checksum"] = _checksum(solid)
        b = f.create_group("body")
        body = solid.body
        b["lattice_index"] = body.lattice_index
        b["anchored"] = solid.anchored
        b["volume"] = solid.volume
        b.attrs["spacing"] = body.spacing
        b.attrs["shape"] = np.array(body.shape)
        b.attrs["periodic"] = np.array(body.periodic)
        b.attrs["origin"] = body.origin
        s = f.create_group("state")
        for k in _ARRAYS:
            s.create_dataset(k, data=getattr(solid, k), compression="gzip", compression_opts=1)
        s.create_dataset(
            "bond_state",
            data=np.packbits(solid.bonds.bond[:, 3] != 0),
            compression="gzip",
            compression_opts=1,
        )
        s["bond_state"].attrs["n_bonds"] = solid.bonds.n_bonds
    os.replace(tmp, path)


def load_state(path: str | os.PathLike) -> Solid:
    """Rebuild the ``Solid`` saved by ``save_state``; continuing it reproduces the original run."""
    with h5py.File(path, "r") as f:
        if f.attrs.get("format") != "erosim-peridynamics-state":
            raise ValueError(f"{path}: not a peridynamics state file")
        if int(f.attrs["format_version"]) != FORMAT_VERSION:
            raise ValueError(
                f"{path}: format_version {f.attrs['format_version']}, expected {FORMAT_VERSION}"
            )
        material = PMBMaterial(**json.loads(f.attrs["material"]))
        options = json.loads(f.attrs["options"])
        b = f["body"]
        body = Body(
            b["lattice_index"][...],
            float(b.attrs["spacing"]),
            tuple(int(n) for n in b.attrs["shape"]),
            tuple(bool(p) for p in b.attrs["periodic"]),
            b["anchored"][...],
            b.attrs["origin"][...],
            b["volume"][...],
        )
        solid = Solid(
            body, material, time_step=float(f.attrs["time_step"]), force_time_step=True, **options
        )
        if _checksum(solid) != int(f.attrs["bond_checksum"]):
            raise ValueError(f"{path}: the rebuilt bond list differs from the saved one")
        s = f["state"]
        nb = int(s["bond_state"].attrs["n_bonds"])
        solid.bonds.bond[:, 3] = np.unpackbits(s["bond_state"][...], count=nb)
        for k in _ARRAYS:
            if k in s:  # files written before a field existed keep its default
                getattr(solid, k)[...] = s[k][...]
        for k in _SCALARS:
            v = f.attrs[k]
            setattr(solid, k, v.item() if hasattr(v, "item") else v)
        solid._new_breaks = 0
        solid._anchors_move = bool(np.any(solid.prescribed_velocity != 0.0))
    return solid


class ParticleWriter:
    """Particle time series for ParaView: ``<stem>_<frame>.vtu`` files and ``<stem>.pvd``.

    Parameters
    ----------
    directory : path
        Output folder (created).
    stem : str
        File name stem ('particles').
    """

    def __init__(self, directory: str | os.PathLike, stem: str = "particles") -> None:
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.stem = stem
        self.frames: list[tuple[float, str]] = []

    def write(self, solid: Solid) -> Path:
        """Write one frame of ``solid`` at its current time; returns the VTU path."""
        import meshio

        n = solid.n_particles
        name = f"{self.stem}_{len(self.frames):05d}.vtu"
        mesh = meshio.Mesh(
            solid.positions,
            [("vertex", np.arange(n, dtype=np.int64).reshape(-1, 1))],
            point_data={
                "displacement": solid.displacement,
                "velocity": solid.velocity,
                "damage": solid.damage,
                "load": solid.load,
                "eroded": solid.eroded.astype(np.int8),
                "anchored": solid.anchored.astype(np.int8),
            },
        )
        mesh.write(self.directory / name, binary=True)
        self.frames.append((float(solid.time), name))
        self._write_collection()
        return self.directory / name

    def _write_collection(self) -> None:
        rows = "\n".join(
            f'    <DataSet timestep="{t:.9g}" part="0" file="{name}"/>' for t, name in self.frames
        )
        text = (
            '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n'
            f"  <Collection>\n{rows}\n  </Collection>\n</VTKFile>\n"
        )
        (self.directory / f"{self.stem}.pvd").write_text(text)
