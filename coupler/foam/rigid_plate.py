"""The rigid plate of a scene: where it lies and its markers.

A plate of ``[plate] height`` on the bottom wall (``[plate] walls = 'bottom'``), or one on each
wall (``'both'``: the top one the bottom's mirror), filled with one marker per fluid cell at the
cells' centres. A coupled plate's markers come from the coupler each window
(:mod:`coupler.coupling.plate`); these are the rigid plate's, written with the case.
"""

from __future__ import annotations

import numpy as np

from coupler.exchange.protocol import HOLDS_TANGENTIAL, Markers
from coupler.scene import Scene

__all__ = ["fluid_top", "plate_markers", "plate_top", "scene_markers"]


def plate_top(scene: Scene) -> float:
    """Height of the plate's top (its outermost particle layer's upper cell face), 0 if none."""
    p = scene["plate"]
    return p["height"] if p["enabled"] else 0.0


def fluid_top(scene: Scene) -> float:
    """Height of the fluid's top wall: the top plate's lower face with ``[plate] walls =
    'both'``, else the box's top."""
    p, lz = scene["plate"], scene["domain"]["lz"]
    return lz - p["height"] if p["enabled"] and p["walls"] == "both" else lz


def plate_markers(scene: Scene, layers: int | None = None, interior_from: int = 0,
                  interior_holds: str = "all") -> Markers:
    """Markers of a rigid plate: one per particle of the solid lattice in 0 <= z <= h_p (and
    their mirror images in lz - h_p <= z <= lz with ``[plate] walls = 'both'``).

    The particles sit at the centres of the cells that the plate fills (as in the thesis: the
    solid lattice has the fluid's spacing), each with the volume dx^3; the top layer's (the
    surface the fluid sees) moved down by ``[plate] interface_offset`` cell widths, as a
    coupled plate's surface markers. ``layers``: only the top ``layers`` marker layers
    force the flow (the others are written inactive), as a coupled plate at rest forces its
    ``[coupling] marker_layers``; None (the rigid plate of a scene): every layer.
    ``interior_from`` > 0: the layers that many or more below the top one force too (a coupled
    plate's ``[coupling] held_interior_from``), holding the tangential velocity only with
    ``interior_holds = "tangential"`` (``held_interior_components``).
    """
    d, p = scene["domain"], scene["plate"]
    dx = scene.cell_size
    n_layers = round(p["height"] / dx)
    k, j, i = np.meshgrid(np.arange(n_layers), np.arange(d["ny"]), np.arange(d["nx"]),
                          indexing="ij")
    surface = k.ravel() == n_layers - 1
    positions = np.column_stack([(i.ravel() + 0.5) * dx, (j.ravel() + 0.5) * dx,
                                 (k.ravel() + 0.5 - p["interface_offset"] * surface) * dx])
    depth = n_layers - 1 - k.ravel()  # layers above each marker
    interior = (depth >= interior_from) if layers and interior_from > 0 else np.zeros(k.size, bool)
    active = np.ones(k.size, np.int32) if not layers else \
        ((depth < layers) | interior).astype(np.int32)
    if interior_holds == "tangential":
        active[interior] = HOLDS_TANGENTIAL
    if p["walls"] == "both":  # the top plate: the bottom one mirrored in the channel's middle
        top = positions.copy()
        top[:, 2] = d["lz"] - top[:, 2]
        positions, active = np.vstack([positions, top]), np.concatenate([active, active])
    return Markers(positions, np.asarray(p["velocity"], dtype=float), dx**3, active)


def scene_markers(scene: Scene) -> Markers:
    """The markers a rigid plate's case is written with: every layer forcing, or with
    ``[plate] forcing = 'as_coupled'`` the layers a coupled plate at rest forces (``[coupling]
    marker_layers``, ``held_interior_from``, ``held_interior_components``)."""
    if scene["plate"]["forcing"] != "as_coupled":
        return plate_markers(scene)
    c = scene["coupling"]
    return plate_markers(scene, c["marker_layers"] or None, c["held_interior_from"],
                         c["held_interior_components"])
