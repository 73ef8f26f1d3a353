"""Scene validation and case generation without running a solver."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from coupler.foam.case import cell_centres, initial_velocity, read_case_info, write_case
from coupler.foam.fields import read_internal_field
from coupler.scene import SCHEMA, SceneError, load_scene, scene_from_dict

SCENES = Path(__file__).resolve().parent.parent / "workflows" / "scenes"


def test_every_shipped_scene_validates():
    files = sorted(SCENES.glob("*.toml"))
    assert files
    for path in files:
        load_scene(path)


def test_non_uniform_grid_is_refused_with_a_fix():
    raw = {"domain": {"lx": 1.0, "ly": 0.5, "lz": 1.0, "nx": 8, "ny": 8, "nz": 8}}
    with pytest.raises(SceneError, match=r"\[domain\].*dx = dy = dz.*ny = 4"):
        scene_from_dict(raw)


@pytest.mark.parametrize(
    ("raw", "pattern"),
    [
        ({"flow": {"reynolds": 100}}, r"unknown key in \[flow\] 'reynolds'.*reynolds_bulk"),
        ({"flw": {}}, r"unknown section 'flw'.*'flow'"),
        ({"flow": {"reynolds_bulk": -1.0}}, r"\[flow\] reynolds_bulk = -1.0: expected > 0"),
        ({"domain": {"nx": 8.5}}, r"\[domain\] nx = 8.5: expected an integer"),
        ({"time": {"max_courant": 2.0}}, r"\[time\] max_courant = 2.0: expected in \(0, 1\]"),
        ({"flow": {"initial": "turbulent"}}, r"\[flow\] initial = 'turbulent'"),
        ({"solver": {"pressure_solver": True}}, r"\[solver\] pressure_solver = True"),
        ({"flow": {"initial": "state"}}, r"initial_state"),
    ],
)
def test_bad_scene_keys_are_named(raw, pattern):
    with pytest.raises(SceneError, match=pattern):
        scene_from_dict(raw)


def test_cli_reports_bad_scene_in_one_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[domain]\nnx = 'many'\n")
    out = subprocess.run([sys.executable, "-m", "coupler.cli", "case", str(bad), "-o",
                          str(tmp_path / "c")], check=False, capture_output=True, text=True)
    assert out.returncode == 2
    assert "[domain] nx = 'many': expected an integer" in out.stderr
    assert "Traceback" not in out.stderr


def test_every_schema_key_is_documented():
    for section, keys in SCHEMA.items():
        for key, spec in keys.items():
            assert spec.doc, f"[{section}] {key} has no documentation"


def test_thesis_initial_field_is_equation_4_18(tmp_path):
    scene = scene_from_dict({"domain": {"lx": 1.0, "ly": 0.5, "lz": 1.0, "nx": 8, "ny": 4,
                                        "nz": 8}})
    write_case(scene, tmp_path)
    u = read_internal_field(tmp_path / "0" / "U", scene.ncells)
    _, y, z = cell_centres(scene)
    np.testing.assert_allclose(u[:, 0], 6 * z * (1 - z), rtol=1e-9)
    np.testing.assert_allclose(u[:, 1], 6 * np.cos(np.pi * z / 2) * np.sin(2 * np.pi * y / 0.5),
                               atol=1e-9)
    np.testing.assert_allclose(u[:, 2], np.sin(np.pi * z / 2) * np.cos(2 * np.pi * y / 0.5),
                               atol=1e-9)
    # The parabola carries the bulk velocity 1: its midpoint-rule mean over 8 cells is exact to
    # O(dz^2): the midpoint rule over-integrates a concave parabola by dz^2/2 = 1/128.
    assert u[:, 0].mean() == pytest.approx(1 + 1 / 128, rel=1e-12)
    info = read_case_info(tmp_path)
    assert info["mesh"]["dx"] == pytest.approx(0.125)
    assert info["nu"] == pytest.approx(1 / 100)


def test_noise_is_seeded():
    raw = {"flow": {"noise_amplitude": 0.1, "noise_seed": 3}}
    a, b = initial_velocity(scene_from_dict(raw)), initial_velocity(scene_from_dict(raw))
    np.testing.assert_array_equal(a, b)
    c = initial_velocity(scene_from_dict({"flow": {"noise_amplitude": 0.1, "noise_seed": 4}}))
    assert np.abs(a - c).max() > 0.01


def test_readme_documents_every_scene_key():
    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    for section, keys in SCHEMA.items():
        for key in keys:
            assert f"| `[{section}]` | `{key}` |" in readme, f"README lacks [{section}] {key}"


def test_case_vertices_keep_every_digit_and_a_second_write_changes_nothing(tmp_path):
    # PyFoam writes vectors with '%g' (6 digits): a box of 4/24 became 0.166667 and its cells
    # were 2e-6 off cubic, which the IBM option refuses.
    raw = {"domain": {"lx": 4 / 24, "ly": 1 / 24, "lz": 1.0, "nx": 4, "ny": 1, "nz": 24},
           "flow": {"reynolds_bulk": 20.0, "initial": "laminar"},
           "plate": {"enabled": True, "height": 0.125}}
    write_case(scene_from_dict(raw), tmp_path)
    text = (tmp_path / "system" / "blockMeshDict").read_text()
    assert "(0.16666666666666666 0.041666666666666664 1.0)" in text
    assert write_case(scene_from_dict(raw), tmp_path) == []
