"""The exchange between the fluid's markers and a plate's particles on non-matching lattices
(coupler.coupling.mapping): consistent, conservative, erosion-aware; and the lattice's key."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
from conftest import SCENES, in_3d, shipped_raw

from coupler.coupling.loads import with_base_drag
from coupler.coupling.plate import plate_from_scene
from coupler.exchange.protocol import HOLDS_ALL, HOLDS_TANGENTIAL, Markers
from coupler.foam.rigid_plate import plate_markers
from coupler.scene import SceneError, scene_from_dict

SCENE = SCENES / "coupled_laminar_shear.toml"
# 10 cells along x, a plate 5 cells thick: 5, 10 and 12 layers are ratios 1, 2 and 2.4
RATIOS = {1: 5, 2: 10, 2.4: 12}
# round-off of sums over ~1e3 terms of O(1) values, with a margin
ROUND_OFF = 1e-12


def raw_scene(layers: int | None, dimension: str = "plane_strain") -> dict:
    raw = shipped_raw(SCENE.name)
    raw["domain"].update(lx=0.3125, nx=10, nz=40)
    raw["plate"]["height"] = 0.15625
    if layers is not None:
        raw["plate"]["solid_layers"] = layers
    return in_3d(raw, 0.3125, 10) if dimension == "3d" else raw


def plate_of(layers: int | None, dimension: str = "plane_strain"):
    return plate_from_scene(scene_from_dict(raw_scene(layers, dimension)))


def all_active(markers: Markers) -> Markers:
    return Markers(markers.positions, markers.velocities, markers.volumes,
                   np.ones(len(markers.positions)))


CASES = [(r, d) for d in ("plane_strain", "3d") for r in RATIOS]


@pytest.mark.parametrize(("ratio", "dimension"), CASES)
def test_marker_forces_reach_the_particles_with_their_total_force_and_torque(ratio, dimension):
    plate = plate_of(RATIOS[ratio], dimension)
    ref = plate.body.reference_positions
    rng = np.random.default_rng(7)
    eroded = np.zeros(plate.body.n_particles, bool)
    # the particles displaced at random: the markers' positions are where the torque is taken
    positions = ref + 0.1 * plate.material.spacing * rng.normal(size=ref.shape)
    if plate.plane_strain:
        positions[:, 2] = 0.0
    markers = all_active(plate.markers(positions, np.zeros_like(ref), eroded, 1, 0.0))
    force = rng.normal(size=(plate.n_markers, 3))
    if plate.plane_strain:
        force[:, 1] = 0.0  # a plane-strain plate takes no spanwise force
    loads = plate.loads(force, markers, eroded)
    scaling = plate.scaling
    marker_force = scaling.load_to_solid(force, markers.volumes) * \
        (markers.volumes * scaling.length**3)[:, None]  # [N], fluid axes
    particle_force = plate.to_fluid_axes(loads * plate.particle_volume[:, None])
    total = marker_force.sum(axis=0)
    np.testing.assert_allclose(particle_force.sum(axis=0), total, rtol=0,
                               atol=ROUND_OFF * np.abs(marker_force).sum())
    centre = scaling.position_to_solid(np.array([0.5 * 0.3125, 0.5 * 0.3125, 0.078125]))
    x_markers = scaling.position_to_solid(markers.positions)
    x_particles = plate.to_fluid_axes(positions)
    if plate.plane_strain:  # the markers' y is the cell's middle, the particles' in-plane
        x_particles[:, 1] = x_markers[0, 1]
    torque_markers = np.cross(x_markers - centre, marker_force).sum(axis=0)
    torque_particles = np.cross(x_particles - centre, particle_force).sum(axis=0)
    arm = float(np.abs(x_markers - centre).max())
    np.testing.assert_allclose(torque_particles, torque_markers, rtol=0,
                               atol=ROUND_OFF * arm * np.abs(marker_force).sum())


@pytest.mark.parametrize("ratio", RATIOS)
def test_the_base_walls_drag_joins_the_active_markers_loads(ratio):
    # [coupling] solid_load = "lower_boundary": the particles carry the markers' forces plus
    # the fluid's drag on the wall under the plate, exactly, tangentially, through the active
    # (surface) markers only; an inactive marker's particles get nothing of it
    plate = plate_of(RATIOS[ratio], "3d")
    ref = plate.body.reference_positions
    eroded = np.zeros(plate.body.n_particles, bool)
    markers = plate.markers(ref, np.zeros_like(ref), eroded, 1, 0.0, 1)
    active = markers.active.astype(bool)
    assert 0 < active.sum() < len(active)
    rng = np.random.default_rng(3)
    force = np.where(active[:, None], rng.normal(size=(plate.n_markers, 3)), 0.0)
    base = np.array([-0.3, 0.05, 0.7]) * np.abs(force[:, 0]).sum()  # normal part: ignored
    both = with_base_drag(force, base, markers.active)
    np.testing.assert_array_equal(both[~active], force[~active])
    np.testing.assert_array_equal(both[:, 2], force[:, 2])
    scaling = plate.scaling

    def total(marker_force):
        loads = plate.loads(marker_force, markers, eroded)
        return plate.to_fluid_axes(loads * plate.particle_volume[:, None]).sum(axis=0)

    newton = scaling.load_to_solid(np.ones((1, 3)), markers.volumes[:1])[0, 0] * \
        markers.volumes[0] * scaling.length**3  # [N] per unit fluid force
    expected = total(force) + newton * np.array([base[0], base[1], 0.0])
    np.testing.assert_allclose(total(both), expected, rtol=0,
                               atol=ROUND_OFF * newton * np.abs(force).sum())
    assert with_base_drag(force, np.zeros(3), markers.active) is force


@pytest.mark.parametrize(("ratio", "dimension"), CASES)
def test_a_rigid_motion_of_the_particles_is_the_markers_motion(ratio, dimension):
    plate = plate_of(RATIOS[ratio], dimension)
    ref = plate.body.reference_positions
    rng = np.random.default_rng(11)
    translation, spin = rng.normal(size=3), rng.normal(size=3)
    if plate.plane_strain:  # in the solid's x-y plane: a spin about its z
        translation[2], spin[:2] = 0.0, 0.0
    centre = ref.mean(axis=0)
    velocity = translation + np.cross(spin, ref - centre)
    eroded = np.zeros(plate.body.n_particles, bool)
    markers = plate.markers(ref, velocity, eroded, 1, 0.0)
    # a velocity linear in x is reproduced at the markers' own positions, exactly
    at_markers = plate.to_solid_axes(plate.scaling.position_to_solid(markers.positions))
    if plate.plane_strain:
        at_markers[:, 2] = 0.0
    expected = plate.to_fluid_axes(translation + np.cross(spin, at_markers - centre))
    got = markers.velocities / plate.scaling.velocity_to_fluid(1.0)
    np.testing.assert_allclose(got, expected, rtol=0, atol=ROUND_OFF * np.abs(expected).max())
    # a uniform velocity to round-off: a sum of up to 4^3 weighted terms, a few ulps (1e-15)
    markers = plate.markers(ref, np.broadcast_to(translation, ref.shape), eroded, 1, 0.0)
    np.testing.assert_allclose(markers.velocities / plate.scaling.velocity_to_fluid(1.0),
                               np.broadcast_to(plate.to_fluid_axes(translation[None])[0],
                                               markers.velocities.shape), rtol=1e-14)


@pytest.mark.parametrize(("ratio", "dimension"), CASES)
@pytest.mark.parametrize("layers", [1, None])
def test_the_added_mass_correction_sees_the_markers_motion_only(ratio, dimension, layers):
    """The correction's load rho_a (seen - seen_before) / dt must be, particle by particle, the
    reaction the loads carry back when the fluid resists the markers' acceleration (a marker
    force proportional to minus its velocity change): then C_a = w cancels it, and a motion
    within a fluid cell, which the fluid does not see, gets no correction."""
    plate = plate_of(RATIOS[ratio], dimension)
    ref = plate.body.reference_positions
    rng = np.random.default_rng(5)
    eroded = np.zeros(plate.body.n_particles, bool)
    eroded[rng.choice(plate.free, 7, replace=False)] = True  # the weights renormalised
    before, after = rng.normal(size=ref.shape), rng.normal(size=ref.shape)
    if plate.plane_strain:
        before[:, 2] = after[:, 2] = 0.0
    start = plate.markers(ref, before, eroded, 1, 0.0, layers)
    seen_before = plate.seen_velocities(before, start, eroded)
    moved = plate.markers(ref, after, eroded, 1, 0.0, layers)
    seen = plate.seen_velocities(after, moved, eroded) - seen_before
    change = moved.velocities - start.velocities
    # the fluid gives an inactive marker no force
    reaction = plate.loads(np.where(moved.active[:, None] > 0, -change, 0.0), moved, eroded)
    loaded = plate.loaded_particles(moved.active, eroded)  # the rows the correction changes
    assert np.all(reaction[np.setdiff1d(np.arange(len(ref)), loaded)] == 0.0)
    reaction, seen = reaction[loaded], seen[loaded]
    # one factor for every particle and component: the load scale over the velocity scale
    factor = -np.sum(reaction * seen) / np.sum(seen * seen)
    assert factor > 0
    np.testing.assert_allclose(reaction, -factor * seen, rtol=0,
                               atol=ROUND_OFF * np.abs(reaction).max())
    if not plate.matching:  # the particles' own velocity change is not what the fluid saw
        own = (after - before)[loaded]
        assert np.abs(reaction + factor * own).max() > 0.1 * np.abs(reaction).max()


@pytest.mark.parametrize("ratio", RATIOS)
def test_markers_at_rest_sit_within_second_order_of_their_cell_centres(ratio):
    plate = plate_of(RATIOS[ratio], "3d")
    ref = plate.body.reference_positions
    markers = plate.markers(ref, np.zeros_like(ref), np.zeros(len(ref), bool), 1, 0.0)
    dx, ds = plate.dx, plate.spacing
    n = np.arange(plate.n_markers)
    cells = plate.lattice.cells
    k, column = n % cells, n // cells
    i, j = column // 10, column % 10
    centres = (np.column_stack([i, j, k]) + 0.5) * dx
    # the overlap weights' centroid misses the centre by at most ds^2 / (4 dx) per axis
    # (the two cut particle cells at a cell's ends); none for a whole ratio
    bound = ds**2 / (4 * dx) if ratio != int(ratio) else 1e-14
    assert np.abs(markers.positions - centres).max() <= bound
    # a linear displacement field moves each marker by the field at its rest position
    gradient = np.array([[0.01, 0.02, -0.01], [0.0, 0.005, 0.01], [0.03, -0.02, 0.0]])
    displaced = ref + ref @ gradient.T
    moved = plate.markers(displaced, np.zeros_like(ref), np.zeros(len(ref), bool), 1, 0.0)
    np.testing.assert_allclose(moved.positions, markers.positions + markers.positions @
                               gradient.T, rtol=0, atol=1e-15)


def test_the_matching_lattice_gives_the_particles_themselves():
    default, stated = plate_of(None), plate_of(5)
    for plate in (default, stated):
        assert plate.matching and plate.mapping is None
        assert plate.n_markers == len(plate.free) == 50
    ref = default.body.reference_positions
    markers = default.markers(ref, ref, np.zeros(len(ref), bool), 1, 0.0)
    np.testing.assert_array_equal(markers.positions[:, [0, 2]],
                                  default.scaling.position_to_fluid(ref[default.free, :2]))


def test_a_detached_particle_flung_out_of_the_box_leaves_its_marker_at_rest_inside():
    # the matching lattice's markers are the free particles; a detached particle flies on in
    # the solid (a torn plate's debris went 1.3 box lengths downstream in a 40-cell run, and the
    # fluid refused the marker outside its box); it forces nothing, so its marker rests at home
    plate = plate_of(None)
    ref = plate.body.reference_positions
    eroded = np.zeros(len(ref), bool)
    flung = plate.free[7]
    eroded[flung] = True
    moved = ref.copy()
    moved[flung, 0] += 3 * plate.scaling.length * 0.3125  # three box lengths downstream
    velocity = np.zeros_like(ref)
    velocity[flung, 0] = 2.0  # m/s
    markers = plate.markers(moved, velocity, eroded, 1, 0.0)
    np.testing.assert_array_equal(markers.positions[7, [0, 2]],
                                  plate.scaling.position_to_fluid(ref[flung, :2]))
    assert not markers.velocities[7].any() and not markers.active[7]
    others = np.arange(plate.n_markers) != 7
    np.testing.assert_array_equal(markers.positions[others][:, [0, 2]],
                                  plate.scaling.position_to_fluid(
                                      moved[plate.free[others], :2]))
    assert markers.active[others].all()


@pytest.mark.parametrize("dimension", ["plane_strain", "3d"])
def test_a_pocket_of_eroded_particles_moves_the_markers_to_the_new_surface(dimension):
    plate = plate_of(12, dimension)  # 2.4 particles per cell
    body, lattice = plate.body, plate.lattice
    shape = body.shape if not plate.plane_strain else body.shape[:2]
    index = np.arange(body.n_particles).reshape(shape)
    eroded = np.zeros(body.n_particles, bool)
    anchored = lattice.anchored
    # a pocket: the top 4 particle layers of solid columns 5..9 (x), (and 5..9 in y); the
    # top fluid cell (particles 9.6..12 of the thickness) loses all the particles it holds
    # there, the one below (7.2..9.6) keeps the particles at 7.5 and 8.5
    top = slice(anchored + 12 - 4, anchored + 12)
    pocket = index[5:10, top] if plate.plane_strain else index[5:10, 5:10, top]
    eroded[pocket.ravel()] = True
    ref = body.reference_positions
    markers = plate.markers(ref, np.zeros_like(ref), eroded, 1, 0.0, layers=1)
    active = markers.active.astype(bool)
    cells = lattice.cells
    columns = active.reshape(-1, cells)
    assert (columns.sum(axis=1) == 1).all()  # one marker per column forces the flow
    # fluid columns 2 and 3 (x 4.8..9.6 particle spacings) lie over the pocket: their
    # surface is the fourth cell
    xcol = np.arange(plate.n_markers // cells) // (1 if plate.plane_strain else 10)
    ycol = np.arange(plate.n_markers // cells) % (1 if plate.plane_strain else 10)
    over = np.isin(xcol, [2, 3]) & (plate.plane_strain or np.isin(ycol, [2, 3]))
    surface = np.argmax(columns, axis=1)
    assert (surface[over] == cells - 2).all() and (surface[~over] == cells - 1).all()
    # the pocket's surface marker sits at its intact particles' centroid, below the others
    z = markers.positions[:, 2].reshape(-1, cells)
    assert z[over, cells - 2].max() < z[~over, cells - 2].min()
    # no eroded particle is loaded, and action = reaction
    force = np.random.default_rng(3).normal(size=(plate.n_markers, 3))
    if plate.plane_strain:
        force[:, 1] = 0.0
    force[~active] = 0.0  # the fluid does not force inactive markers
    loads = plate.loads(force, markers, eroded)
    assert not loads[eroded].any()
    scaling = plate.scaling
    marker_force = scaling.load_to_solid(force, markers.volumes) * \
        (markers.volumes * scaling.length**3)[:, None]
    particle_force = plate.to_fluid_axes(loads * plate.particle_volume[:, None])
    np.testing.assert_allclose(particle_force.sum(axis=0), marker_force.sum(axis=0), rtol=0,
                               atol=ROUND_OFF * np.abs(marker_force).sum())
    # a fluid column eroded through switches its markers off: fluid column 0 (x 0..2.4
    # spacings) holds the particles of solid columns 0 and 1
    through = index[0:2, anchored:] if plate.plane_strain else index[0:2, 0:2, anchored:]
    eroded[through.ravel()] = True
    markers = plate.markers(ref, np.zeros_like(ref), eroded, 1, 0.0, layers=1)
    assert not markers.active.reshape(-1, cells)[0].any()
    assert markers.active.reshape(-1, cells)[1:].any(axis=1).all()


@pytest.mark.parametrize(("layers", "interior_from"), [(5, 2), (12, 2), (12, 3)])
def test_the_held_interior_lies_interior_from_cells_below_the_surface_as_it_erodes(
        layers, interior_from):
    """``[coupling] held_interior_from``: per fluid column the surface marker and every solid
    cell at least ``interior_from`` cells below it force the flow, the ``interior_from - 1``
    between are free; over an eroded pocket the pattern moves down with the surface. On the
    matching lattice (5 layers) the columns are the particles'."""
    plate = plate_of(layers, "3d")
    body = plate.body
    anchored = plate.lattice.anchored
    index = np.arange(body.n_particles).reshape(body.shape)
    eroded = np.zeros(body.n_particles, bool)
    # a pocket over 5 x 5 solid columns that empties their top fluid cell: the top particle
    # layer on the matching lattice, the top 4 of 12 (as above) on the finer one
    gone = 1 if plate.matching else 4
    eroded[index[5:10, 5:10, anchored + layers - gone:].ravel()] = True
    ref = body.reference_positions
    surface = plate.markers(ref, np.zeros_like(ref), eroded, 1, 0.0, 1).active.astype(bool)
    held = plate.markers(ref, np.zeros_like(ref), eroded, 1, 0.0, 1,
                         interior_from).active.astype(bool)
    cells = plate.lattice.cells if not plate.matching else layers
    surface, held = surface.reshape(-1, cells), held.reshape(-1, cells)
    assert (surface.sum(axis=1) == 1).all() and (surface <= held).all()
    top = np.argmax(surface * np.arange(1, cells + 1), axis=1)  # each column's surface cell
    assert len(np.unique(top)) == 2  # the pocket's columns one cell lower
    k = np.arange(cells)[None, :]
    expected = (k == top[:, None]) | (k <= top[:, None] - interior_from)
    np.testing.assert_array_equal(held, expected)
    # held for the tangential velocity only, the interior's markers carry that flag, the
    # surface's the whole velocity's
    flags = plate.markers(ref, np.zeros_like(ref), eroded, 1, 0.0, 1, interior_from,
                          "tangential").active.reshape(-1, cells)
    np.testing.assert_array_equal(flags, np.where(surface, HOLDS_ALL,
                                                  np.where(held, HOLDS_TANGENTIAL, 0)))
    # the rigid plate's markers follow the same rule
    scene = scene_from_dict(raw_scene(layers, "3d"))
    rigid = plate_markers(scene, 1, interior_from).active.astype(bool)
    n = round(scene["plate"]["height"] / scene.cell_size)
    depth = n - 1 - rigid_layer(scene, n)
    np.testing.assert_array_equal(rigid, (depth == 0) | (depth >= interior_from))
    rigid_flags = plate_markers(scene, 1, interior_from, "tangential").active
    np.testing.assert_array_equal(rigid_flags, np.where(
        depth == 0, HOLDS_ALL, np.where(depth >= interior_from, HOLDS_TANGENTIAL, 0)))


