"""Immersed-boundary plate with the real pimpleFoam and the real immersedBoundaryForce option.

A rigid plate of 4 cell layers (0 <= z <= h_p = 0.125) on the bottom wall of a laminar channel at
Re 20; the top wall is rigid at z = lz = 1.125. Above the plate the steady flow is plane
Poiseuille flow between the top wall and the IBM's effective wall z_w, which is measured.
"""

from __future__ import annotations

import numpy as np
import pytest

from coupler.channel import mean_pressure_gradient
from coupler.foam.case import write_case
from coupler.foam.flow_state import cell_centres
from coupler.foam.records import (
    IBM_TIMING_COLUMNS,
    read_ibm_base_drag,
    read_ibm_forces,
    read_ibm_timings,
)
from coupler.foam.run import FoamError, run_case
from coupler.immersed_wall.laminar_plate import (
    H_P,
    couette_poiseuille,
    final_state,
    plate_momentum_balance,
    plate_scene,
    poiseuille_over_plate,
    profile,
    rpb_kernel,
)
from coupler.scene import scene_from_dict

pytestmark = pytest.mark.openfoam


def test_rpb_kernel_partition_of_unity_and_first_moment():
    # The kernel's defining moments (Roma et al. 1999): sum phi = 1, sum r phi = 0,
    # sum phi^2 = 1/2 for every shift of the grid.
    for shift in np.linspace(0, 1, 11):
        r = np.arange(-3, 4) + shift
        phi = np.array([rpb_kernel(v) for v in r])
        assert phi.sum() == pytest.approx(1, abs=1e-12)
        assert (r * phi).sum() == pytest.approx(0, abs=1e-12)
        assert (phi**2).sum() == pytest.approx(0.5, abs=1e-12)


@pytest.fixture(scope="module")
def rigid_plate(tmp_path_factory):
    scene = plate_scene()
    case = tmp_path_factory.mktemp("ibm_rigid")
    write_case(scene, case)
    run_case(case, stream=None)
    return scene, case


def test_ibm_plate_poiseuille_profile_above_effective_wall(rigid_plate):
    scene, case = rigid_plate
    r = poiseuille_over_plate(scene, case)
    error, shift = r["profile_error"], r["wall_shift_dx"]
    print(f"effective wall z_w = {r['z_w']:.5f}: {shift:+.3f} dx from the top marker layer; "
          f"profile error {error:.2e} of u_c; residual {r['residual']:.2e}")
    # Issue requirement: within 2% of the centreline velocity.
    assert error < 0.02
    # The effective wall lies within half a cell of the top marker layer (the thesis finds
    # dx/3 below it with its explicit scheme; this implicit scheme measures -0.04 dx).
    assert abs(shift) < 0.5
    # Issue requirement: no-slip residual after the multidirect iterations (16 here) below
    # 1e-3 of the bulk velocity.
    assert r["residual"] < 1e-3


def test_ibm_plate_momentum_balance(rigid_plate):
    scene, case = rigid_plate
    b = plate_momentum_balance(scene, case)
    body, imbalance = b["plate_force"], b["imbalance"]
    print(f"IBM force {body:.6g} + walls {b['walls']:.6g} vs driving {b['driving']:.6g}: "
          f"{imbalance:+.2e}")
    # Issue requirement: within 0.5% in the steady state.
    assert abs(imbalance) < 5e-3
    # The plate holds the fluid back: the force on it points downstream; y and z vanish.
    assert body > 0
    assert abs(b["force_y"]) < 1e-9 and abs(b["force_z"]) < 1e-6 * body


