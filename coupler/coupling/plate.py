"""The erodible plate of a scene: the peridynamic body, its material, and its markers.

The plate fills 0 <= z <= h_p on the fluid's bottom wall. Its particles lie on the solid's own
lattice (:mod:`coupler.coupling.lattice`: ``[plate] solid_layers`` through the thickness,
spacing ds = h_p / solid_layers; unset, the fluid's cells, one particle at each cell's centre),
and ``[solid] anchored_layers`` more layers of that lattice lie below the fluid's bottom wall
(z < 0), fixed (4.17). The markers are the fluid cells of the plate; the weights between them
and the particles are :class:`~coupler.coupling.mapping.MarkerMapping`'s (on the matching
lattice the markers are the free particles themselves). A 3D scene maps fluid and solid axes
one to one; a plane-strain scene (one cell in y) is the solid's x-y plane, so the solid's y is
the fluid's z, and its particles are one fluid cell thick out of plane.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from coupler.coupling.lattice import PlateLattice, plate_lattice
from coupler.coupling.mapping import MarkerMapping
from coupler.exchange.protocol import HOLDS_TANGENTIAL, Markers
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
    dx: float  # the fluid's cell size, non-dimensional
    lattice: PlateLattice | None = None
    interface_offset: float = 0.0  # surface markers moved down (into the plate), in dx
    mapping: MarkerMapping | None = field(default=None, repr=False)

    @property
    def spacing(self) -> float:
        """The solid lattice's spacing, non-dimensional (the fluid's dx when matching)."""
        return self.lattice.spacing if self.lattice is not None else self.dx

    @property
    def matching(self) -> bool:
        """One particle per fluid cell: the markers are the free particles."""
        return self.lattice is None or self.lattice.matching

    @property
    def particle_volume(self) -> np.ndarray:
        """Volume of every particle [m^3] (plane strain: ds^2 times the thickness dx)."""
        return np.full(self.body.n_particles, self.material.particle_volume)

    @property
    def free(self) -> np.ndarray:
        """Indices of the free particles (on the matching lattice: the markers, in marker
        order)."""
        return np.flatnonzero(~self.body.anchored)

    @property
    def n_markers(self) -> int:
        """Markers: one per fluid cell of the plate."""
        return self.mapping.n_markers if self.mapping is not None else len(self.free)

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

    def exposed(self, eroded: np.ndarray, layers: int, interior_from: int = 0) -> np.ndarray:
        """Free particles within ``layers`` intact particles of the surface the fluid sees.

        The thesis forces the flow at the interface's Lagrangian points only (section 3.3 and
        5.2: "lagrangian points at the interface ... on the upper surface"): the particles whose
        column above them holds fewer than ``layers`` intact particles. As particles erode, the
        ones beneath become the surface. (Counted on the solid lattice; the markers of a
        non-matching plate count fluid cells, :meth:`MarkerMapping.active`.) With
        ``interior_from`` > 0, the particles with at least that many intact ones above them
        too: the held interior (``[coupling] held_interior_from``).
        """
        shape = self.body.shape if not self.plane_strain else self.body.shape[:2]
        intact = (~eroded).reshape(shape)  # lattice order: the thickness axis varies fastest
        above = np.flip(np.cumsum(np.flip(intact, axis=-1), axis=-1), axis=-1) - intact
        chosen = above < layers
        if interior_from > 0:
            chosen |= above >= interior_from
        return (intact & chosen).ravel() & ~self.body.anchored

    def exposed_particles(self, eroded: np.ndarray) -> np.ndarray:
        """Per column of the solid lattice, the index of its topmost intact free particle (the
        one ``exposed`` with one layer marks); -1 where the column is eroded through."""
        thickness = (self.body.shape if not self.plane_strain else self.body.shape[:2])[-1]
        mask = self.exposed(eroded, 1).reshape(-1, thickness)
        index = np.arange(len(mask)) * thickness + np.argmax(mask, axis=1)
        return np.where(mask.any(axis=1), index, -1)

    def eroded_through(self, eroded: np.ndarray) -> np.ndarray:
        """Columns of the solid lattice (lattice order) with no intact free particle left: the
        erosion depth has reached the plate's thickness there (the thesis stops its run there)."""
        return np.flatnonzero(self.exposed_particles(eroded) < 0)

    def active_markers(self, eroded: np.ndarray, layers: int | None,
                       interior_from: int = 0) -> np.ndarray:
        """The markers that force the flow (``layers``: within that many of the surface the
        fluid sees; None: all those at intact particles; ``interior_from`` > 0: and those with
        at least that many intact layers above them, the held interior)."""
        if self.mapping is None:
            active = ~eroded if layers is None else self.exposed(eroded, layers, interior_from)
            return active[self.free]
        return self.mapping.active(eroded, layers, interior_from)

    def markers(self, positions: np.ndarray, velocities: np.ndarray, eroded: np.ndarray,
                window_steps: int, time: float, layers: int | None = None,
                interior_from: int = 0, interior_holds: str = "all") -> Markers:
        """Markers (fluid units) from the solid's particle state (SI).

        One marker per fluid cell of the plate, at the weighted mean of the intact particles
        around it (those of the surface the fluid sees moved down by ``[plate]
        interface_offset`` fluid cells, as the rigid plate's top layer) and moving with their
        weighted mean velocity (matching lattice: every free particle is a marker, a detached
        one at rest at its reference position); those not at the surface (``layers``; None: all
        at intact particles) nor in the held interior (``interior_from``) are switched off;
        ``interior_holds = "tangential"``: the held interior's markers hold the tangential
        velocity only (their active flag ``HOLDS_TANGENTIAL``). The same ``eroded`` flags
        carry the loads back (:meth:`loads`).
        """
        if self.mapping is None:
            free = self.free
            positions, velocities = positions[free], velocities[free]  # copies
            gone = np.asarray(eroded, bool)[free]
            # a detached particle forces nothing, and the solid lets it fly on: its switched-off
            # marker waits at the particle's rest place, inside the fluid's box
            positions[gone] = self.body.reference_positions[free[gone]]
            velocities[gone] = 0.0
        else:
            positions = self.mapping.to_markers(positions, eroded)
            velocities = self.mapping.to_markers(velocities, eroded)
        x = self.scaling.position_to_fluid(self.to_fluid_axes(positions))
        if self.plane_strain:
            x[:, 1] = self.fluid_y
        if self.interface_offset:  # [plate] interface_offset: the surface's markers, down
            x[self.active_markers(eroded, 1), 2] -= self.interface_offset * self.dx
        v = self.scaling.velocity_to_fluid(self.to_fluid_axes(velocities))
        volume = self.scaling.volume_to_fluid(self.material.particle_volume)
        if self.plane_strain or not self.matching:  # a marker fills its fluid cell
            volume = self.dx**3
        active = self.active_markers(eroded, layers, interior_from).astype(np.int32)
        if interior_from and interior_holds == "tangential":
            interior = active.astype(bool) & ~self.active_markers(eroded, layers)
            active[interior] = HOLDS_TANGENTIAL
        return Markers(x, v, volume, active, window_steps=window_steps, time=time)

    def loads(self, marker_force: np.ndarray, markers: Markers, eroded: np.ndarray,
              remove_mean_normal: bool = False) -> np.ndarray:
        """Loads b [N/m^3] on every particle (anchored: 0) from the fluid's marker forces.

        ``markers`` and ``eroded``: the markers the fluid had and the eroded flags they were
        made from (:meth:`markers`). Each active marker's load f* F / dV goes to the particles
        by the mapping's weights,
        b_p = (V_m / V_p) sum_m W_mp b_m, so that sum_p b_p V_p = sum_m b_m V_m (matching
        lattice: each marker's load is its particle's).

        ``remove_mean_normal`` subtracts the mean wall-normal load of the active markers (the
        only ones the fluid loads): in a closed periodic
        channel of incompressible fluid the pressure level is undetermined, and the net normal
        force on the plate only measures how hard the fluid resists a change of its volume (an
        infinite added mass for the plate's mean normal motion, which explicit coupling cannot
        carry). The tangential loads and the normal load's variation are untouched.
        """
        f = self.scaling.load_to_solid(marker_force, markers.volumes)
        active = markers.active.astype(bool)
        if remove_mean_normal and active.any():
            f[active, 2] -= np.mean(f[active, 2])  # equal volumes: mean load = mean force
        if self.mapping is None:
            b = np.zeros((self.body.n_particles, 3))
            b[self.free] = self.to_solid_axes(f)
            return b
        return self.mapping.volume_ratio * self.mapping.to_particles(
            self.to_solid_axes(f), eroded, active)

    def seen_velocities(self, velocities: np.ndarray, markers: Markers,
                        eroded: np.ndarray) -> np.ndarray:
        """Per particle [m/s], the velocity of the markers that load it, as the fluid saw it.

        ``velocities``: the particles' (SI), from which ``markers`` (made by :meth:`markers`
        with the flags ``eroded``) took theirs. The fluid reacts to the markers' motion, and a marker moves with the
        weighted mean of its particles, so a motion within a fluid cell (a mode of the finer
        lattice) is not seen at all. The reaction reaches the particles through the loads'
        weights, so the particle's seen velocity is the same share of the active markers'
        velocities, ``(V_m / V_p) sum_m W_mp V_m``: the added-mass correction built on it
        cancels the reaction of the fluid the markers drag, and adds nothing to a motion the
        fluid cannot see. On the matching lattice these are the particles' own velocities.
        """
        if self.mapping is None:
            return velocities
        seen = self.to_solid_axes(self.scaling.velocity_to_solid(markers.velocities))
        return self.mapping.volume_ratio * self.mapping.to_particles(
            seen, eroded, markers.active.astype(bool))

    def loaded_particles(self, active: np.ndarray, eroded: np.ndarray) -> np.ndarray:
        """Indices of the particles that the ``active`` markers (made with the flags
        ``eroded``) load: the added-mass correction's particles."""
        if self.mapping is None:
            return np.asarray(self.free)[np.asarray(active, bool)]
        return self.mapping.loaded(active, eroded)


