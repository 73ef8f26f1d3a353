"""Output of a solid: restart files as functions, and particle time series for ParaView (meshio).

``save_state(solid, path)`` and ``load_state(path)`` are ``Solid.save`` and ``Solid.load`` (the
HDF5 restart file, its layout in ``Solid.save``): everything needed to continue bit-for-bit.

Particle output (``ParticleWriter``): one VTU per frame (vertex cells at the current positions,
point data displacement, velocity, damage, load, eroded, anchored) and a ``.pvd`` collection
listing the frames with their times; open the ``.pvd`` in ParaView.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .solid import Solid

__all__ = ["ParticleWriter", "load_state", "save_state"]


def save_state(solid: Solid, path: str | os.PathLike) -> None:
    """Write ``solid``'s full state to the HDF5 file ``path`` (``Solid.save``)."""
    solid.save(path)


def load_state(path: str | os.PathLike) -> Solid:
    """Rebuild the ``Solid`` saved by ``save_state``; continuing it reproduces the original run
    (``Solid.load``)."""
    return Solid.load(path)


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