def rigid_layer(scene, n: int) -> np.ndarray:
    """The cell layer of each of a rigid plate's markers (layer fastest-varying last: z)."""
    d = scene["domain"]
    return np.repeat(np.arange(n), d["nx"] * d["ny"])


@pytest.mark.parametrize(("change", "message"), [
    ({"plate": {"solid_layers": 4}},
     (r"\[plate\] solid_layers = 4: a solid spacing .* larger than the fluid cell .* "
     r"expected solid_layers >= 5")),
    ({"plate": {"solid_layers": 12}, "domain": {"lx": 0.25, "nx": 8}},
     (r"\[domain\] lx = 0.25 is 19.2 solid spacings of 0.0130208 L0 .*expected a whole "
     r"number; nearest lx whole in both fluid cells and solid spacings: 0.15625 or 0.3125 "
     r"\(nx = 5 or 10\), or \[plate\] solid_layers = 10 or 15")),
    ({"plate": {"solid_layers": 5}, "solid": {"horizon_ratio": 6.0}},
     r"\[solid\] horizon_ratio = 6: the horizon .* is wider than the plate"),
])
def test_bad_solid_lattices_are_refused_with_one_line(change, message):
    raw = raw_scene(None)
    for section, values in change.items():
        raw[section].update(values)
    with pytest.raises(SceneError, match=message) as info:
        scene_from_dict(raw)
    assert "\n" not in str(info.value)


def test_erosim_similar_names_the_solid_lattice(tmp_path, capsys):
    import tomli_w

    from coupler.cli import main

    scene = tmp_path / "nonmatching.toml"
    scene.write_text(tomli_w.dumps(raw_scene(12)))
    assert main(["similar", str(scene), "--velocity", "0.03", "-o",
                 str(tmp_path / "similar.toml")]) == 0
    out = capsys.readouterr().out
    assert "solid lattice: 12 + 2 layers of 0.01302 L0, 2.4 per fluid cell (24 x 14)" in out
    similar = tomllib.loads((tmp_path / "similar.toml").read_text())
    assert similar["plate"]["solid_layers"] == 12  # the similar scene keeps the lattice
