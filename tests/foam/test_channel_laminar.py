"""Laminar channel with the real pimpleFoam: analytic Poiseuille solution, serial and MPI.

Plane Poiseuille flow at bulk velocity 1 between walls at z = 0 and 1: u(z) = 6 z (1 - z), the
centreline velocity is 1.5 and the driving pressure gradient is 12 / Re.
"""

from __future__ import annotations

import shutil

import pytest
from conftest import SCENES

from coupler.foam.case import write_case
from coupler.foam.poiseuille import poiseuille_errors, run_difference
from coupler.foam.run import run_case
from coupler.foam.times import time_directories
from coupler.scene import load_scene

pytestmark = pytest.mark.openfoam


@pytest.fixture(scope="module")
def laminar_scene():
    return load_scene(SCENES / "laminar_channel.toml")


@pytest.fixture(scope="module")
def serial_run(laminar_scene, tmp_path_factory):
    case = tmp_path_factory.mktemp("laminar_serial")
    write_case(laminar_scene, case)
    run_case(case, nranks=1, stream=None)
    return case


def test_laminar_channel_reaches_poiseuille_parabola(laminar_scene, serial_run):
    r = poiseuille_errors(laminar_scene, serial_run)
    # Issue requirement: max error below 0.5% of the centreline velocity (1.5) at 32 cells.
    error = r["profile_error"]
    assert error < 5e-3, f"max |u - u_exact| / u_c = {error:.3e}"
    # The flow is one-dimensional: the cross-stream components vanish. They start at zero and
    # no term creates them on this mesh, so they stay at round-off whatever the U tolerance.
    assert r["cross_stream"] < 1e-6


def test_laminar_channel_pressure_gradient_is_12_over_re(laminar_scene, serial_run):
    gradient = poiseuille_errors(laminar_scene, serial_run)["gradient"]
    expected = 12.0 / laminar_scene["flow"]["reynolds_bulk"]
    # Issue requirement: within 1% (second-order FV with 32 cells gives about 0.2%).
    assert gradient == pytest.approx(expected, rel=1e-2)


@pytest.mark.mpi
def test_two_rank_mpi_run_matches_serial(laminar_scene, serial_run, tmp_path):
    case = tmp_path / "laminar_mpi"
    write_case(laminar_scene, case, nranks=2)
    run_case(case, nranks=2, stream=None)
    # the parallel run was reconstructed: its times are in the case root
    assert [t for t, _ in time_directories(case)][-1] == pytest.approx(25.0)
    off = run_difference(laminar_scene, case, serial_run)
    # Both runs converge to the same discrete steady state; they differ only by the linear
    # solvers' tolerances (U, p 1e-6 absolute): 1e-5 of the centreline velocity bounds that.
    assert off["velocity_off_over_u_c"] < 1e-5
    # |G_mpi / G_serial - 1|: pytest.approx(g_ser, rel=1e-5) as a ratio
    assert off["gradient_relative_off"] <= 1e-5


def test_hand_edits_survive_regeneration(laminar_scene, tmp_path):
    from PyFoam.RunDictionary.ParsedParameterFile import ParsedParameterFile

    case = tmp_path / "edited"
    write_case(laminar_scene, case)
    schemes = ParsedParameterFile(str(case / "system" / "fvSchemes"))
    schemes["ddtSchemes"]["default"] = "CrankNicolson 0.9"
    schemes.writeFile()
    control = ParsedParameterFile(str(case / "system" / "controlDict"))
    control["writePrecision"] = 12
    control.writeFile()
    changed = write_case(laminar_scene, case)
    assert changed == []  # the scene is unchanged: nothing of erosim's is rewritten
    assert "CrankNicolson" in str(ParsedParameterFile(str(case / "system/fvSchemes"))["ddtSchemes"])
    assert ParsedParameterFile(str(case / "system/controlDict"))["writePrecision"] == 12


def test_unstable_time_step_is_detected_and_written_times_kept(laminar_scene, tmp_path):
    from PyFoam.RunDictionary.ParsedParameterFile import ParsedParameterFile

    from coupler.foam.run import FoamError

    case = tmp_path / "unstable"
    write_case(laminar_scene, case)
    control = ParsedParameterFile(str(case / "system" / "controlDict"))
    control["adjustTimeStep"] = "no"
    control["deltaT"] = 0.5  # Courant number 1.5 * 0.5 / 0.03125 = 24 >> 10 * maxCo
    control.writeFile()
    with pytest.raises(FoamError, match="max_courant"):
        run_case(case, stream=None)
    assert (case / "log.pimpleFoam").is_file()
    assert (case / "0" / "U").is_file()


def test_solver_failure_reports_log_tail(laminar_scene, tmp_path):
    from coupler.foam.run import FoamError

    case = tmp_path / "broken"
    write_case(laminar_scene, case)
    shutil.copyfile(case / "0" / "p", case / "0" / "U")  # a scalar field where U should be
    with pytest.raises(FoamError, match="log.pimpleFoam"):
        run_case(case, stream=None)
