"""The immersed walls against the body-fitted ones through G (coupler.immersed_wall.gradient),
with the real pimpleFoam: laminar channels of one fluid height, where G is known."""

from __future__ import annotations

import json

import numpy as np
import pytest

from coupler.channel.errors import StatsError
from coupler.foam.case import write_case
from coupler.foam.case_info import case_scene
from coupler.foam.run import run_case
from coupler.immersed_wall.gradient import gradient_ratio, gradient_statistics, interior_layers
from coupler.immersed_wall.pair import check_wall_pair
from coupler.scene import SceneError, scene_from_dict

pytestmark = pytest.mark.openfoam

RE = 20.0
H_P = 0.125


def laminar(name: str, lz: float, nz: int, **plate) -> dict:
    return {"scene": {"name": name},
            "domain": {"lx": 0.25, "ly": 0.125, "lz": lz, "nx": 8, "ny": 4, "nz": nz},
            "flow": {"reynolds_bulk": RE, "initial": "laminar"},
            # the viscous decay time h^2 / (pi^2 nu) = 2: t = 30 leaves e^-15 of the start
            "time": {"end_time": 30.0, "max_courant": 0.9, "max_dt": 0.05,
                     "write_interval": 5.0},
            "plate": plate}


def test_g_compares_two_immersed_walls_with_the_body_fitted_ones(tmp_path):
    # erosim wall --reference body-fitted on a laminar plate scene (fluid height 1 over the
    # plate, 32 cells in it): the two runs of its fluid, between two such plates and between
    # body-fitted walls. The body-fitted channel's G is plane Poiseuille flow's 12 nu U_b / h^2.
    # Between the two plates the flow is Poiseuille flow between their effective walls z_w and
    # lz - z_w (tests/openfoam_case/test_ibm_plate.py), with the bulk velocity held over the cells between
    # the plates: G = 2 nu / <(z - z_w)(lz - z_w - z)> over those cells. The ratio of the two
    # G's is that of the walls' stresses, and in steady flow G's error vanishes.
    scene = scene_from_dict(laminar("one-plate", 1.125, 36, enabled=True, height=H_P,
                                    iterations=16, initial_guess="previous"))
    pair = check_wall_pair(scene, tmp_path, 30.0, 20.0, 5.0, 1, say=lambda line: None)
    assert json.loads((tmp_path / "wall.json").read_text())["ratio"] == pair["ratio"]
    both = case_scene(tmp_path / "two_plates")
    assert (both["domain"]["lz"], both["domain"]["nz"], both["plate"]["walls"]) == \
        (1.25, 40, "both")
    fitted = case_scene(tmp_path / "body_fitted")
    assert (fitted["domain"]["lz"], fitted["domain"]["nz"], fitted["plate"]["enabled"]) == \
        (1.0, 32, False)
    nu = 1.0 / RE
    rigid = gradient_statistics(tmp_path / "body_fitted", 20.0)
    assert rigid["fluid_height"] == pytest.approx(1.0)
    assert rigid["mean"] == pytest.approx(12 * nu, rel=3e-3)  # 0.2 % low: the wall's cell
    assert rigid["relative_error"] < 1e-6 and rigid["span"][1] == pytest.approx(30.0)
    out = gradient_ratio(tmp_path / "two_plates", tmp_path / "body_fitted", 20.0)
    assert out["immersed"]["fluid_height"] == pytest.approx(1.0)
    assert out["ratio"] == pytest.approx(out["immersed"]["mean"] / rigid["mean"], rel=1e-12)
    assert out["standard_error"] < 1e-6
    # the effective walls measured in tests/openfoam_case/test_ibm_plate.py: -0.033 dx from the top marker
    # layers (dx = 1/32); G between them, the bulk velocity held over the 32 cells
    dx = both.cell_size
    z_w = H_P - dx / 2 - 0.033 * dx
    z = H_P + (np.arange(32) + 0.5) * dx
    expected = 2 * nu / np.mean((z - z_w) * (1.25 - z_w - z))
    print(f"G ratio {out['ratio']:.6f}; G between the plates {out['immersed']['mean']:.6f}, "
          f"from their effective walls {expected:.6f}")
    assert out["immersed"]["mean"] == pytest.approx(expected, rel=2e-3)
    # the walls' stress 9 % under the body-fitted walls': the effective walls lie half a cell
    # below the plates' faces, so the flow is wider than the held bulk velocity's zone
    assert out["ratio"] == pytest.approx(0.91, abs=0.005)
    # inside the plates (every layer forced): the cell layer under each face runs backwards,
    # -0.042 U_b as under the single plate of the same grid and step
    # (benchmarks/results/interface_laminar.json, 32_0_co0.9 at offset 0), and each layer
    # below carries about sqrt 3 - 2 = -0.27 times the one above (docs/physics.md, "The fluid
    # inside the plate"); steady, so without error
    inner = interior_layers(tmp_path / "two_plates", 10.0)
    u = np.array(inner["mean"])
    print("interior u per layer, from the face down:", u)
    assert inner["times"] == pytest.approx([15.0, 20.0, 25.0, 30.0]) and len(u) == 4
    assert u[0] == pytest.approx(-0.042, rel=0.1)
    assert u[1] / u[0] == pytest.approx(np.sqrt(3) - 2, abs=0.05)
    assert max(inner["standard_error"]) < 1e-6
    with pytest.raises(StatsError, match="no plate on each wall"):
        interior_layers(tmp_path / "body_fitted", 10.0)
    with pytest.raises(StatsError, match="at least 4"):
        interior_layers(tmp_path / "two_plates", 15.0)
    # a body-fitted channel of another fluid height is refused
    write_case(scene_from_dict(laminar("taller", 1.125, 36)), tmp_path / "taller")
    run_case(tmp_path / "taller", stream=None)
    with pytest.raises(StatsError, match="compare channels of one fluid height"):
        gradient_ratio(tmp_path / "two_plates", tmp_path / "taller", 20.0)
    with pytest.raises(StatsError, match="run it longer"):
        gradient_statistics(tmp_path / "body_fitted", 40.0)
    # --reference resolved needs a turbulent Re (the DNS's G): this laminar one is refused
    # before any run, with what to use instead
    with pytest.raises(SceneError, match="Re 20: .*body-fitted walls instead"):
        check_wall_pair(scene, tmp_path / "resolved", 30.0, 20.0, 5.0, 1, reference="resolved")
    assert not (tmp_path / "resolved").exists()