def plate_from_scene(scene: Scene) -> Plate:
    """Build the plate of a coupled scene."""
    d, s = scene["domain"], scene["solid"]
    scaling = Scaling.from_units(scene["units"])
    dx = scene.cell_size
    lattice = plate_lattice(d, scene["plate"], s)
    anchored = lattice.anchored
    spacing = lattice.spacing * scaling.length
    plane_strain = lattice.plane_strain
    if lattice.matching:
        material = material_from(s, spacing)  # a plane-strain plate one spacing thick
    else:  # a plane-strain plate is one fluid cell thick, as its markers
        material = material_from(s, spacing, dx * scaling.length if plane_strain else None)
    origin_z = (0.5 - anchored) * spacing
    if plane_strain:
        body = Body.box(lattice.shape, spacing, periodic=(True, False, False),
                        anchored_layers=anchored, origin=(0.5 * spacing, origin_z, 0.0))
    else:
        body = Body.box(lattice.shape, spacing, periodic=(True, True, False),
                        anchored_layers=anchored,
                        origin=(0.5 * spacing, 0.5 * spacing, origin_z))
    mapping = None if lattice.matching else MarkerMapping(lattice)
    return Plate(body, material, scaling, plane_strain, fluid_y=0.5 * d["ly"], dx=dx,
                 lattice=lattice, mapping=mapping,
                 interface_offset=float(scene["plate"]["interface_offset"]))
