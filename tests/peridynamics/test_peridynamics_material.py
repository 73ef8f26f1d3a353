"""PMB material: calibration formulas, lattice-sum ratios, input validation."""

import math

import numpy as np
import pytest

from peridynamics.material import PMBMaterial, lattice_energy_ratios


def _independent_lattice_sums(m: float, dim: str) -> tuple[float, float]:
    """Bulk and fracture lattice/continuum ratios by plain loops over the lattice (with beta 4.2).

    Written separately from ``material.lattice_energy_ratios``: loops, explicit beta.
    """
    r_max = m + 0.5
    k = int(r_max)
    zs = range(-k, k + 1) if dim == "3d" else (0,)
    bulk_sum = 0.0  # sum beta |n|
    frac_sum = 0.0  # sum over n_normal > 0 of n_normal |n| beta
    for a in range(-k, k + 1):
        for b in range(-k, k + 1):
            for c in zs:
                r = math.sqrt(a * a + b * b + c * c)
                if r == 0 or r >= r_max:
                    continue
                if r <= m - 0.5:
                    beta = 1.0
                else:
                    beta = m + 0.5 - r
                bulk_sum += beta * r
                normal = c if dim == "3d" else b
                if normal > 0:
                    frac_sum += normal * r * beta
    if dim == "3d":
        # W = c0 s^2 dx^4 bulk_sum / 4 against pi c0 s^2 delta^4 / 4 (3.7);
        # G = c0 s0^2 dx^5 frac_sum / 2 against pi c0 s0^2 delta^5 / 10 (3.9)
        return bulk_sum / (math.pi * m**4), 5.0 * frac_sum / (math.pi * m**5)
    # 2D: W = c0 h s^2 dx^3 bulk_sum / 4 against pi c0 h s^2 delta^3 / 6;
    #     G = c0 s0^2 h dx^4 frac_sum / 2 against c0 s0^2 h delta^4 / 4
    return 1.5 * bulk_sum / (math.pi * m**3), 2.0 * frac_sum / m**4


@pytest.mark.parametrize(
    "m, bulk_expected, fracture_expected",
    # the figures from an independent lattice sum, given to two decimals
    [(2, 1.13, 1.15), (3, 1.06, 1.07), (4, 1.03, 1.03)],
)
def test_lattice_over_continuum_ratios_match_the_independent_lattice_sum(
    m, bulk_expected, fracture_expected
):
    bulk, fracture = lattice_energy_ratios(m, "3d")
    ref_bulk, ref_fracture = _independent_lattice_sums(m, "3d")
    # same sums in a different order: round-off
    assert bulk == pytest.approx(ref_bulk, rel=1e-12)
    assert fracture == pytest.approx(ref_fracture, rel=1e-12)
    # the issue quotes two decimals: half a unit of the last digit
    assert bulk == pytest.approx(bulk_expected, abs=0.005)
    assert fracture == pytest.approx(fracture_expected, abs=0.005)


@pytest.mark.parametrize("m", [2, 3, 4])
def test_2d_lattice_ratios_match_the_independent_lattice_sum(m):
    for dim in ("plane_stress", "plane_strain"):
        bulk, fracture = lattice_energy_ratios(m, dim)
        ref = _independent_lattice_sums(m, dim)
        assert (bulk, fracture) == pytest.approx(ref, rel=1e-12)  # round-off


def test_continuum_calibration_is_the_thesis_formulas():
    E, rho, G0, dx, m = 50.0, 5000.0, 1.32e-3, 1.04e-3, 2.0
    d = m * dx
    k = E / (3 * (1 - 2 * 0.25))
    mat = PMBMaterial(E, rho, G0, dx, m, calibration="continuum")
    assert mat.micromodulus == pytest.approx(18 * k / (math.pi * d**4), rel=1e-14)  # 3.8
    assert mat.micromodulus == pytest.approx(12 * E / (math.pi * d**4), rel=1e-14)  # 3.12
    assert mat.critical_stretch == pytest.approx(math.sqrt(5 * G0 / (9 * k * d)), rel=1e-14)
    h = 2e-3
    ps = PMBMaterial(E, rho, G0, dx, m, "plane_stress", h, "continuum")
    pe = PMBMaterial(E, rho, G0, dx, m, "plane_strain", h, "continuum")
    assert ps.micromodulus == pytest.approx(9 * E / (math.pi * h * d**3), rel=1e-14)
    assert pe.micromodulus == pytest.approx(48 * E / (5 * math.pi * h * d**3), rel=1e-14)
    assert ps.critical_stretch == pytest.approx(math.sqrt(4 * math.pi * G0 / (9 * E * d)))
    assert pe.critical_stretch == pytest.approx(math.sqrt(5 * math.pi * G0 / (12 * E * d)))
    assert (mat.poisson_ratio, ps.poisson_ratio, pe.poisson_ratio) == (0.25, 1 / 3, 0.25)


def test_lattice_calibration_rescales_by_the_lattice_ratios():
    cont = PMBMaterial(50.0, 5000.0, 1.32e-3, 1.04e-3, 2.0, calibration="continuum")
    lat = PMBMaterial(50.0, 5000.0, 1.32e-3, 1.04e-3, 2.0, calibration="lattice")
    bulk, fracture = lat.lattice_ratios
    assert lat.micromodulus * bulk == pytest.approx(cont.micromodulus, rel=1e-14)
    # G ~ c0 s0^2: the lattice product over the continuum one is 1 / fracture ratio
    ratio = (
        lat.micromodulus * lat.critical_stretch**2 / (cont.micromodulus * cont.critical_stretch**2)
    )
    assert ratio * fracture == pytest.approx(1.0, rel=1e-14)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"youngs_modulus": -1.0}, "youngs_modulus"),
        ({"density": 0.0}, "density"),
        ({"fracture_energy": float("nan")}, "fracture_energy"),
        ({"spacing": "abc"}, "spacing"),
        ({"horizon_ratio": 0.5}, "horizon_ratio"),
        ({"dimension": "2d"}, "dimension"),
        ({"calibration": "exact"}, "calibration"),
        ({"dimension": "plane_stress", "thickness": -1.0}, "thickness"),
    ],
)
def test_invalid_material_inputs_name_the_parameter(kwargs, name):
    args = {"youngs_modulus": 50.0, "density": 5000.0, "fracture_energy": 1e-3, "spacing": 1e-3}
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        PMBMaterial(**args)


def test_offsets_have_beta_of_equation_4_2():
    from peridynamics.material import lattice_offsets, partial_volume_factor

    n = lattice_offsets(2.0, "3d")
    assert len(n) == 80  # |n|^2 in {1..6}: 6 + 12 + 8 + 6 + 24 + 24 lattice neighbours
    r = np.sqrt((n * n).sum(axis=1))
    beta = partial_volume_factor(r, 2.0, 1.0)
    assert beta[r <= 1.5].min() == 1.0
    assert beta[np.isclose(r, 2.0)] == pytest.approx(0.5)  # (delta + dx/2 - 2 dx) / dx
