"""Where the momentum of a laminar immersed-boundary plate goes, with the real pimpleFoam.

A rigid plate of 6 cell layers (h_p = 0.1875, 32 cells per channel height) under laminar
channel flow at Re 20, steady. The box's x-momentum balance G V_fluid = F_plate + (tau_top +
tau_bottom) A with OpenFOAM's own wall shear stresses (coupler.immersed_wall.budget), the velocity in
the plate's cell layers, and the interface offset that puts the effective wall on the plate's
top face, with the solver's momentum solve started from the previous U (``[plate]
initial_guess = "previous"``). Five runs of about 15 s each: the plate forcing its top layer only (as a coupled
plate at rest, ``[coupling] marker_layers = 1``), forcing every layer (the rigid plate of a
scene), the top layer with ``[plate] interface_offset = -0.5``, and the top layer with the
interior held from two layers below it (``[coupling] held_interior_from = 2``) at that offset,
and the top layer at that offset over a slip bottom wall (``[plate] base = "slip"``).
"""

from __future__ import annotations

import numpy as np
import pytest

from coupler.exchange.protocol import HOLDS_ALL, HOLDS_TANGENTIAL
from coupler.foam.fields import read_internal_field
from coupler.foam.records import read_ibm_base_drag
from coupler.foam.times import time_directories
from coupler.immersed_wall.budget import (
    marker_layer_forces,
    momentum_balance,
    plate_layers,
    plate_stress_ratio,
    wall_shear_stresses,
)
from coupler.immersed_wall.budget_plate import (
    DX,
    H_P,
    LAYERS,
    LZ,
    RE,
    interior_from_top,
    layer_force_shares,
    run_forcing,
)

pytestmark = pytest.mark.openfoam

#: the Roma kernel's alternation below a forced layer: the root of 1/6 + 2/3 r + 1/6 r^2 = 0
#: (interpolated velocity zero at every marker layer, cells one dx apart) that decays downward
KERNEL_RATIO = np.sqrt(3.0) - 2.0


def run(tmp_path_factory, name: str, layers: int | None, offset: float = 0.0,
        interior_from: int = 0, base: str = "no_slip", interior_holds: str = "all"):
    case = tmp_path_factory.mktemp(name)
    return run_forcing(case, layers, offset, interior_from, base, interior_holds), case


@pytest.fixture(scope="module")
def top_layer(tmp_path_factory):
    return run(tmp_path_factory, "ibm_top_layer", 1)


@pytest.fixture(scope="module")
def every_layer(tmp_path_factory):
    return run(tmp_path_factory, "ibm_every_layer", None)


@pytest.fixture(scope="module")
def offset_top_layer(tmp_path_factory):
    return run(tmp_path_factory, "ibm_offset", 1, -0.5)


@pytest.fixture(scope="module")
def held_interior(tmp_path_factory):
    """The top layer and every layer 2 or more below it ([coupling] held_interior_from = 2),
    with the tests' offset -0.5."""
    return run(tmp_path_factory, "ibm_held_interior", 1, -0.5, 2)


@pytest.fixture(scope="module")
def held_tangential(tmp_path_factory):
    """The same held interior holding the tangential velocity only
    ([coupling] held_interior_components = "tangential")."""
    return run(tmp_path_factory, "ibm_held_tangential", 1, -0.5, 2, interior_holds="tangential")


@pytest.fixture(scope="module")
def slip_base(tmp_path_factory):
    """The top layer at the tests' offset over a slip bottom wall ([plate] base = "slip")."""
    return run(tmp_path_factory, "ibm_slip_base", 1, -0.5, base="slip")


@pytest.mark.parametrize("runs", ["top_layer", "every_layer", "offset_top_layer",
                                  "held_interior"])