def test_translating_plate_gives_couette_poiseuille(rigid_plate, tmp_path):
    scene0, case0 = rigid_plate
    z_w = poiseuille_over_plate(scene0, case0)["z_w"]
    u_p = 0.5
    scene = plate_scene(velocity=[u_p, 0.0, 0.0])
    write_case(scene, tmp_path)
    run_case(tmp_path, stream=None)
    r = couette_poiseuille(scene, tmp_path, z_w, u_p)
    print(f"Couette-Poiseuille error {r['profile_error']:.2e} of the maximum velocity")
    assert r["profile_error"] < 0.02  # as for the rigid plate
    # The markers move with the plate: the velocity interpolated to each marker layer with the
    # Roma-Peskin-Berger kernel (cells below z = 0 do not exist) is u_p within 1% (the resting
    # wall half a cell below the plate drags its bottom layer every step, so the residual is
    # larger than for the rigid plate: ~2e-3). Cell values may oscillate: the kernel does not
    # see the checkerboard.
    print(f"multidirect residual {r['residual']:.2e}")
    for k, at_marker in enumerate(r["marker_velocity"]):
        assert at_marker == pytest.approx(u_p, rel=1e-2), f"marker layer {k}: {at_marker}"


def test_non_uniform_mesh_near_markers_is_refused(tmp_path):
    from PyFoam.RunDictionary.ParsedParameterFile import ParsedParameterFile

    scene = plate_scene()
    write_case(scene, tmp_path)
    mesh = ParsedParameterFile(str(tmp_path / "system" / "blockMeshDict"))
    mesh["blocks"][4] = "(1 1 3)"  # graded in z: cells are no longer cubes
    mesh.writeFile()
    with pytest.raises(FoamError, match="not uniform and cubic"):
        run_case(tmp_path, stream=None)


def test_markers_sit_on_the_solid_lattice(tmp_path):
    from coupler.foam.rigid_plate import plate_markers

    scene = plate_scene()
    m = plate_markers(scene)
    dx = scene.cell_size
    assert len(m.positions) == 8 * 4 * 4
    z = cell_centres(scene)[2]
    inside = z < H_P
    np.testing.assert_allclose(np.sort(m.positions[:, 2]), np.sort(z[inside]))
    np.testing.assert_allclose(m.volumes, dx**3)


def test_a_continued_run_keeps_the_earlier_force_record(tmp_path):
    # The option writes forces.dat from t = 0 and forces_<t>.dat when a run continues from a
    # written time t; read_ibm_forces joins them. The joined record must be the uninterrupted
    # run's: same steps, forces equal to the 8 digits of the ascii restart fields.
    from PyFoam.RunDictionary.ParsedParameterFile import ParsedParameterFile

    scene = plate_scene()
    scene["time"].update(end_time=1.0, write_interval=0.5)
    whole, split = tmp_path / "whole", tmp_path / "split"
    for case in (whole, split):
        write_case(scene, case)
    run_case(whole, stream=None)
    control = ParsedParameterFile(str(split / "system" / "controlDict"))
    control["endTime"] = 0.5
    control.writeFile()
    run_case(split, stream=None)
    control["endTime"] = 1.0
    control.writeFile()
    run_case(split, stream=None)
    folder = split / "postProcessing" / "ibm"
    assert (folder / "forces.dat").exists() and (folder / "forces_0.5.dat").exists()
    a, b = read_ibm_forces(whole), read_ibm_forces(split)
    assert np.all(np.diff(b[:, 0]) > 0)
    assert a.shape == b.shape
    np.testing.assert_allclose(b[:, 0], a[:, 0], rtol=1e-9)
    np.testing.assert_allclose(b[:, 1], a[:, 1], rtol=1e-5, atol=1e-7 * np.abs(a[:, 1]).max())
    # the timing columns join alike; markers from a file: nothing exchanged or scattered
    timing = read_ibm_timings(split)
    np.testing.assert_array_equal(timing[:, 0], b[:, 0])
    assert np.all(timing[:, 6:] == 0) and np.all(timing[:, 2] > 0)
    # the first run's log is kept and joined: the same dt-weighted mean pressure gradient
    assert (split / "log.pimpleFoam.until_0.5").exists()
    g_whole, _ = mean_pressure_gradient(whole, [0.0, 1.0])
    g_split, source = mean_pressure_gradient(split, [0.0, 1.0])
    assert "log.pimpleFoam" in source
    assert g_split == pytest.approx(g_whole, rel=1e-6)


