"""Scene validation and case generation without running a solver."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, SCENES

from coupler.foam.case import write_case
from coupler.foam.case_info import read_case_info
from coupler.foam.fields import read_internal_field
from coupler.foam.flow_state import cell_centres, initial_velocity
from coupler.scene import SCHEMA, SceneError, load_scene, scene_from_dict
from coupler.scene_doc import REGENERATE, scene_doc
from peridynamics.scene import SOLID_KEYS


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
        ({"plate": {"interface_offset": 1.0}},
         r"\[plate\] interface_offset = 1.0: expected in \(-1, 1\)"),
        ({"plate": {"interface_offset": -1.5}}, r"\[plate\] interface_offset = -1.5"),
        ({"plate": {"interface_offset": "dx/3"}}, r"\[plate\] interface_offset = 'dx/3'"),
        ({"plate": {"base": "free"}}, r"\[plate\] base = 'free'.*'no_slip'.*'slip'"),
        ({"coupling": {"held_interior_components": "tangential"}},
         r"held_interior_components = 'tangential' needs a held interior"),
        ({"coupling": {"held_interior_components": "normal"}},
         r"\[coupling\] held_interior_components = 'normal'"),
        ({"coupling": {"held_interior_from": -1}},
         r"\[coupling\] held_interior_from = -1: expected >= 0"),
        ({"coupling": {"held_interior_from": 1}},
         (r"\[coupling\] held_interior_from = 1 needs 0 < marker_layers < held_interior_from "
          r"\(found marker_layers = 1")),
        ({"coupling": {"held_interior_from": 2, "marker_layers": 0}},
         r"held_interior_from = 2 needs .*found marker_layers = 0; marker_layers = 0 already"),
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


# -- docs ----------------------------------------------------------------------------------------
def test_scene_docs_are_made_from_the_schema():
    doc = ROOT / "docs" / "scenes.md"
    current = doc.read_text()
    assert current == scene_doc(current), f"{doc} is out of date: run {REGENERATE}"


def test_coupled_and_standalone_scenes_share_one_solid_section():
    assert SCHEMA["solid"] is SOLID_KEYS


# -- scenes built on a base ----------------------------------------------------------------------
def _differences(a, b) -> dict[str, tuple]:
    return {f"{s}.{k}": (a[s][k], b[s][k]) for s in a.values for k in a[s] if a[s][k] != b[s][k]}


@pytest.mark.parametrize(
    ("variant", "base", "keys"),
    [
        ("channel_erosion_demo.toml", "channel_erosion_reduced_si.toml", {"time.end_time"}),
        ("channel_erosion_reduced_si.toml", "channel_erosion_reduced.toml",
         {"solid.damping", "solid.damping_number", "solid.damping_scheme"}),
        ("channel_erosion_soil.toml", "channel_erosion_reduced.toml",
         {"solid.youngs_modulus", "solid.density", "solid.fracture_energy", "solid.damping",
          "solid.damping_number", "solid.damping_scheme", "solid.dynamics",
          "coupling.wall_motion"}),
        ("channel_erosion_reduced_56.toml", "channel_erosion_reduced.toml",
         {"domain.nx", "domain.ny", "domain.nz", "flow.initial_state"}),
        ("channel_erosion_law.toml", "channel_erosion_reduced.toml",
         {"plate.solid_layers", "solid.fracture_energy", "time.end_time"}),
        ("channel_erosion_law_56.toml", "channel_erosion_law.toml",
         {"domain.nx", "domain.ny", "domain.nz", "flow.initial_state", "plate.solid_layers",
          "solid.fracture_energy", "time.end_time"}),
        # the damping halved; the material as a quasi-static plate (no damping, the wall fixed)
        ("channel_erosion_law_c125.toml", "channel_erosion_law.toml",
         {"solid.damping", "solid.damping_number", "time.end_time"}),
        ("channel_erosion_law_quasi_static.toml", "channel_erosion_law_u035.toml",
         {"solid.damping", "solid.dynamics", "coupling.wall_motion"}),
        # the law's flow-speed ladder: U0 alone, the damping stated in SI so it stays the
        # material's (Phic would follow U0), each run as long as its erosion needs
        *((f"channel_erosion_law_u{u}.toml", "channel_erosion_law.toml",
           {"units.velocity", "solid.damping_number", "time.end_time"})
          for u in ("035", "040", "045", "055", "060", "070")),
        ("channel_erosion_law_56_u070.toml", "channel_erosion_law_56.toml",
         {"units.velocity", "solid.damping_number", "time.end_time"}),
        ("channel_re4500_demo.toml", "channel_re4500_reduced.toml",
         {"flow.initial", "flow.initial_state", "flow.noise_amplitude", "time.end_time",
          "time.initial_dt", "time.write_interval"}),
        # (Phic kept, its c in SI follows U0)
        ("thesis_realistic.toml", "thesis.toml",
         {"units.velocity", "solid.youngs_modulus", "solid.fracture_energy", "solid.damping"}),
    ],
)
def test_a_shipped_variant_differs_from_its_base_in_the_keys_its_comments_name(variant, base,
                                                                                keys):
    got = _differences(load_scene(SCENES / variant), load_scene(SCENES / base))
    assert set(got) == keys | {"scene.name", "scene.description"}


def test_the_ladder_keeps_the_law_scene_s_material_in_si():
    base = load_scene(SCENES / "channel_erosion_law.toml")["solid"]
    for path in sorted(SCENES.glob("channel_erosion_law_*u0*.toml")):
        scene = load_scene(path)
        assert scene["solid"]["damping"] == pytest.approx(base["damping"], rel=1e-12), path
        assert f"U0 = {scene['units']['velocity']:.2f} m/s" in path.read_text(), path


def test_the_demo_is_the_reduced_erosion_scene_run_shorter():
    demo = load_scene(SCENES / "channel_erosion_demo.toml")
    assert (demo["time"]["end_time"], demo["coupling"]["spinup_windows"]) == (7.6, 50)
    # the base's, see its comments: the thesis's lattice and G0, 4-step windows, the ramp
    assert (demo["plate"]["solid_layers"], demo["solid"]["fracture_energy"]) == (12, 1.32e-3)
    assert (demo["coupling"]["window_steps"], demo["coupling"]["load_ramp_windows"]) == (4, 115)
    assert "base" not in demo.raw  # the merged scene, as `erosim similar` writes it out


def test_the_thesis_material_scenes_read_the_damping_as_phic_and_the_demo_in_si():
    # Phic = c L0 / (rho_s U0) = 1000 at L0 = 0.1 m, U0 = 0.5 m/s, rho_s = 5000: c = 2.5e7 SI;
    # Table 4.2's U0 = 50 m/s keeps the group: c = 2.5e9. The demo's base states c = 1000 SI.
    for name, c, number, scheme in (
            ("channel_erosion_reduced.toml", 2.5e7, 1000.0, "split"),
            ("channel_erosion_reduced_56.toml", 2.5e7, 1000.0, "split"),
            ("thesis.toml", 2.5e7, 1000.0, "split"),
            ("thesis_realistic.toml", 2.5e9, 1000.0, "split"),
            ("channel_erosion_reduced_si.toml", 1000.0, None, "explicit"),
            ("channel_erosion_demo.toml", 1000.0, None, "explicit")):
        solid = load_scene(SCENES / name)["solid"]
        assert solid["damping"] == pytest.approx(c, rel=1e-12), name
        assert (solid["damping_number"], solid["damping_scheme"]) == (number, scheme), name


def test_the_soil_scene_is_quasi_static_one_way_with_the_strength_its_comments_state():
    from coupler.coupling.plate import plate_from_scene
    from peridynamics.stability import critical_time_step, lattice_max_frequency

    scene = load_scene(SCENES / "channel_erosion_soil.toml")
    assert (scene["solid"]["dynamics"], scene["coupling"]["wall_motion"]) == ("quasi-static",
                                                                           "fixed")
    material = plate_from_scene(scene).material
    # tau* = E s0 / 3 (thesis 5.8) = 2 Pa; the inertial step its comments quote, 2.35e-5 s
    assert 5e6 * material.critical_stretch / 3 == pytest.approx(2.0, rel=1e-3)
    step = critical_time_step(lattice_max_frequency(material), "verlet", 0.0)
    assert step == pytest.approx(2.35e-5, rel=2e-3)


def test_the_damping_is_stated_one_way_a_file_and_its_base_may_differ(tmp_path, monkeypatch):
    units = "[units]\nlength = 0.1\nvelocity = 0.5\nfluid_density = 1000.0\n"
    both = _write(tmp_path / "both.toml", units + "[solid]\ndensity = 5000.0\ndamping = 1000.0\n"
                                                  "damping_number = 30.0\n")
    with pytest.raises(SceneError, match=r"both\.toml: \[solid\] damping = 1000\.0 and "
                                         r"damping_number = 30\.0 both given"):
        load_scene(both)
    _write(tmp_path / "base.toml", units + "[solid]\ndensity = 5000.0\ndamping_number = 30.0\n")
    child = _write(tmp_path / "sub" / "child.toml", 'base = "../base.toml"\n[solid]\n'
                                                    "damping = 1000.0\n")
    monkeypatch.chdir(tmp_path)
    # the file's own c wins over its base's Phic, whether the file is named relative or not
    for path in (child, Path("sub/child.toml"), Path("sub/../sub/child.toml")):
        solid = load_scene(path)["solid"]
        assert (solid["damping"], solid["damping_number"]) == (1000.0, None), path
    solid = load_scene(tmp_path / "base.toml")["solid"]
    assert solid["damping"] == pytest.approx(30.0 * 5000.0 * 0.5 / 0.1, rel=1e-12)


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_a_base_is_merged_key_by_key_and_the_digest_is_the_merged_scenes(tmp_path):
    _write(tmp_path / "a.toml", "[time]\nend_time = 5.0\nmax_dt = 0.02\n[flow]\n"
                                "reynolds_bulk = 50.0\n")
    _write(tmp_path / "b.toml", 'base = "a.toml"\n[time]\nend_time = 6.0\n')
    child = _write(tmp_path / "c.toml", 'base = "b.toml"\n[flow]\ninitial = "laminar"\n')
    flat = _write(tmp_path / "flat.toml", "[time]\nend_time = 6.0\nmax_dt = 0.02\n[flow]\n"
                                          'reynolds_bulk = 50.0\ninitial = "laminar"\n')
    merged = load_scene(child)
    assert merged.values == load_scene(flat).values
    assert merged.digest() == load_scene(flat).digest()
    assert scene_from_dict({"base": "b.toml"}, source=child).values["time"]["end_time"] == 6.0


def test_a_cycle_of_bases_is_refused_naming_the_files(tmp_path):
    _write(tmp_path / "a.toml", 'base = "b.toml"\n')
    _write(tmp_path / "b.toml", 'base = "a.toml"\n')
    with pytest.raises(SceneError, match=r"b\.toml: base = 'a\.toml': a cycle of bases: "
                                         r"a\.toml -> b\.toml -> a\.toml"):
        load_scene(tmp_path / "a.toml")


def test_a_missing_base_is_refused_naming_the_file(tmp_path):
    scene = _write(tmp_path / "a.toml", 'base = "gone.toml"\n')
    with pytest.raises(SceneError, match=r"a\.toml: base = 'gone\.toml': expected an existing "
                                         r"scene file; there is no file .*gone\.toml"):
        load_scene(scene)
    with pytest.raises(SceneError, match=r"base = 3: expected the path of a scene file"):
        load_scene(_write(tmp_path / "b.toml", "base = 3\n"))


def test_an_error_in_a_base_names_the_file_that_set_the_key(tmp_path):
    _write(tmp_path / "base.toml", "[time]\nmax_courant = 2.0\n")
    child = _write(tmp_path / "child.toml", 'base = "base.toml"\n')
    with pytest.raises(SceneError, match=r"base\.toml: \[time\] max_courant = 2\.0: expected "
                                         r"in \(0, 1\]"):
        load_scene(child)


def test_a_base_in_another_folder_keeps_its_paths_relative_to_itself(tmp_path):
    state = _write(tmp_path / "states" / "s.npz", "")
    _write(tmp_path / "scenes" / "base.toml",
           '[flow]\ninitial = "state"\ninitial_state = "../states/s.npz"\n')
    child = _write(tmp_path / "mine" / "deeper" / "child.toml",
                   'base = "../../scenes/base.toml"\n')
    scene = load_scene(child)
    assert scene.resolve(scene["flow"]["initial_state"]).resolve() == state.resolve()


# -- scheme names --------------------------------------------------------------------------------
@pytest.mark.parametrize(("old", "new"), [("serial", "serial-explicit"),
                                          ("parallel", "parallel-explicit")])
def test_old_scheme_names_load_as_the_new_ones_with_one_notice(tmp_path, capsys, old, new):
    scene = _write(tmp_path / "s.toml", f'[coupling]\nscheme = "{old}"\n')
    assert load_scene(scene)["coupling"]["scheme"] == new
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1
    assert "s.toml" in err[0] and f"scheme = '{old}'" in err[0] and f"'{new}'" in err[0]
    assert scene_from_dict({"coupling": {"scheme": new}})["coupling"]["scheme"] == new
    assert capsys.readouterr().err == ""


def test_an_unknown_scheme_is_refused_with_the_names_that_load(tmp_path):
    scene = _write(tmp_path / "s.toml", '[coupling]\nscheme = "implicit"\n')
    with pytest.raises(SceneError, match=r"s\.toml: \[coupling\] scheme = 'implicit': expected "
                                         r"'serial-explicit' or 'parallel-explicit' \(old names: "
                                         r"'serial', 'parallel'\)"):
        load_scene(scene)


# -- the solid section in a coupled scene --------------------------------------------------------
@pytest.mark.parametrize(
    ("solid", "pattern"),
    [
        ({"dimension": "plane_stress"}, (r"\[solid\] dimension = 'plane_stress': expected '3d' or "
                                        r"'plane_strain' in a coupled scene")),
        ({"anchored_layers": 0}, r"\[solid\] anchored_layers = 0: expected >= 1 in a coupled"),
        ({"calibration": "exact"}, (r"\[solid\] calibration = 'exact': expected 'continuum' or "
                                   r"'lattice'")),
    ],
)
def test_a_coupled_scene_refuses_what_its_plate_cannot_be(tmp_path, solid, pattern):
    body = "".join(f"{k} = {v!r}\n".replace("'", '"') for k, v in solid.items())
    scene = _write(tmp_path / "plate.toml", f"[solid]\n{body}")
    with pytest.raises(SceneError, match=r"plate\.toml: " + pattern):
        load_scene(scene)


def test_the_law_scenes_put_the_plate_on_the_fluid_s_lattice_at_one_strength():
    # one particle per fluid cell at 40 and 56 cells per height, and the one critical stretch
    # their comments state (s0 = 0.0332, tau* = E s0 / 3 = 0.55 Pa) at both horizons
    from coupler.coupling.plate import plate_from_scene

    for name, cells in (("channel_erosion_law.toml", 40), ("channel_erosion_law_56.toml", 56)):
        scene = load_scene(SCENES / name)
        material = plate_from_scene(scene).material
        assert material.spacing == pytest.approx(scene["units"]["length"] / cells, rel=1e-12)
        assert material.critical_stretch == pytest.approx(0.0332, rel=2e-3), name
        assert 50.0 * material.critical_stretch / 3 == pytest.approx(0.553, rel=2e-3), name


@pytest.mark.parametrize("grid", ["", "_56"])
def test_the_shipped_wall_pair_is_what_erosim_wall_derives_from_the_coupled_scenes(tmp_path,
                                                                                  grid):
    # erosim wall --reference body-fitted on the law's scene (40 and 56 cells per height) runs
    # the shipped pair's two channels: the same box, grid, fluid, plate forcing and start
    from coupler.immersed_wall.pair import pair_scenes

    law = load_scene(SCENES / f"channel_erosion_law{grid}.toml")
    plates, fitted = pair_scenes(law, 700.0, 10.0, tmp_path / "fluid.npz")
    shipped = {"plates": load_scene(SCENES / f"channel_re4500_two_plates_as_coupled{grid}.toml"),
               "fitted": load_scene(SCENES / f"channel_re4500_plate_box{grid}.toml")}
    for derived, name in ((plates, "plates"), (fitted, "fitted")):
        assert derived["domain"] == shipped[name]["domain"], name
        assert derived["flow"]["reynolds_bulk"] == shipped[name]["flow"]["reynolds_bulk"]
        for key in ("max_courant", "max_dt", "initial_dt"):
            assert derived["time"][key] == shipped[name]["time"][key], key
    keys = ("enabled", "height", "walls", "forcing", "iterations", "predictor",
            "initial_guess", "markers", "interface_offset", "base")
    assert {k: plates["plate"][k] for k in keys} == \
        {k: shipped["plates"]["plate"][k] for k in keys}
    assert not fitted["plate"]["enabled"] and plates["plate"]["forcing"] == "as_coupled"
    for key in ("marker_layers", "held_interior_from", "held_interior_components"):
        assert plates["coupling"][key] == law["coupling"][key] == \
            shipped["plates"]["coupling"][key]
    with np.load(tmp_path / "fluid.npz") as cut, \
            np.load(shipped["fitted"].resolve(shipped["fitted"]["flow"]["initial_state"])) as ref:
        assert np.array_equal(cut["U"], ref["U"]) and np.array_equal(cut["p"], ref["p"])
    with pytest.raises(SceneError, match="needs a plate"):
        pair_scenes(fitted, 10.0, 1.0, tmp_path / "x.npz")
    with pytest.raises(SceneError, match="derived from a scene with its plate on the bottom"):
        pair_scenes(plates, 10.0, 1.0, tmp_path / "x.npz")


def test_the_wall_reference_pair_holds_one_fluid():
    # benchmarks/wall_reference.py compares their G's: the same box, fluid height, grid, bulk
    # Re and start; the immersed pair's plates are the reduced scenes' (height and forcing)
    fitted = load_scene(SCENES / "channel_re4500_plate_box.toml")
    plates = load_scene(SCENES / "channel_re4500_two_plates.toml")
    reduced = load_scene(SCENES / "channel_erosion_reduced.toml")
    h_p = plates["plate"]["height"]
    assert not fitted["plate"]["enabled"] and plates["plate"]["walls"] == "both"
    assert plates["domain"]["lz"] - 2 * h_p == pytest.approx(fitted["domain"]["lz"])
    assert plates.cell_size == pytest.approx(fitted.cell_size)
    for key in ("lx", "ly", "nx", "ny"):
        assert plates["domain"][key] == fitted["domain"][key] == reduced["domain"][key]
    assert (h_p, plates["plate"]["iterations"]) == (reduced["plate"]["height"],
                                                   reduced["plate"]["iterations"])
    assert plates["flow"] == fitted["flow"]