def test_momentum_balance_closes_with_openfoams_wall_stresses(runs, request):
    scene, case = request.getfixturevalue(runs)
    b = momentum_balance(case)
    print(f"{runs}: G V {b.driving:.6g} = plate {b.plate_force:.6g} + top "
          f"{b.top_stress * b.area:.6g} + bottom {b.bottom_stress * b.area:.4g}: "
          f"{b.imbalance:+.2e}; bottom wall's share {b.bottom_share:+.2%}")
    # Issue requirement: within 0.5 % in a steady laminar run (measured: 1e-10).
    assert abs(b.imbalance) < 5e-3
    # OpenFOAM's stress is the solver's: nu u_1 / (dx/2) at the first cell of each wall
    d = scene["domain"]
    ux = read_internal_field(time_directories(case)[-1][1] / "U", scene.ncells)[:, 0]
    ux = ux.reshape(d["nz"], -1)
    stress = wall_shear_stresses(case)
    assert stress["topWall"] == pytest.approx(scene.nu * ux[-1].mean() / (DX / 2), rel=1e-6)
    assert stress["bottomWall"] == pytest.approx(scene.nu * ux[0].mean() / (DX / 2), rel=1e-6)
    # the per-layer budget gives the plate's force back, layer by layer summed
    layers = plate_layers(case)
    assert -layers.force.sum() * DX * b.area == pytest.approx(b.plate_force, rel=1e-6)


@pytest.mark.parametrize("runs", ["top_layer", "every_layer"])
def test_the_stress_ratio_over_steps_is_the_balance_of_the_written_time(runs, request):
    """plate_stress_ratio, from the per-step force record and the solver log's G, against the
    last written time's balance with OpenFOAM's wall stresses: tau_top = G h - tau_plate holds
    the top wall's stress and the bottom wall's share. Steady over t = 18-20 to about 1e-4 (the
    start's error decays as e^(-t/2)); a steady series has no statistical error to speak of."""
    _scene, case = request.getfixturevalue(runs)
    b = momentum_balance(case)
    r = plate_stress_ratio(case, 18.0)
    expected = b.plate_force / ((b.top_stress + b.bottom_stress) * b.area)
    print(f"{runs}: ratio {r['ratio']:.6f} +- {r['standard_error']:.2e} over {r['steps']} steps, "
          f"balance at t = {b.time:g}: {expected:.6f}")
    assert r["window"][1] == pytest.approx(b.time)
    assert r["fluid_height"] == pytest.approx(1.0) and r["area"] == pytest.approx(b.area)
    assert r["ratio"] == pytest.approx(expected, rel=1e-3)
    assert r["tau_plate"] == pytest.approx(b.plate_stress, rel=1e-3)
    assert r["standard_error"] < 1e-3 * r["ratio"]
    # G h, the two walls' stresses together, is the balance's G times the fluid's height
    g = r["pressure_gradient"]
    assert g["g_h"] == pytest.approx(b.gradient * r["fluid_height"], rel=1e-3)
    assert g["standard_error"] < 1e-3 * g["g_h"]


@pytest.mark.parametrize("runs", ["top_layer", "slip_base"])
def test_the_option_records_the_fluids_drag_on_the_wall_under_the_plate(runs, request):
    """The option's per-step drag on its ``baseWalls`` (the bottom wall under the plate, which
    the coupler adds to the solid's load with ``[coupling] solid_load = 'lower_boundary'``) is
    OpenFOAM's own wall shear stress on that patch, and with it the record's per step lower
    boundary is the written time's: steady, so the row's drag, taken at its step's start, is
    the written field's to the decay of the start's error (about 1e-6 at t = 20); tangential,
    so its wall-normal part is 0; a slip base takes no drag."""
    _scene, case = request.getfixturevalue(runs)
    b = momentum_balance(case)
    base = read_ibm_base_drag(case)
    print(f"{runs}: base drag {base[-1, 1:]} against OpenFOAM's {b.bottom_stress * b.area:.6g}")
    assert base[-1, 0] == pytest.approx(b.time)
    assert base[-1, 1] == pytest.approx(b.bottom_stress * b.area, rel=1e-5,
                                        abs=1e-9 * b.plate_force)
    assert abs(base[-1, 2]) < 1e-9 * b.plate_force and base[-1, 3] == 0.0
    if runs == "slip_base":
        assert np.all(base[:, 1:] == 0.0)
    else:  # 0.85 % of the lower boundary's stress (the leak of the next test)
        assert base[-1, 1] > 5e-3 * b.plate_force
    lower = plate_stress_ratio(case, 18.0, with_base=True)
    assert lower["ratio"] == pytest.approx(b.lower_stress / b.top_stress, rel=1e-4)


