"""Coupled runs whose solid lattice is finer than the fluid's cells ([plate] solid_layers): real
pimpleFoam + IBM option, the real solid process and the coupler, on the laminar shear scene.

The plate is 10 fluid cells thick (0.3125 L0) over a box of 10 cells in x (3D: 5 x 5), so 10,
20 and 24 solid layers are 1, 2 and 2.4 particles per cell (2.4: the thesis's lattice under a
40-cell channel).

The static deflection. tests/coupling/test_coupled.py checks the matching plate against tau_w h_p / G.
Two things keep a finer lattice from converging to it: the lattice's own shear modulus (the
continuum calibration at m = 2 gives the bond sums of a regular lattice 1.036 G in plane strain,
1.074 G in 3D, whatever the spacing) and the load's depth (the fluid's force on a surface
marker acts through the marker's cell, about dx / 2 below the surface, 5 % of this plate).
The coarse matching lattice meets tau_w h_p / G because its surface skin, a horizon deep with
fewer bonds, is softer by about as much; the skin thins as delta / h_p. A finer lattice is
therefore checked against tau_w (h_p - dx / 2) / G_lattice, which the deviation approaches as
the layers grow.
"""

from __future__ import annotations

import math

import h5py
import numpy as np
import pytest
from conftest import SCENES, shipped_raw

from coupler.coupling import CoupledRun
from coupler.coupling.laminar_cases import (
    FINER_PLATE_DX,
    finer_plate_scene,
    restarted_histories,
    solid_checkpoint_state,
    static_deflection,
)
from coupler.foam.case import write_case
from coupler.report.data import open_run
from coupler.scene import scene_from_dict
from peridynamics.material import lattice_offsets, partial_volume_factor

pytestmark = pytest.mark.openfoam

SCENE = SCENES / "coupled_laminar_shear.toml"
LAYERS = {1: 10, 2: 20, 2.4: 24}
DX = FINER_PLATE_DX


def lattice_shear_ratio(horizon_ratio: float, dimension: str) -> float:
    """G_lattice / G of the continuum calibration: the bond sums of x-z simple shear over the
    continuum's integral (the lattice's own shear modulus in the plate's shear plane)."""
    n = lattice_offsets(horizon_ratio, dimension).astype(float)
    r = np.sqrt((n * n).sum(axis=1))
    beta = partial_volume_factor(r, horizon_ratio, 1.0)
    normal = n[:, 2] if dimension == "3d" else n[:, 1]
    lattice = (beta * (n[:, 0] * normal / r**2) ** 2 * r).sum()
    m = horizon_ratio
    continuum = m**4 / 4 * 4 * math.pi / 15 if dimension == "3d" else math.pi * m**3 / 12
    return float(lattice / continuum)


def raw_scene(ratio: float, dimension: str = "plane_strain", **overrides) -> dict:
    # 3D: 5 x 5 cells, 12 x 12 particles at 2.4 per cell
    raw = finer_plate_scene(shipped_raw(SCENE.name), LAYERS[ratio], dimension)
    for section, values in overrides.items():
        raw.setdefault(section, {}).update(values)
    return raw


@pytest.mark.parametrize(("ratio", "dimension"), [(1, "plane_strain"), (2, "plane_strain"),
                                                  (2.4, "plane_strain"), (2.4, "3d")])
def test_a_plate_finer_than_the_fluid_reaches_the_static_shear_deflection(tmp_path, ratio,
                                                                          dimension):
    raw = raw_scene(ratio, dimension, time={"end_time": 12.0 if dimension == "3d" else 20.0})
    write_case(scene_from_dict(raw), tmp_path)
    summary = CoupledRun(tmp_path, stream=None).run()
    assert summary.ended_by == "end time"
    u_top, expected, u_before = static_deflection(tmp_path, raw)
    shear = lattice_shear_ratio(raw["solid"]["horizon_ratio"], dimension)
    model = expected * (1 - 0.5 * DX / raw["plate"]["height"]) / shear
    print(f"\n{dimension}, {LAYERS[ratio]} layers ({ratio} per cell): top displacement "
          f"{u_top:.5e} m; against tau_w h_p / G {u_top / expected - 1:+.2%}, against "
          f"tau_w (h_p - dx/2) / G_lattice (G_lattice = {shear:.3f} G) {u_top / model - 1:+.2%}")
    if ratio == 1:  # the matching plate: within 5 % of tau_w h_p / G, as tests/coupling/test_coupled.py
        assert u_top == pytest.approx(expected, rel=0.05)
    else:  # within 5 % of the fine lattice's limit (module docstring); measured in
        # docs/coupling.md
        assert u_top == pytest.approx(model, rel=0.05)
    assert u_before == pytest.approx(u_top, rel=2e-3)  # static over 20 windows
    with h5py.File(tmp_path / "history.h5") as h:
        fluid_on_plate, solid = h["windows/force_n"][:], h["windows/solid_load_n"][:]
        shape = tuple(h["static"].attrs["solid_shape"])
        spacing = float(h["static"].attrs["solid_spacing"])
    # action = reaction every window, to the round-off of the unit conversion and the
    # weights' sums; the plate-mean normal load is removed (remove_mean_normal_load)
    scale = np.abs(fluid_on_plate).max()
    np.testing.assert_allclose(solid[:, :2], fluid_on_plate[:, :2], rtol=1e-12,
                               atol=1e-12 * scale)
    np.testing.assert_allclose(solid[:, 2], 0.0, atol=1e-12 * scale)
    p = LAYERS[ratio]  # 10 cells in x are p solid spacings (3D: 5 x 5 cells, p / 2 x p / 2)
    assert shape == ((p,) if dimension == "plane_strain" else (p // 2, p // 2)) + (p + 2,)
    assert spacing == pytest.approx(raw["plate"]["height"] / p, rel=1e-12)
    run = open_run(tmp_path)  # the report's lattice is the solid's
    try:
        assert run.lattice[3] == ((p, 1) if dimension == "plane_strain" else (p // 2, p // 2)) \
            + (p + 2,)
        assert run.spacing_l0 == pytest.approx(spacing, rel=1e-12)
    finally:
        run.close()


def test_a_restarted_nonmatching_run_equals_the_uninterrupted_run(tmp_path):
    raw = raw_scene(2.4, time={"end_time": 3.0}, coupling={"checkpoint_every": 5})
    straight, resumed, checkpoint, h1, h2 = restarted_histories(raw, tmp_path)
    assert checkpoint == 10
    assert h2["windows/index"].tolist() == list(range(20))
    d1, d2 = h1["surface_displacement"], h2["surface_displacement"]
    f1, f2 = h1["windows/force"], h2["windows/force"]
    # the solid state the restart starts from is the uninterrupted run's, bit for bit
    s1, s2 = (solid_checkpoint_state(case, 10) for case in (straight, resumed))
    assert set(s1) == set(s2)
    for name in s1:
        np.testing.assert_array_equal(s1[name], s2[name], name)
    # the same run, bit for bit, before the checkpoint and after it (as the matching plate)
    np.testing.assert_array_equal(d2, d1)
    np.testing.assert_array_equal(f2, f1)
    assert np.abs(d1[10:]).max() > 0
