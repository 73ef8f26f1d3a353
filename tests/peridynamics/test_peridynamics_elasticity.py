"""Elastic response: strain energy under isotropic stretch, Poisson ratio, plate shear; 3D and 2D.

Homogeneous deformations are applied to a block and read at its centre particle, whose family
is complete: it sees exactly what every particle of a periodic block would see.
"""


import numpy as np
import pytest

from peridynamics import elastic_constants as constants
from peridynamics.cases import relax_shear_plate, shear_chain_displacement, thesis_material

STRETCH = 1e-4  # far below s0 (about 3e-3 for the thesis material at m = 2)


@pytest.mark.parametrize("dimension", ["3d", "plane_stress", "plane_strain"])
def test_isotropic_stretch_energy_matches_lattice_sum_and_9ks2_over_2(dimension):
    for calibration in ("lattice", "continuum"):
        mat = thesis_material(2, dimension, calibration)
        w = constants.isotropic_stretch_energy(mat, STRETCH)
        # round-off: the stretch |y|/|xi| - 1 carries ~1e-16/s relative error, s = 1e-4
        assert w == pytest.approx(constants.lattice_sum_energy(mat, STRETCH), rel=1e-9)
        ratio = w / constants.continuum_energy(mat, STRETCH)
        if calibration == "lattice":
            assert ratio == pytest.approx(1.0, abs=0.01)  # the 1 %
        else:
            assert ratio == pytest.approx(mat.lattice_ratios[0], rel=1e-9)  # 1.13 at m = 2


@pytest.mark.parametrize("dimension, m", [("3d", 2), ("3d", 4), ("plane_stress", 2)])
def test_uniaxial_stretch_gives_the_pmb_poisson_ratio(dimension, m):
    """Lateral strain that minimises W at a fixed axial stretch (zero lateral stress)."""
    mat = thesis_material(m, dimension)
    ex = STRETCH
    lateral = [1, 2] if dimension == "3d" else [1]

    def w(el):
        strain = np.zeros((3, 3))
        strain[0, 0] = ex
        for a in lateral:
            strain[a, a] = el
        return constants.energy_density_of_strain(mat, strain)

    h = 0.3 * ex
    w0, wp, wm = w(0.0), w(h), w(-h)
    el = -h * (wp - wm) / (2.0 * (wp - 2.0 * w0 + wm))  # vertex of the parabola
    nu = -el / ex
    # geometric nonlinearity is O(stretch) = 1e-4 relative
    assert nu == pytest.approx(constants.lattice_poisson_ratio(mat), rel=1e-3)
    # the continuum PMB value: 1/4 (3D), 1/3 in-plane (2D); the cubic lattice with beta at m = 2
    # gives 0.235 (3D) and 0.309 (2D), converging with m (0.2497 at m = 4)
    target = 0.25 if dimension == "3d" else 1.0 / 3.0
    assert nu == pytest.approx(target, abs=0.03 if m == 2 else 0.002)


def _layer_displacements(solid):
    k = solid.body.lattice_index[:, solid.body.thickness_axis]
    return np.array([solid.displacement[k == z, 0].mean() for z in range(int(k.max()) + 1)])


TAU = 0.01  # Pa: a small traction (shear strain tau / G = 5e-4), the response is linear

# The 5 % configurations (measured table in peridynamics/README.md, `python -m peridynamics.cases`):
# 3D m = 3 on 24 free layers gives +3.6 % (C44 = 0.989 G, surface layers +2.4 %); in 2D m = 3
# stays above +4.4 % up to 96 layers (C44 = 0.963 G), m = 4 on 48 layers gives +3.9 %
# (C44 = 0.991 G, surface layers +3 %).
SHEAR_5_PERCENT = {"3d": (3, 24), "plane_stress": (4, 48), "plane_strain": (4, 48)}