def test_a_plate_forced_at_its_top_layer_leaks_momentum_to_the_bottom_wall(top_layer):
    _, case = top_layer
    b = momentum_balance(case)
    # the coupled default's forcing: the fluid inside the plate is dragged along and passes
    # 0.85 % of the plate's stress through to the bottom wall (measured); without tau_bottom
    # the balance would miss 0.42 % of G V, on the order of the requirement and far above the
    # balance's own error (1e-10)
    assert 5e-3 < b.bottom_share < 2e-2
    assert abs(b.imbalance - b.bottom_stress * b.area / b.driving) > 2e-3
    assert abs(b.imbalance) < 1e-6
    # The force the fluid receives (the steady layer budget) reaches two cells from the one
    # active marker layer, not the kernel's 1.5: the source A du / V couples du to its
    # neighbours through the momentum operator; three cells away it is round-off.
    layers = plate_layers(case)
    top = layers.plate_layers - 1
    f = np.abs(layers.force)
    assert min(f[top - 2], f[top + 2]) > 1e-2 * f[top]
    assert max(f[top - 3], f[top + 3]) < 1e-6 * f[top]


def test_a_plate_forced_at_every_layer_holds_its_interior(every_layer, top_layer):
    _, case = every_layer
    u = interior_from_top(case)  # from the top marker layer's cells down
    print("u / U_b from the top marker layer down:", " ".join(f"{v:+.2e}" for v in u))
    # The kernel's interpolation is zero at every marker layer, which forces the plane means
    # to alternate below the surface, each layer (sqrt 3 - 2) times the one above: the top
    # marker's cell runs backwards (-0.042 U_b here), the next forwards (measured ratio
    # -0.246), the next backwards; deeper, the multidirect iterations' residual (4.5e-4 U_b
    # after 16) sets the level, not the kernel.
    assert u[0] < -0.02 and u[1] > 0 and u[2] < 0
    assert u[1] / u[0] == pytest.approx(KERNEL_RATIO, rel=0.15)
    # Issue requirement, met from 3 cells below the top marker layer: interior at rest within
    # 1e-3 U_b (2 cells below, just outside the kernel's 1.5 cells, it is 1.9e-3 U_b).
    assert np.abs(u[3:]).max() < 1e-3
    assert abs(u[2]) < 3e-3
    # ... and the bottom wall takes almost none of the plate's stress, 6 times less than
    # with the top layer forced alone
    every, alone = momentum_balance(case), momentum_balance(top_layer[1])
    assert abs(every.bottom_share) < abs(alone.bottom_share) / 4
    u_alone = interior_from_top(top_layer[1])
    print("the top layer forced alone:", " ".join(f"{v:+.2e}" for v in u_alone))
    assert np.abs(u_alone[3:]).max() > 1e-3  # its interior flows


