"""The erodible plate of a scene: the peridynamic body, its material, and its markers.

The solid lattice has the fluid's spacing: the plate's particles sit at the centres of the cells
it fills (0 <= z <= h_p), and ``[solid] anchored_layers`` more layers lie below the fluid's
bottom wall (z < 0), fixed (4.17). The markers are the free particles. A 3D scene maps fluid and
solid axes one to one; a plane-strain scene (one cell in y) is the solid's x-y plane, so the
solid's y is the fluid's z.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coupler.exchange.protocol import Markers
from coupler.scaling import Scaling
from coupler.scene import Scene
from peridynamics.body import Body
from peridynamics.build import material_from
from peridynamics.material import PMBMaterial

__all__ = ["Plate", "plate_from_scene"]


@dataclass
class Plate:
    """A scene's plate: solid body and material (SI), and the fluid <-> solid mapping."""

    body: Body
    material: PMBMaterial
    scaling: Scaling
    plane_strain: bool
    fluid_y: float  # fluid y of the markers of a plane-strain plate (mid-cell)
    dx: float  # non-dimensional spacing

    @property
    def particle_volume(self) -> np.ndarray:
        """Volume of every particle [m^3] (plane strain: dx^2 times the thickness dx)."""
        return np.full(self.body.n_particles, self.material.particle_volume)

    @property
    def free(self) -> np.ndarray:
        """Indices of the free particles: the markers, in marker order."""
        return np.flatnonzero(~self.body.anchored)

    def to_fluid_axes(self, v: np.ndarray) -> np.ndarray:
        """Solid vectors (n, 3) in the fluid's axes."""
        if not self.plane_strain:
            return v
        out = np.zeros_like(v)
        out[:, 0], out[:, 1], out[:, 2] = v[:, 0], 0.0, v[:, 1]
        return out

    def to_solid_axes(self, v: np.ndarray) -> np.ndarray:
        """Fluid vectors (n, 3) in the solid's axes (plane strain: no out-of-plane part)."""
        if not self.plane_strain:
            return v
        out = np.zeros_like(v)
        out[:, 0], out[:, 1] = v[:, 0], v[:, 2]
        return out

    def exposed(self, eroded: np.ndarray, layers: int) -> np.ndarray:
        """Free particles within ``layers`` intact particles of the surface the fluid sees.

        The thesis forces the flow at the interface's Lagrangian points only (section 3.3 and
        5.2: "lagrangian points at the interface ... on the upper surface"): the particles whose
        column above them holds fewer than ``layers`` intact particles. As particles erode, the
        ones beneath become the surface.
        """
        shape = self.body.shape if not self.plane_strain else self.body.shape[:2]
        intact = (~eroded).reshape(shape)  # lattice order: the thickness axis varies fastest
        above = np.flip(np.cumsum(np.flip(intact, axis=-1), axis=-1), axis=-1) - intact
        return (intact & (above < layers)).ravel() & ~self.body.anchored

    def exposed_particles(self, eroded: np.ndarray) -> np.ndarray:
        """Per column (lattice order), the index of its topmost intact free particle (the one
        ``exposed`` with one layer marks); -1 where the column is eroded through."""
        thickness = (self.body.shape if not self.plane_strain else self.body.shape[:2])[-1]
        mask = self.exposed(eroded, 1).reshape(-1, thickness)
        index = np.arange(len(mask)) * thickness + np.argmax(mask, axis=1)
        return np.where(mask.any(axis=1), index, -1)

    def eroded_through(self, eroded: np.ndarray) -> np.ndarray:
        """Columns (lattice order) with no intact free particle left: the erosion depth has
        reached the plate's thickness there (the thesis stops its run there)."""
        return np.flatnonzero(self.exposed_particles(eroded) < 0)

    def markers(self, positions: np.ndarray, velocities: np.ndarray, eroded: np.ndarray,
                window_steps: int, time: float, layers: int | None = None) -> Markers:
        """Markers (fluid units) from the solid's particle state (SI).

        Every free particle is a marker; those not ``exposed`` (``layers``; None: all intact
        ones) are switched off.
        """
        free = self.free
        x = self.scaling.position_to_fluid(self.to_fluid_axes(positions[free]))
        if self.plane_strain:
            x[:, 1] = self.fluid_y
        v = self.scaling.velocity_to_fluid(self.to_fluid_axes(velocities[free]))
        volume = self.scaling.volume_to_fluid(self.material.particle_volume)
        if self.plane_strain:  # a particle of a plane-strain plate fills one cell in y
            volume = self.dx**3
        active = ~eroded if layers is None else self.exposed(eroded, layers)
        return Markers(x, v, volume, active[free].astype(np.int32),
                       window_steps=window_steps, time=time)

    def loads(self, marker_force: np.ndarray, markers: Markers,
              remove_mean_normal: bool = False) -> np.ndarray:
        """Loads b [N/m^3] on every particle (anchored: 0) from the fluid's marker forces.

        ``remove_mean_normal`` subtracts the mean wall-normal load of the active markers (the
        only particles the fluid loads): in a closed periodic
        channel of incompressible fluid the pressure level is undetermined, and the net normal
        force on the plate only measures how hard the fluid resists a change of its volume (an
        infinite added mass for the plate's mean normal motion, which explicit coupling cannot
        carry). The tangential loads and the normal load's variation are untouched.
        """
        f = self.scaling.load_to_solid(marker_force, markers.volumes)
        active = markers.active.astype(bool)
        if remove_mean_normal and active.any():
            f[active, 2] -= np.mean(f[active, 2])  # equal volumes: mean load = mean force
        b = np.zeros((self.body.n_particles, 3))
        b[self.free] = self.to_solid_axes(f)
        return b


def plate_from_scene(scene: Scene) -> Plate:
    """Build the plate of a coupled scene."""
    d, p, s = scene["domain"], scene["plate"], scene["solid"]
    scaling = Scaling.from_units(scene["units"])
    dx = scene.cell_size
    layers = round(p["height"] / dx)
    anchored = s["anchored_layers"]
    spacing = dx * scaling.length
    plane_strain = s["dimension"] == "plane_strain"
    material = material_from(s, spacing)  # a plane-strain plate one spacing thick
    origin_z = (0.5 - anchored) * spacing
    if plane_strain:
        body = Body.box((d["nx"], layers + anchored), spacing, periodic=(True, False, False),
                        anchored_layers=anchored, origin=(0.5 * spacing, origin_z, 0.0))
    else:
        body = Body.box((d["nx"], d["ny"], layers + anchored), spacing,
                        periodic=(True, True, False), anchored_layers=anchored,
                        origin=(0.5 * spacing, 0.5 * spacing, origin_z))
    return Plate(body, material, scaling, plane_strain, fluid_y=0.5 * d["ly"], dx=dx)
