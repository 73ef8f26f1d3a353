"""A body-fitted channel with its cells graded towards the walls ([domain] wall_grading), with
the real blockMesh and pimpleFoam: laminar Poiseuille flow, where G and the profile are known."""

from __future__ import annotations

import numpy as np
import pytest

from coupler.channel.errors import StatsError
from coupler.channel.geometry import load_channel_geometry
from coupler.foam.case import write_case
from coupler.foam.fields import read_internal_field
from coupler.foam.flow_state import cell_centres, save_state
from coupler.foam.run import run_case
from coupler.foam.times import time_directories
from coupler.immersed_wall.gradient import gradient_statistics
from coupler.scene import SceneError, scene_from_dict, z_faces

pytestmark = pytest.mark.openfoam

RE = 20.0


def channel(name: str, nz: int, grading: float = 1.0, **flow) -> dict:
    # the viscous decay time h^2 / (pi^2 nu) = 2: t = 24 leaves e^-12 of the start
    return {"scene": {"name": name},
            "domain": {"lx": 0.25, "ly": 0.125, "lz": 1.0, "nx": nz // 4, "ny": nz // 8,
                       "nz": nz, "wall_grading": grading},
            "flow": {"reynolds_bulk": RE, **(flow or {"initial": "uniform"})},
            "time": {"end_time": 24.0, "max_courant": 0.9, "max_dt": 0.05,
                     "write_interval": 4.0, "purge_write": 0}}


def test_z_faces_grow_geometrically_from_both_walls():
    faces = z_faces(1.0, 8, 4.0)
    sizes = np.diff(faces)
    assert faces[0] == 0.0 and faces[-1] == pytest.approx(1.0, abs=1e-15)
    assert sizes[3] / sizes[0] == pytest.approx(4.0, rel=1e-12)  # the middle over the wall cell
    assert sizes[1] / sizes[0] == pytest.approx(4.0 ** (1 / 3), rel=1e-12)
    assert np.allclose(sizes, sizes[::-1], rtol=1e-12)  # the two halves mirror each other
    assert np.allclose(z_faces(1.0, 4), [0, 0.25, 0.5, 0.75, 1.0])


def test_a_graded_channel_converges_at_second_order(tmp_path):
    # Poiseuille flow u = 6 U_b z (1 - z), G = 12 nu U_b, on 16 and 32 cells graded 2:1
    # towards the walls: G's error falls fourfold with the cells halved (measured -0.89 % and
    # -0.22 %; the uniform grid's -0.78 % and -0.19 %: a parabola has no wall layer for the
    # grading to resolve). The 32-cell run starts from the uniform 32-cell run's state,
    # interpolated in z onto the graded cells.
    uniform = tmp_path / "uniform"
    write_case(scene_from_dict(channel("uniform", 32)), uniform)
    run_case(uniform, stream=None)
    state = tmp_path / "uniform.npz"
    save_state(uniform, time_directories(uniform)[-1][1].name, state)
    scenes = {16: scene_from_dict(channel("graded16", 16, 2.0)),
              32: scene_from_dict(channel("graded32", 32, 2.0, initial="state",
                                          initial_state=str(state)))}
    exact = 12.0 / RE
    errors = {}
    for nz, scene in scenes.items():
        case = tmp_path / f"graded{nz}"
        write_case(scene, case)
        if nz == 32:  # the mapped start: already the parabola, to the uniform grid's error
            u0 = read_internal_field(case / "0" / "U", scene.ncells)
            z = cell_centres(scene)[2]
            assert np.max(np.abs(u0[:, 0] - 6 * z * (1 - z))) / 1.5 < 3e-3
        run_case(case, stream=None)
        g = gradient_statistics(case, 16.0)
        assert g["fluid_height"] == pytest.approx(1.0)
        errors[nz] = g["mean"] / exact - 1
        # the profile at the graded cells' centres (coupler.scene.z_faces): the mesh blockMesh
        # made is the one the centres say
        z = cell_centres(scene)[2]
        u = read_internal_field(case / time_directories(case)[-1][1].name / "U", scene.ncells)
        assert np.max(np.abs(u[:, 0] - 6 * z * (1 - z))) / 1.5 < 3 * abs(errors[nz]), nz
    print("G errors:", errors)
    assert errors[16] / errors[32] == pytest.approx(4.0, rel=0.15)
    assert abs(errors[32]) < 3e-3
    with pytest.raises(StatsError, match="graded in z"):
        load_channel_geometry(tmp_path / "graded32")
    # a state of the graded case itself (a run continued in pieces) starts the next case on
    # the same cells as it is, not interpolated again as if its cells were uniform
    graded = tmp_path / "graded32.npz"
    save_state(tmp_path / "graded32", time_directories(tmp_path / "graded32")[-1][1].name, graded)
    again = scene_from_dict(channel("again32", 32, 2.0, initial="state",
                                    initial_state=str(graded)))
    write_case(again, tmp_path / "again32")
    with np.load(graded) as kept:
        start = read_internal_field(tmp_path / "again32" / "0" / "U", again.ncells)
        assert np.array_equal(start.astype(np.float32), kept["U"])
    # and one of another grading is refused, not read as if its cells were uniform
    other = scene_from_dict(channel("other32", 32, 1.5, initial="state",
                                    initial_state=str(graded)))
    with pytest.raises(SceneError, match="graded 2:1 towards the walls, the scene's 1.5:1"):
        write_case(other, tmp_path / "other32")


def test_grading_is_for_a_body_fitted_channel():
    with pytest.raises(SceneError, match="wall_grading = 4 grades a body-fitted channel"):
        scene_from_dict({**channel("plate", 16, 4.0),
                         "plate": {"enabled": True, "height": 0.125}})
    with pytest.raises(SceneError, match="an even nz"):
        scene_from_dict({**channel("odd", 16, 4.0),
                         "domain": {"lx": 0.25, "ly": 0.125, "lz": 1.0, "nx": 4, "ny": 2,
                                    "nz": 15, "wall_grading": 4.0}})
    with pytest.raises(SceneError, match="wall_grading"):
        scene_from_dict(channel("less", 16, 0.5))
    # the laminar channel's G drifted at dx / dz = 4.3 and 8.7 (docs/running.md)
    with pytest.raises(SceneError, match="times flatter than wide"):
        scene_from_dict({**channel("flat", 64, 4.0),
                         "domain": {"lx": 0.25, "ly": 0.125, "lz": 1.0, "nx": 8, "ny": 4,
                                    "nz": 64, "wall_grading": 4.0}})
    assert scene_from_dict(channel("fine", 64, 4.0)).z_faces[1] == pytest.approx(0.0072, rel=0.01)