def test_force_records_join_with_a_restart_from_an_earlier_time(tmp_path):
    # A restart from t = 2 after a run that reached t = 3: the later file's rows replace the
    # earlier file's from t = 2 on; rows up to and at t = 2 are kept.
    folder = tmp_path / "postProcessing" / "ibm"
    folder.mkdir(parents=True)
    header = "# time Fx Fy Fz residual active\n"
    first = [[t, t, 0, 0, 1e-4, 8] for t in (1.0, 2.0, 3.0)]
    again = [[t, -t, 0, 0, 1e-4, 8] for t in (2.5, 3.0, 3.5)]
    for name, rows in (("forces.dat", first), ("forces_2.dat", again)):
        (folder / name).write_text(header + "".join(" ".join(map(str, r)) + "\n" for r in rows))
    joined = read_ibm_forces(tmp_path)
    np.testing.assert_array_equal(joined[:, 0], [1.0, 2.0, 2.5, 3.0, 3.5])
    np.testing.assert_array_equal(joined[:, 1], [1.0, 2.0, -2.5, -3.0, -3.5])
    with pytest.raises(FoamError, match="forces"):
        read_ibm_forces(tmp_path / "nothing")
    # files without the timing columns (an option built before them) have no timings
    with pytest.raises(FoamError, match="clock_s"):
        read_ibm_timings(tmp_path)


def test_the_base_drag_is_read_from_the_files_that_have_it(tmp_path):
    # A run recorded without the base drag columns, continued from t = 2 by an option that
    # writes them: the base drag's rows are the continuation's only, the forces' all of them.
    folder = tmp_path / "postProcessing" / "ibm"
    folder.mkdir(parents=True)
    timers = [0.0] * len(IBM_TIMING_COLUMNS)
    old = [[t, t, 0, 0, 1e-4, 8, *timers] for t in (1.0, 2.0)]
    new = [[t, t, 0, 0, 1e-4, 8, *timers, -0.1 * t, 0.0, 0.0] for t in (2.5, 3.0)]
    for name, rows in (("forces.dat", old), ("forces_2.dat", new)):
        (folder / name).write_text("# time ...\n" + "".join(
            " ".join(map(str, r)) + "\n" for r in rows))
    base = read_ibm_base_drag(tmp_path)
    np.testing.assert_array_equal(base[:, 0], [2.5, 3.0])
    np.testing.assert_allclose(base[:, 1], [-0.25, -0.3], rtol=1e-15)
    assert len(read_ibm_forces(tmp_path)) == 4
    (folder / "forces_2.dat").unlink()
    with pytest.raises(FoamError, match="base_Fx"):
        read_ibm_base_drag(tmp_path)


# -- a rigid plate on each wall ([plate] walls = "both") ---------------------------------------
LZ2 = 1.25  # two plates of h_p and a fluid height of 1


def two_plate_scene(**plate):
    return plate_scene(LZ2, 40, "ibm-two-plates-laminar", walls="both", **plate)


def test_two_plates_mirror_each_other_and_refuse_what_they_cannot_be(tmp_path):
    from coupler.foam.rigid_plate import fluid_top, plate_markers
    from coupler.scene import SceneError

    scene = two_plate_scene(interface_offset=0.2)
    one = scene_from_dict({**scene.raw, "plate": {**scene.raw["plate"], "walls": "bottom"}})
    both, bottom = plate_markers(scene), plate_markers(one)
    n = len(bottom.positions)
    assert len(both.positions) == 2 * n
    # the top plate is the bottom one mirrored in the channel's middle, the surface offset
    # included (moved up, into the top plate)
    assert np.array_equal(both.positions[:n], bottom.positions)
    mirrored = both.positions[n:].copy()
    mirrored[:, 2] = LZ2 - mirrored[:, 2]
    assert np.allclose(mirrored, bottom.positions, rtol=0, atol=1e-12)
    assert fluid_top(scene) == pytest.approx(LZ2 - H_P) and fluid_top(one) == LZ2
    write_case(scene, tmp_path)
    info = __import__("json").loads((tmp_path / "erosim_case.json").read_text())
    assert info["walls"] == {"bottom_z": H_P, "top_z": pytest.approx(LZ2 - H_P)}
    with pytest.raises(SceneError, match=r"walls = 'both' .* needs \[plate\] markers = 'file'"):
        two_plate_scene(markers="coupler")
    with pytest.raises(SceneError, match=r"walls = 'both' takes the no-slip walls"):
        two_plate_scene(base="slip")
    with pytest.raises(SceneError, match="between the plates"):
        scene_from_dict({**scene.raw, "domain": {**scene.raw["domain"], "lz": 0.34375,
                                                  "nz": 11}})


