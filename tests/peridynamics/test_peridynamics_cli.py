"""The erosim-solid command: scene validation, a short run, its outputs and a restart."""

import shutil
from pathlib import Path

import h5py
import meshio
import numpy as np
import pytest
from conftest import ROOT

from peridynamics.cli import main
from peridynamics.scene import SceneError, load_scene, validate_scene

SCENE = ROOT / "peridynamics" / "scenes" / "plate_shear.toml"


def test_plate_shear_scene_runs_and_writes_paraview_and_restart_files(tmp_path, capsys):
    scene = tmp_path / "plate.toml"
    shutil.copy(SCENE, scene)
    out = tmp_path / "out"
    assert main([str(scene), "--output", str(out), "--duration", "0.5"]) == 0
    assert "step" in capsys.readouterr().out
    frames = sorted(out.glob("particles_*.vtu"))
    assert len(frames) == 3  # t = 0, 0.25, 0.5 s
    mesh = meshio.read(frames[-1])
    assert {"displacement", "velocity", "damage", "load", "eroded"} <= set(mesh.point_data)
    assert mesh.point_data["displacement"][:, 0].max() > 0  # sheared along +x
    assert "particles_00002.vtu" in (out / "particles.pvd").read_text()
    with h5py.File(out / "state.h5") as f:
        assert f.attrs["time"] == pytest.approx(0.5)  # advance() lands on the window end
    assert (
        main(
            [
                str(scene),
                "--output",
                str(out),
                "--restart",
                str(out / "state.h5"),
                "--duration",
                "0.25",
            ]
        )
        == 0
    )
    rows = np.loadtxt(out / "history.csv", delimiter=",", skiprows=1)
    assert rows[-1, 0] == pytest.approx(0.75)


@pytest.mark.parametrize(
    ("scene", "pattern"),
    [
        ({"solid": {"youngs_modulus": -5}}, r"\[solid\] youngs_modulus = -5: expected > 0"),
        ({"lattice": {"shape": [4, 4]}}, r"\[lattice\] shape = \[4, 4\]: expected three axes"),
        ({"lattice": {"periodic": [1, 0, 0]}}, (r"\[lattice\] periodic = \[1, 0, 0\]: expected a "
                                               r"list of 3 booleans")),
        ({"solid": {"integrator": "euler"}}, (r"\[solid\] integrator = 'euler': expected 'verlet' "
                                             r"or 'rk3'")),
        ({"load": {"traction": 1}}, r"unknown key in \[load\] 'traction'"),
        ({"run": {"duration": 0}}, r"\[run\] duration = 0: expected > 0"),
        ({"material": {"youngs_modulus": -5}}, r"\[solid\] youngs_modulus = -5"),  # old layout
    ],
)
def test_bad_solid_scene_keys_are_named(scene, pattern):
    with pytest.raises(SceneError, match=pattern):
        validate_scene(scene)


def test_an_error_names_the_scene_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[solid]\nhorizon_ratio = 0.5\n")
    with pytest.raises(SceneError, match=r"bad\.toml: \[solid\] horizon_ratio = 0\.5: expected "
                                         r"1 <= m <= 10"):
        load_scene(bad)
    assert main([str(bad)]) == 2


def test_standalone_and_coupled_solid_sections_have_the_same_keys_and_defaults():
    from coupler.scene import scene_from_dict

    assert validate_scene({})["solid"] == scene_from_dict({})["solid"]


OLD_LAYOUT = """
[material]
youngs_modulus  = 50.0
fracture_energy = 1.32e-3
thickness       = 2.0e-3
[lattice]
shape           = [24, 12, 14]
anchored_layers = 2
[solver]
damping         = 1000.0
time_step       = 1.0e-3
[run]
output_dir      = "out"
"""

NEW_LAYOUT = """
[solid]
youngs_modulus  = 50.0
fracture_energy = 1.32e-3
calibration     = "lattice"
anchored_layers = 2
damping         = 1000.0
[lattice]
shape           = [24, 12, 14]
thickness       = 2.0e-3
[run]
time_step       = 1.0e-3
output_dir      = "out"
"""


def test_a_scene_in_the_old_layout_loads_as_before_with_one_notice(tmp_path, capsys):
    old, new = tmp_path / "old.toml", tmp_path / "new.toml"
    old.write_text(OLD_LAYOUT)
    new.write_text(NEW_LAYOUT)
    assert load_scene(new) == load_scene(old)  # calibration: the old layout's default, lattice
    notices = capsys.readouterr().err.splitlines()
    assert len(notices) == 1 and "old.toml" in notices[0] and "calibration" in notices[0]


def test_a_solid_scene_on_a_base_writes_where_the_base_says(tmp_path):
    (tmp_path / "child").mkdir()
    base = tmp_path / "plate_shear.toml"
    shutil.copy(SCENE, base)
    child = tmp_path / "child" / "longer.toml"
    child.write_text('base = "../plate_shear.toml"\n[run]\nduration = 4.0\n')
    scene, original = load_scene(child), load_scene(base)
    assert scene["run"]["duration"] == 4.0
    assert Path(scene["run"]["output_dir"]).resolve() == Path(original["run"]["output_dir"])
    scene["run"]["duration"] = original["run"]["duration"]
    scene["run"]["output_dir"] = original["run"]["output_dir"]
    assert scene == original