def profile_error(case, scene) -> float:
    """Largest deviation of the plane-mean u above the plate from plane Poiseuille flow
    between the plate's top face h_p and the top wall at the bulk velocity 1 (no fitted wall),
    over the centre-line velocity 1.5; beyond the kernel's reach above the top marker layer."""
    last = time_directories(case)[-1][1]
    d = scene["domain"]
    ux = read_internal_field(last / "U", scene.ncells)[:, 0].reshape(d["nz"], -1).mean(1)
    z = (np.arange(d["nz"]) + 0.5) * DX
    above = z > H_P + DX
    exact = 6.0 * (z - H_P) * (LZ - z)  # bulk 1 over the height 1
    return float(np.max(np.abs(ux[above] - exact[above])) / 1.5)


def test_offset_half_a_cell_out_puts_the_wall_on_the_plate_top(offset_top_layer, top_layer):
    # Issue requirement: the profile above the plate within 2 % of the analytic one, plane
    # Poiseuille flow between the plate's top face h_p and the top wall at the bulk velocity 1
    # (no fitted wall), with the recommended offset; at offset 0 the effective wall lies about
    # half a cell below h_p and the same comparison is off by more.
    def error(case, scene):
        return profile_error(case, scene), momentum_balance(case)

    (e_offset, b_offset), (e_zero, b_zero) = (error(c, s) for s, c in
                                               (offset_top_layer, top_layer))
    exact_stress = 6.0 / RE  # 6 nu U_b / H
    print(f"profile error {e_offset:.2e} of u_c at offset -0.5, {e_zero:.2e} at 0; lower "
          f"stress / analytic {b_offset.lower_stress / exact_stress:.4f} and "
          f"{b_zero.lower_stress / exact_stress:.4f}")
    assert e_offset < 0.02
    assert e_zero > 0.02
    assert b_offset.lower_stress == pytest.approx(exact_stress, rel=0.02)
    assert b_offset.gradient == pytest.approx(12.0 / RE, rel=0.01)


def test_marker_layer_forces_add_up_to_the_plate_force(every_layer, top_layer):
    # The option writes every marker's force at the written times; by layer they add up to the
    # force it records. Forced at every layer, the top marker layer carries more than the
    # plate's whole force, the one below it pushes back (the alternation of the interior);
    # forced at its top layer, the inactive layers carry nothing.
    for name, (_, case) in (("every layer", every_layer), ("top layer", top_layer)):
        z, fx, active = marker_layer_forces(case)
        b = momentum_balance(case)
        print(f"{name}: force per marker layer / F_plate, top first:",
              " ".join(f"{f:+.4f}" for f in layer_force_shares(case)), "active", active)
        assert fx.sum() == pytest.approx(b.plate_force, rel=1e-6)
    z, fx, active = marker_layer_forces(every_layer[1])
    assert len(z) == LAYERS and np.all(active == active[0])
    assert fx[-1] > b.plate_force and fx[-2] < 0
    z, fx, active = marker_layer_forces(top_layer[1])
    assert np.all(fx[:-1] == 0) and np.all(active[:-1] == 0) and active[-1] > 0


def test_the_held_interior_stops_the_leak_and_keeps_the_laminar_wall(held_interior,
                                                                       offset_top_layer):
    """``[coupling] held_interior_from = 2``: the surface markers and every layer from two
    below them force the flow, the layer under the surface is free. The interior is held as
    with every layer forced (1e-3 U_b from 3 cells below the top marker layer, the requirement;
    1.2e-3 measured 2 cells below), the bottom wall takes 0.004 % (the top layer alone at this
    offset: 1.2 %), and the laminar wall is the top layer's at the same offset: its
    stress within 0.1 % of it and within 2 % of the analytic 6 nu U_b / H."""
    _scene, case = held_interior
    b = momentum_balance(case)
    u = interior_from_top(case)
    print("held interior: u / U_b from the top marker layer down:",
          " ".join(f"{v:+.2e}" for v in u), f"bottom share {b.bottom_share:+.3%}")
    assert np.abs(u[3:]).max() < 1e-3
    assert abs(u[2]) < 2e-3
    assert abs(b.bottom_share) < 1e-3
    alone = momentum_balance(offset_top_layer[1])
    assert b.lower_stress == pytest.approx(alone.lower_stress, rel=1e-3)
    assert b.lower_stress == pytest.approx(6.0 / RE, rel=0.02)
    # every layer from 2 below the surface carries force: the held interior's markers are on
    _z, fx, active = marker_layer_forces(case)
    assert active[-2] == 0 and np.all(active[:-2] > 0) and active[-1] > 0
    assert np.all(fx[-2] == 0) and np.any(fx[:-2] != 0)


