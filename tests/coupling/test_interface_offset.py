"""``[plate] interface_offset``: the surface markers moved into the plate by that many fluid
cells, the same for the rigid plate written with the case and the coupled plate's markers
(also on a finer solid lattice, and after erosion); and the
rigid plate's markers forcing only its top layers as a coupled plate at rest does."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SCENES, in_3d, shipped_raw

from coupler.coupling.plate import plate_from_scene
from coupler.foam.rigid_plate import plate_markers
from coupler.scene import scene_from_dict

SCENE = SCENES / "coupled_laminar_shear.toml"


def coupled_raw(offset: float | None = None, dimension: str = "plane_strain") -> dict:
    raw = shipped_raw(SCENE.name)
    if offset is not None:
        raw["plate"]["interface_offset"] = offset
    return in_3d(raw, 0.125, 4) if dimension == "3d" else raw


def rigid_of(raw: dict) -> dict:
    rigid = {k: dict(v) for k, v in raw.items() if k not in ("coupling", "solid", "units")}
    rigid["plate"]["markers"] = "file"
    return rigid


@pytest.mark.parametrize("dimension", ["plane_strain", "3d"])
@pytest.mark.parametrize("offset", [1 / 3, -0.5])
def test_rigid_and_coupled_markers_move_into_the_plate_by_the_offset(offset, dimension):
    raw = coupled_raw(offset, dimension)
    scene = scene_from_dict(raw)
    dx = scene.cell_size
    plate = plate_from_scene(scene)
    ref = plate.body.reference_positions
    eroded = np.zeros(plate.body.n_particles, bool)
    moved = plate.markers(ref, np.zeros_like(ref), eroded, 1, 0.0).positions
    at_rest = plate_from_scene(scene_from_dict(coupled_raw(None, dimension)))
    still = at_rest.markers(ref, np.zeros_like(ref), eroded, 1, 0.0).positions
    # only the surface's z moves, by -offset dx (round-off of the SI <-> fluid conversions)
    surface = plate.active_markers(eroded, 1)
    np.testing.assert_allclose(moved[:, :2], still[:, :2], rtol=0, atol=1e-12)
    np.testing.assert_allclose(moved[surface, 2] - still[surface, 2], -offset * dx, rtol=0,
                               atol=1e-12)
    np.testing.assert_allclose(moved[~surface, 2], still[~surface, 2], rtol=0, atol=1e-12)
    assert surface.sum() == len(surface) // round(scene["plate"]["height"] / dx)
    # the rigid plate of the same scene has its markers at the same places
    rigid = plate_markers(scene_from_dict(rigid_of(raw))).positions
    if plate.plane_strain:
        rigid = rigid[np.isclose(rigid[:, 1], 0.5 * scene["domain"]["ly"])]
    key = lambda x: np.lexsort(np.round(x / dx, 6).T)
    np.testing.assert_allclose(rigid[key(rigid)], moved[key(moved)], rtol=0, atol=1e-12)


def test_default_offset_keeps_the_markers_at_the_cell_centres():
    scene = scene_from_dict(rigid_of(coupled_raw()))
    z = plate_markers(scene).positions[:, 2] / scene.cell_size
    np.testing.assert_allclose(z - np.floor(z), 0.5, rtol=0, atol=1e-12)


@pytest.mark.parametrize("layers", [1, 2, 3])
def test_rigid_plate_forcing_its_top_layers_is_the_coupled_plate_at_rest(layers):
    raw = coupled_raw(dimension="3d")
    scene = scene_from_dict(raw)
    plate = plate_from_scene(scene)
    ref = plate.body.reference_positions
    coupled = plate.markers(ref, np.zeros_like(ref), np.zeros(plate.body.n_particles, bool),
                            1, 0.0, layers)
    rigid = plate_markers(scene_from_dict(rigid_of(raw)), layers)
    dx = scene.cell_size
    key = lambda m: np.lexsort(np.round(m.positions / dx, 6).T)
    np.testing.assert_array_equal(rigid.active[key(rigid)], coupled.active[key(coupled)])
    top = round(scene["plate"]["height"] / dx)
    assert rigid.active.sum() == layers * len(rigid.active) // top


@pytest.mark.parametrize("solid_layers", [None, 12])
def test_the_offset_follows_the_surface_down_as_the_plate_erodes(solid_layers):
    def plate_with(offset):
        raw = coupled_raw(offset)
        if solid_layers:
            raw["plate"]["solid_layers"] = solid_layers  # 1.5 particles per fluid cell
        return plate_from_scene(scene_from_dict(raw))

    plate, at_rest = plate_with(0.25), plate_with(None)
    ref = plate.body.reference_positions
    eroded = np.zeros(plate.body.n_particles, bool)
    thickness = plate.body.shape[1]  # plane strain: (x, thickness), thickness fastest
    column = np.arange(len(ref)) // thickness
    eroded[(ref[:, 1] > ref[:, 1].max() - 1e-12) & (column == 0)] = True  # column 0's top
    moved = plate.markers(ref, np.zeros_like(ref), eroded, 1, 0.0, 1)
    still = at_rest.markers(ref, np.zeros_like(ref), eroded, 1, 0.0, 1)
    surface = moved.active.astype(bool)
    assert surface.sum() == plate.lattice.fluid_columns[0]  # one per fluid column
    np.testing.assert_allclose(moved.positions[surface, 2] - still.positions[surface, 2],
                               -0.25 * plate.dx, rtol=0, atol=1e-12)
    np.testing.assert_allclose(moved.positions[~surface, 2], still.positions[~surface, 2],
                               rtol=0, atol=1e-12)
