"""The coupler's blow-up detection: each symptom of a failing window is caught, an oscillation
that grows over windows is stopped (the growth watch), and neither the motion of an eroding plate
nor the release of a plate loaded from rest is mistaken for one."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SCENES, shipped_raw

from coupler.coupling.checks import GrowthWatch, undamaged_kinetic_energy, window_problem
from coupler.exchange.protocol import Forces, State

N = 6
DX = 1e-3  # m
M = 2.0  # horizon ratio


def state(positions, damage=None, eroded=None) -> State:
    n = len(positions)
    return State(0.0, 1, np.asarray(positions, float), np.zeros((n, 3)),
                 np.zeros(n) if damage is None else np.asarray(damage, float),
                 np.zeros(n, bool) if eroded is None else np.asarray(eroded, bool),
                 np.zeros((0, 2), int), np.zeros((0, 3)))


def forces(residual=1e-3, f=None, steps=10, duration=0.05) -> Forces:
    return Forces(steps, 1.0, duration, np.zeros(3), residual,
                  np.zeros((N, 3)) if f is None else f)


REST = np.zeros((N, 3))


def test_a_quiet_window_passes():
    moved = REST.copy()
    moved[:, 0] = 0.1 * DX
    assert window_problem(forces(), state(moved), state(REST), DX, M, 0.005) is None


def test_non_finite_values_are_caught_and_named_with_their_frame_and_peer():
    f = np.zeros((N, 3))
    f[2, 1] = np.nan
    assert window_problem(forces(f=f), state(REST), state(REST), DX, M, None) == \
        "non-finite forces in FORCES from the fluid"
    moved = REST.copy()
    moved[4, 0] = np.inf
    assert window_problem(forces(), state(moved), state(REST), DX, M, None) == \
        "non-finite positions in STATE from the solid"


def test_markers_outrunning_the_flow_are_caught():
    assert "cannot follow" in window_problem(forces(residual=2.2), state(REST), state(REST),
                                             DX, M, None)
    # once particles have detached it is the plate coming apart, and the stop says so
    eroded = np.zeros(N, bool)
    eroded[:2] = True
    problem = window_problem(forces(residual=5.1), state(REST, eroded=eroded), state(REST),
                             DX, M, None)
    assert "cannot follow" in problem and "comes apart (2 particles detached" in problem


def test_an_intact_particle_jumping_past_the_horizon_is_caught_a_torn_one_is_not():
    moved = REST.copy()
    moved[3, 2] = 2.5 * DX  # more than the horizon m dx = 2 dx
    assert "moved 2.5 dx" in window_problem(forces(), state(moved), state(REST), DX, M, None)
    damage = np.zeros(N)
    damage[3] = 0.9  # torn away by the flow: physical
    assert window_problem(forces(), state(moved, damage), state(REST), DX, M, None) is None


def test_a_collapsing_fluid_step_is_caught():
    # previous windows: dt = 5e-3; now 10 steps in 4e-5 T0: dt = 4e-6 < 1e-3 x 5e-3
    problem = window_problem(forces(duration=4e-5), state(REST), state(REST), DX, M, 5e-3)
    assert "collapsed" in problem


def _plate(name: str):

    from coupler.coupling.plate import plate_from_scene
    from coupler.scene import scene_from_dict

    path = SCENES / name
    return plate_from_scene(scene_from_dict(shipped_raw(name), source=path))


@pytest.mark.parametrize("scene", ["channel_erosion_reduced.toml", "coupled_laminar_shear.toml"])
def test_a_column_eroded_down_to_the_anchors_is_found(scene):
    plate = _plate(scene)
    body = plate.body
    shape = body.shape if not plate.plane_strain else body.shape[:2]
    columns = int(np.prod(shape[:-1]))
    eroded = np.zeros(body.n_particles, bool)
    assert len(plate.eroded_through(eroded)) == 0
    # erode every free particle of one column but the deepest: not through yet
    lattice = np.arange(body.n_particles).reshape(shape)
    column = lattice.reshape(columns, shape[-1])[columns // 3]
    free = column[~body.anchored[column]]
    top = plate.exposed_particles(eroded)
    np.testing.assert_array_equal(top, lattice.reshape(columns, shape[-1])[:, -1])
    eroded[free[1:]] = True
    assert len(plate.eroded_through(eroded)) == 0
    assert plate.exposed_particles(eroded)[columns // 3] == free[0]  # the deepest is exposed
    eroded[free[0]] = True
    np.testing.assert_array_equal(plate.eroded_through(eroded), [columns // 3])
    exposed = plate.exposed_particles(eroded)
    assert exposed[columns // 3] == -1
    np.testing.assert_array_equal(np.delete(exposed, columns // 3),
                                  np.delete(top, columns // 3))


# -- the growth watch ----------------------------------------------------------------------------
def _watch(energy, residual=None, factor=10.0, windows=20):
    """Feed a series to a GrowthWatch; (window index, message) of its stop, or (None, None)."""
    watch = GrowthWatch(factor, windows)
    residual = np.full(len(energy), 1e-3) if residual is None else residual
    for k, (e, r) in enumerate(zip(energy, residual, strict=True)):
        message = watch(e, r)
        if message:
            return k, message
    return None, None


def test_an_energy_growing_12_percent_per_window_is_stopped_within_two_blocks():
    # the soft undamped plate with 20-step parallel windows grew so (erosim bench): 1.12^21 =
    # 10.8, so a block of 21 windows with 21 before it stops it; also with its oscillation
    # (period 17 windows)
    k = np.arange(400)
    smooth, message = _watch(1e-12 * 1.12**k)
    assert smooth == 41 and "in 21 windows" in message
    assert "kinetic energy grew" in message and "growth_factor = 10" in message
    stop, _ = _watch(1e-12 * 1.12**k * (1.5 + np.sin(2 * np.pi * k / 17)))
    assert stop is not None and stop < 60


def test_the_growth_stop_names_only_the_changes_that_apply():
    from coupler.coupling.checks import growth_remedies

    serial = growth_remedies("serial-explicit", "no_slip")
    assert "window_steps" in serial and "scheme" not in serial and "base" not in serial
    parallel = growth_remedies("parallel-explicit", "slip")
    assert "use scheme = 'serial-explicit'" in parallel
    assert parallel.endswith("set [plate] base = 'no_slip' (the slip base leaves the fluid "
                             "inside the plate without friction)")


def test_a_slow_growth_is_found_by_the_longer_blocks():
    energy = 1e-12 * 1.02**np.arange(2000)  # 2 % per window: 1.5x per block of 20
    stop, message = _watch(energy)
    assert stop == 233 and "in 117 windows" in message  # 1.02^117 = 10.1
    assert _watch(1e-12 * 1.01**np.arange(2000)) == (None, None)  # 1.01^160 = 4.9: too slow


def test_the_release_of_a_plate_loaded_from_rest_is_not_growth():
    # bounded loads from rest: E ~ t^2 (4x from one block to the next at most), then an
    # undamped oscillation whose energy returns to zero once a period (160 windows, as the
    # reduced erosion scene's plate), and a random component
    rng = np.random.default_rng(3)
    t = np.arange(1, 1200, dtype=float)
    energy = (1.0 - np.cos(2 * np.pi * t / 160)) * (1 + 0.3 * rng.random(len(t)))
    assert _watch(energy) == (None, None)
    assert _watch(np.minimum(t, 50.0) ** 2) == (None, None)  # t^2 until it levels off


def test_a_rising_residual_stops_a_run_only_with_the_energy_rising_too():
    # the reduced erosion scene: a residual that jumps for one window at the first detachment
    # (0.008 to 0.11 U0), then rises as the surface tears, while the undamaged particles'
    # kinetic energy stays flat
    residual = np.full(400, 8e-3)
    residual[210] = 0.112
    residual[250:] = 8e-3 * 1.1 ** np.arange(150)
    assert _watch(np.ones(400), residual) == (None, None)
    energy = np.ones(400)
    energy[250:] = 1.03 ** np.arange(150)  # 1.8x per 20 windows: below 10, above sqrt(10) by 40
    stop, message = _watch(energy, residual)
    assert stop is not None and "no-slip residual grew" in message
    assert "kinetic energy" in message and stop < 300


def test_growth_windows_zero_switches_the_watch_off_and_bad_factors_are_refused():
    assert _watch(1.5 ** np.arange(200.0), windows=0) == (None, None)
    with pytest.raises(ValueError, match="growth factor"):
        GrowthWatch(1.0, 20)


def test_the_watched_energy_leaves_out_damaged_eroded_and_anchored_particles():
    from types import SimpleNamespace

    from peridynamics.body import Body
    from peridynamics.material import PMBMaterial

    material = PMBMaterial(youngs_modulus=50.0, density=5000.0, fracture_energy=1.0,
                           spacing=DX, horizon_ratio=M)
    body = Body.box((N, 1, 1), DX, periodic=(False, False, False))
    body.anchored[0] = True
    plate = SimpleNamespace(body=body, material=material,
                            particle_volume=np.full(N, material.particle_volume))
    velocities = np.zeros((N, 3))
    velocities[:, 0] = 2.0  # m/s
    damage = np.zeros(N)
    damage[2] = 0.1
    eroded = np.zeros(N, bool)
    eroded[3] = True
    s = State(0.0, 1, np.zeros((N, 3)), velocities, damage, eroded, np.zeros((0, 2), int),
              np.zeros((0, 3)))
    # particles 1, 4, 5 watched: 3 x rho V v^2 / 2
    expected = 3 * 0.5 * 5000.0 * material.particle_volume * 4.0
    assert undamaged_kinetic_energy(s, plate) == pytest.approx(expected, rel=1e-12)


# -- the growth watch on real coupled runs (pimpleFoam, the solid process, the coupler) ----------
def _coupled(raw: dict, case):
    from coupler.coupling import CoupledRun
    from coupler.foam.case import write_case
    from coupler.scene import scene_from_dict

    write_case(scene_from_dict(raw), case)
    return CoupledRun(case, stream=None)


@pytest.mark.openfoam
def test_a_slowly_growing_light_plate_is_stopped_by_the_growth_watch_before_it_jumps(tmp_path):
    # the density map's soft undamped plate at rho_f/rho_s = 1 with C_a = 8: its oscillation grows
    # about 10 % per window in energy and, unwatched, an intact particle jumps past the horizon
    # at window 85 (erosim bench, stability_density)
    from coupler.bench.coupling import soft_plate
    from coupler.coupling import CoupledInstability

    run = _coupled(soft_plate(20.0, density_ratio=1.0, added_mass=8.0), tmp_path)
    with pytest.raises(CoupledInstability, match="grew") as err:
        run.run()
    window = int(str(err.value).split()[1].rstrip(":"))
    assert window < 80, str(err.value)
    assert "window_steps" in str(err.value) and "added_mass" in str(err.value)


@pytest.mark.openfoam
def test_the_window_maps_undetected_failure_is_now_stopped_and_a_stable_plate_is_not(tmp_path):
    # soft undamped plate, parallel-explicit, 20-step windows: it grew to 20x its static
    # displacement in 53 windows with no check noticing (erosim bench, window map); with
    # 50-step windows the same plate is stable
    from coupler.bench.coupling import soft_plate
    from coupler.coupling import CoupledInstability

    raw = soft_plate(20.0)
    raw["coupling"].update(window_steps=20, scheme="parallel-explicit")
    with pytest.raises(CoupledInstability, match="grew"):
        _coupled(raw, tmp_path / "growing").run()
    raw["coupling"].update(window_steps=50, scheme="serial-explicit")
    assert _coupled(raw, tmp_path / "stable").run().ended_by == "end time"


# -- the window's phase against the solid's fastest motion ---------------------------------------
def test_the_window_warning_counts_the_fastest_motion_the_markers_show():
    from coupler.coupling.checks import WINDOW_PHASE_LIMIT, window_phase_warning
    from peridynamics.stability import lattice_max_frequency

    plate = _plate("channel_erosion_reduced.toml")  # the thesis's lattice, 2.4 per fluid cell
    solid = {"damping": 1000.0, "background_damping": 0.0, "density": 5000.0}
    shown = plate.lattice.spacing / plate.lattice.dx
    assert shown == pytest.approx(1 / 2.4, rel=1e-12)
    omega = lattice_max_frequency(plate.material) * shown  # [1/s]
    t0 = plate.scaling.time_to_solid(1.0)  # [s per T0]
    dt = 0.0086  # T0: the 40-cell fluid's step at Courant 0.5
    phase = {steps: omega * steps * dt * t0 for steps in (4, 5, 6)}
    # 4-step windows (0.48) carried the unbreakable plate for 290 windows, 6-step ones (0.73)
    # lost an intact particle to the lag (docs/investigations/2026-12-18-thesis-lattice-under-
    # the-reduced-fluid.md): the limit lies between
    assert phase[4] < WINDOW_PHASE_LIMIT < phase[6]
    assert window_phase_warning(plate, solid, 4 * dt) is None
    warning = window_phase_warning(plate, solid, 6 * dt)
    assert warning is not None and "the fastest motion the markers show" in warning
    # damped to quasi-statics within a window (3 e-folds): no warning at any length
    assert window_phase_warning(plate, {**solid, "damping": 3.0 * 5000 / (6 * dt * t0)},
                                6 * dt) is None


def test_a_plate_coming_apart_ends_the_run_as_its_own_failure_not_the_windows():
    from coupler.coupling.checks import CoupledInstability, WindowChecks

    plate = _plate("coupled_laminar_shear.toml")
    checks = WindowChecks(plate, {"damping": 0.0, "background_damping": 0.0,
                                  "density": 1000.0}, say=lambda _: None)
    eroded = np.zeros(N, bool)
    eroded[0] = True
    with pytest.raises(CoupledInstability, match=r"comes apart .* The run ends here"):
        checks(7, forces(residual=5.0), state(REST, eroded=eroded), state(REST), True)
    with pytest.raises(CoupledInstability, match=r"faster than the flow\): lower \[coupling\]"):
        checks(7, forces(residual=5.0), state(REST), state(REST), True)