def test_a_slip_base_gives_the_plate_the_whole_stress_and_frees_the_interior(slip_base,
                                                                              offset_top_layer):
    """``[plate] base = "slip"``: the bottom wall under the plate takes no shear, so the
    markers carry all the flow's stress on the lower boundary (the top layer over a no-slip
    base: 98.8 % of it, the rest leaking to the bottom wall), the laminar wall the same within
    0.1 %; the interior fluid, leaning on nothing, moves as one below the kernel's reach
    (+1.3e-2 U_b measured: not held)."""
    scene, case = slip_base
    b = momentum_balance(case)
    print(f"slip base: G V {b.driving:.6g} = plate {b.plate_force:.6g} + top "
          f"{b.top_stress * b.area:.6g} + bottom {b.bottom_stress * b.area:.2g}: "
          f"{b.imbalance:+.2e}")
    assert abs(b.imbalance) < 5e-3  # the 0.5 % (measured 3e-9)
    assert abs(b.bottom_stress) < 1e-9 * b.plate_stress
    assert b.plate_force == pytest.approx(b.driving - b.top_stress * b.area, rel=1e-6)
    alone = momentum_balance(offset_top_layer[1])
    assert alone.plate_stress < 0.995 * alone.lower_stress  # the no-slip base's leak
    assert b.lower_stress == pytest.approx(alone.lower_stress, rel=1e-3)
    assert b.plate_stress == pytest.approx(6.0 / RE, rel=0.02)
    assert profile_error(case, scene) < 0.02  # measured 0.8 %
    u = interior_from_top(case)
    print("slip base: u / U_b from the top marker layer down:", " ".join(f"{v:+.2e}" for v in u))
    assert np.ptp(u[2:]) < 1e-3 * np.abs(u[2:]).max() and abs(u[2]) > 1e-3


def test_a_tangential_interior_leaves_the_wall_normal_force_to_the_surface(held_tangential,
                                                                           held_interior):
    """The interior's markers flagged ``HOLDS_TANGENTIAL`` force x and y only: the option
    writes their z-force as exactly zero, while holding the whole velocity they carry one;
    in the steady laminar flow (no mean w) the two give the same u to 1e-6 U_b."""
    _, case = held_tangential
    z, f, flags = marker_forces(case)
    interior, surface = flags == HOLDS_TANGENTIAL, flags == HOLDS_ALL
    # 8 x 4 columns: the surface layer, the free one under it, 4 held layers
    assert surface.sum() == 32 and interior.sum() == 4 * 32 and (flags == 0).sum() == 32
    assert np.all(f[interior, 2] == 0.0) and np.any(f[surface, 2] != 0.0)
    _, f_all, flags_all = marker_forces(held_interior[1])
    deep = np.isin(z, np.unique(z[interior]))
    assert np.all(flags_all[deep] == HOLDS_ALL) and np.any(f_all[deep, 2] != 0.0)
    u, u_all = (plate_layers(c).mean[:, 0] for c in (case, held_interior[1]))
    np.testing.assert_allclose(u, u_all, rtol=0, atol=1e-6)


def marker_forces(case):
    """Every marker's height, force and flag at the last written time (the option's file)."""
    last = time_directories(case)[-1][1].name
    data = np.loadtxt(case / "postProcessing" / "ibm" / f"markerForces_{last}.dat", comments="#")
    return data[:, 2], data[:, 3:6], data[:, 6].astype(int)