@pytest.mark.parametrize("dimension", ["3d", "plane_stress", "plane_strain"])
def test_shear_plate_reaches_tau_h_over_g_within_5_percent(dimension):
    """Free layers on 2 anchored ones, traction tau on the top layer, dynamic relaxation.

    Measured: u_top / (tau h / G) = 1.0359 (3D, m = 3, 24 layers), 1.0389 (2D, m = 4, 48 layers)
    with the lattice calibration; with the continuum one 0.9752 and 1.0258, i.e. the lattice
    figure divided by the lattice-sum bulk ratio (1.0622, 1.0128): the continuum c0 is that
    much stiffer in bulk, which outweighs the softer C44 and surface layers in 3D (-2.5 %) and
    offsets part of them in 2D (+2.6 %).
    """
    m, layers = SHEAR_5_PERCENT[dimension]
    result = {}
    for calibration in ("lattice", "continuum"):
        mat = thesis_material(m, dimension, calibration)
        u_top, solid = relax_shear_plate(mat, TAU, layers, tolerance=1e-9)
        # the relaxed solver against the exact static solution of the linearised layered
        # lattice: the difference is the geometric nonlinearity, second order in the shear
        # strain gamma = tau / G (measured 0.1 gamma^2, scaling as tau^2; the relaxation
        # residual is below 1e-9)
        chain = shear_chain_displacement(mat, TAU, layers)
        gamma = TAU / mat.shear_modulus
        assert _layer_displacements(solid) == pytest.approx(chain, rel=gamma**2, abs=0.0)
        result[calibration] = u_top / (TAU * layers * mat.spacing / mat.shear_modulus)
    assert abs(result["lattice"] - 1.0) < 0.05  # the 5 %
    # the continuum c0 is the lattice one times the lattice-sum bulk ratio and the response is
    # linear: u scales by its inverse (to the gamma^2 nonlinearity above)
    bulk = thesis_material(m, dimension).lattice_ratios[0]
    assert result["continuum"] == pytest.approx(result["lattice"] / bulk, rel=gamma**2)


@pytest.mark.parametrize("dimension", ["3d", "plane_stress", "plane_strain"])
def test_shear_plate_at_m2_follows_thelattice_shear_modulus(dimension):
    """The thesis's m = 2 on its plate (12 free layers on 2 anchored ones) misses 5 %.

    Measured: u_top / (tau h / G) = 1.0605 (3D), 1.0713 (2D) with the lattice calibration;
    0.9394 (3D), 0.9767 (2D) with the continuum one. The lattice calibration matches the bulk
    modulus, but the m = 2 cubic lattice has its own shear modulus C44 = 0.951 G (3D), 0.944 G
    (2D) (lattice sum; C11 / C12 = 3.26 instead of 3), so the bulk of the plate already shears
    5.1 % (5.9 %) more than tau h / G; the top layer, with half a family, adds 0.9 % (1.2 %).
    The continuum calibration is 12.9 % (9.7 %) stiffer in bulk: -6.1 % (-2.3 %).
    """
    layers = 12
    result = {}
    for calibration in ("lattice", "continuum"):
        mat = thesis_material(2, dimension, calibration)
        u_top, solid = relax_shear_plate(mat, TAU, layers, tolerance=1e-9)
        h = layers * mat.spacing
        c44 = constants.lattice_shear_modulus(mat)
        gamma = TAU / mat.shear_modulus
        # the prediction tau h / C44 with the surface-layer correction: the exact static
        # solution of the linearised layered lattice; they differ by the geometric
        # nonlinearity, second order in gamma (measured 0.2 gamma^2, scaling as tau^2)
        chain = shear_chain_displacement(mat, TAU, layers)
        u = _layer_displacements(solid)
        assert u == pytest.approx(chain, rel=gamma**2, abs=0.0)
        # the interior shears with the lattice's own C44 (lattice sum): the slope between
        # layers 4 and 10 (full families) matches tau / C44 up to the decaying boundary modes
        # of the chain (9e-7 in 3D, 2.6e-6 in 2D, from the chain solution; 1e-5 is 4x the larger)
        slope = (u[10] - u[4]) / (6 * mat.spacing)
        assert slope == pytest.approx(TAU / c44, rel=1e-5)
        # the incomplete family of the top layer makes the plate softer than tau h / C44
        assert u_top > TAU * h / c44
        result[calibration] = u_top / (TAU * h / mat.shear_modulus)
    # the lattice's C44 alone is more than 5 % soft at m = 2 in 3D and 2D: the 5 % is
    # out of reach on this lattice (it is met at m = 3 / 4 above)
    lattice = thesis_material(2, dimension, "lattice")
    assert lattice.shear_modulus / constants.lattice_shear_modulus(lattice) > 1.05
    # continuum c0 = lattice c0 x bulk ratio (1.129 in 3D, 1.097 in 2D), linear response: the
    # continuum plate is stiffer by exactly that ratio, which outweighs the soft C44 and surface
    bulk = lattice.lattice_ratios[0]
    assert result["continuum"] == pytest.approx(result["lattice"] / bulk, rel=gamma**2)
    assert result["continuum"] < 1.0 < result["lattice"]