def test_two_plates_give_a_symmetric_poiseuille_flow_between_their_effective_walls(tmp_path):
    # The steady laminar flow between two immersed plates: u = g / (2 nu) (z - z_w)(z_t - z)
    # between effective walls z_w and z_t = lz - z_w, each within half a cell of its plate's
    # top marker layer as the single plate's (test above), the profile within 2 % of the
    # centreline velocity, symmetric about the middle to the solver's tolerance, and the
    # markers' force balancing the driving pressure gradient over the fluid between them
    # (the real walls at z = 0 and lz lie under the plates, in fluid at rest).
    scene = two_plate_scene()
    write_case(scene, tmp_path)
    run_case(tmp_path, stream=None)
    u, g, forces = final_state(tmp_path, scene)
    dx = scene.cell_size
    z, ux = profile(u, scene)
    assert np.max(np.abs(ux - ux[::-1])) < 1e-4 * ux.max()
    inside = (z >= H_P + dx) & (z <= LZ2 - H_P - dx)
    # u = a (z - z_w)(lz - z_w - z): with s = z_w, u / a = (z - s)(lz - s - z) = z (lz - z) -
    # s lz + s^2, so u / a - z (lz - z) = s^2 - s lz, one number
    a = g / (2 * scene.nu)
    c = float(np.mean(ux[inside] / a - z[inside] * (LZ2 - z[inside])))
    z_w = (LZ2 - np.sqrt(LZ2**2 + 4 * c)) / 2
    exact = a * (z - z_w) * (LZ2 - z_w - z)
    u_c = a * ((LZ2 - 2 * z_w) / 2) ** 2
    error = np.max(np.abs(ux[inside] - exact[inside])) / u_c
    shift = (z_w - (H_P - dx / 2)) / dx
    print(f"effective walls {z_w:.5f} and {LZ2 - z_w:.5f}: {shift:+.3f} dx from the top "
          f"marker layers; profile error {error:.2e} of u_c")
    assert error < 0.02 and abs(shift) < 0.5
    d = scene["domain"]
    area = d["lx"] * d["ly"]
    driving = g * area * (LZ2 - 2 * H_P)  # meanVelocityForce on the fluid between the plates
    imbalance = (forces[-1, 1] - driving) / driving
    print(f"IBM force {forces[-1, 1]:.6g} vs driving {driving:.6g}: {imbalance:+.2e}")
    assert abs(imbalance) < 5e-3


def test_a_rigid_plate_forces_as_a_coupled_plate_at_rest_when_asked():
    # [plate] forcing = "as_coupled": the layers [coupling] marker_layers and
    # held_interior_from name force, on both plates; the others are written inactive
    from coupler.exchange.protocol import HOLDS_ALL, HOLDS_TANGENTIAL
    from coupler.foam.rigid_plate import scene_markers

    n_layers = round(H_P / two_plate_scene().cell_size)  # 4
    every = scene_markers(two_plate_scene())
    assert np.all(every.active == HOLDS_ALL)

    def depth_of(markers):  # layers above each marker in its own plate
        z = markers.positions[:, 2] / two_plate_scene().cell_size
        layer = np.floor(np.minimum(z, LZ2 / two_plate_scene().cell_size - z)).astype(int)
        return n_layers - 1 - layer

    top = scene_markers(two_plate_scene(forcing="as_coupled"))  # marker_layers = 1 by default
    depth = depth_of(top)
    assert np.array_equal(top.active != 0, depth == 0)
    raw = two_plate_scene(forcing="as_coupled").raw
    held = scene_markers(scene_from_dict({**raw, "coupling": {
        "marker_layers": 1, "held_interior_from": 3, "held_interior_components": "tangential"}}))
    depth = depth_of(held)
    assert np.array_equal(held.active == HOLDS_ALL, depth == 0)
    assert np.array_equal(held.active == HOLDS_TANGENTIAL, depth >= 3)
    assert not np.any(held.active[(depth == 1) | (depth == 2)])
