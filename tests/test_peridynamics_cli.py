"""The erosim-solid command: scene validation, a short run, its outputs and a restart."""

import shutil
from pathlib import Path

import h5py
import meshio
import numpy as np
import pytest

from peridynamics.cli import main
from peridynamics.scene import validate_scene

SCENE = Path(__file__).resolve().parents[1] / "peridynamics" / "scenes" / "plate_shear.toml"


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
    "scene, key",
    [
        ({"material": {"youngs_modulus": -5}}, "material.youngs_modulus"),
        ({"lattice": {"shape": [4, 4]}}, "lattice.shape"),
        ({"solver": {"integrator": "euler"}}, "solver.integrator"),
        ({"load": {"traction": 1}}, "load.traction"),
        ({"run": {"duration": 0}}, "run.duration"),
    ],
)
def test_bad_scene_keys_are_named(scene, key):
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        validate_scene(scene)
