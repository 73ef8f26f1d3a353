"""Two-way coupled runs: real pimpleFoam + IBM option, the real peridynamics solid process, and
the coupler, on the small laminar scene ``coupled_laminar_shear.toml`` (plane strain, Re 20)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
import tomli_w
from conftest import SCENES, shipped_raw

from coupler.coupling import CoupledRun
from coupler.coupling.checkpoint import latest_checkpoint
from coupler.coupling.laminar_cases import (
    nondimensional_history,
    restarted_histories,
    similar_scene,
    static_deflection,
    window_loads,
)
from coupler.coupling.schemes import parallel_explicit, scheme_named, serial_explicit
from coupler.foam.case import write_case
from coupler.scene import SceneError, scene_from_dict

pytestmark = pytest.mark.openfoam

SCENE = SCENES / "coupled_laminar_shear.toml"


def raw_scene(**overrides) -> dict:
    return shipped_raw(SCENE.name, **overrides)


@pytest.fixture(scope="module")
def steady(tmp_path_factory):
    case = tmp_path_factory.mktemp("coupled_steady")
    write_case(scene_from_dict(raw_scene()), case)
    summary = CoupledRun(case, stream=None).run()
    return case, summary


def test_laminar_plate_reaches_static_shear_deflection(steady):
    case, summary = steady
    assert summary.ended_by == "end time"
    # tau_w from the flow's own momentum balance: the force on the plate per unit area; PMB
    # plane strain: nu = 1/4
    u_top, expected, u_before = static_deflection(case, raw_scene())
    print(f"top displacement {u_top:.5e} m, tau_w h_p / G = {expected:.5e} m: "
          f"{u_top / expected - 1:+.2%}")
    # Issue requirement: within 5% (the thesis's continuum calibration at m = 2 gives -1.8% on
    # this 8-layer plate; the lattice calibration gives +7%, its lattice shear modulus 0.944 G).
    assert u_top == pytest.approx(expected, rel=0.05)
    assert u_before == pytest.approx(u_top, rel=1e-3)  # static: unchanged over 20 windows


def test_solid_receives_minus_what_the_fluid_receives(steady):
    case, _ = steady
    fluid_on_plate, solid = window_loads(case)
    # Action and reaction after scaling, every window: round-off of the unit conversion. The
    # plate-mean normal load is removed by default ([coupling] remove_mean_normal_load: the
    # undetermined pressure level of the closed channel), so the solid's net normal load is 0.
    scale = np.abs(fluid_on_plate).max()
    np.testing.assert_allclose(solid[:, :2], fluid_on_plate[:, :2], rtol=1e-12,
                               atol=1e-12 * scale)
    np.testing.assert_allclose(solid[:, 2], 0.0, atol=1e-12 * scale)


def test_a_load_ramp_gives_the_solid_its_share_and_ends_at_the_same_static_state(
        tmp_path, steady):
    spinup, ramp = 4, 10
    case = tmp_path / "ramped"
    write_case(scene_from_dict(raw_scene(coupling={"spinup_windows": spinup,
                                                   "load_ramp_windows": ramp})), case)
    CoupledRun(case, stream=None).run()
    with h5py.File(case / "history.h5") as h:
        fluid_on_plate, solid = h["windows/force_n"][:, 0], h["windows/solid_load_n"][:, 0]
        u_top = h["surface_displacement"][-1, :, 0].mean()
    share = np.ones(len(solid))  # the spin-up's row is the reaction recorded, not given
    share[spinup:spinup + ramp] = np.arange(1, ramp + 1) / ramp
    np.testing.assert_allclose(solid, share * fluid_on_plate, rtol=1e-12,
                               atol=1e-12 * np.abs(fluid_on_plate).max())
    with h5py.File(steady[0] / "history.h5") as h:
        u_steady = h["surface_displacement"][-1, :, 0].mean()
    # the ramp is over long before the end: the same static deflection (the steady run's is
    # unchanged to 1e-3 over its last 20 windows)
    assert u_top == pytest.approx(u_steady, rel=2e-3)


def test_a_quasi_static_plate_under_a_fixed_wall_takes_the_same_static_deflection(tmp_path,
                                                                                   steady):
    # [solid] dynamics = 'quasi-static' (each window the plate's equilibrium under its loads)
    # with [coupling] wall_motion = 'fixed' (the fluid sees the plate at rest): the flow's shear
    # on the rigid wall gives the deflection the inertial, moving plate reached in its steady
    # state; the plate moves 1e-4 of its height, so the fluid cannot tell the two walls apart
    case = tmp_path / "quasi_static"
    write_case(scene_from_dict(raw_scene(solid={"dynamics": "quasi-static"},
                                         coupling={"wall_motion": "fixed"})), case)
    summary = CoupledRun(case, stream=None).run()
    assert summary.ended_by == "end time"
    with h5py.File(case / "history.h5") as h:
        u = h["surface_displacement"][:, :, 0].mean(axis=1)
        force = h["windows/force"][:, 0]
    with h5py.File(steady[0] / "history.h5") as h:
        u_steady = h["surface_displacement"][-1, :, 0].mean()
        force_steady = h["windows/force"][-1, 0]
    assert force[-1] == pytest.approx(force_steady, rel=1e-3)
    assert u[-1] == pytest.approx(u_steady, rel=2e-3)


def test_similar_scenes_give_the_same_nondimensional_history(tmp_path):
    a = raw_scene(time={"end_time": 2.0})
    b = similar_scene(a, 3.0)  # U0 x 3: E and G0 x 9, damping x 3 keep Re, Phi2, Phi3, PhiG, Phic
    histories = []
    for name, raw in (("a", a), ("b", b)):
        case = tmp_path / name
        write_case(scene_from_dict(raw), case)
        CoupledRun(case, stream=None).run()
        histories.append(nondimensional_history(case))
    ha, hb = histories
    # The fluid is the same non-dimensional problem: its times agree to round-off (its adaptive
    # step sees the markers' velocities, which carry the solid's round-off).
    np.testing.assert_allclose(ha["time"], hb["time"], rtol=1e-12)
    # Round-off: the solid's SI arithmetic differs by the scale factors (1e-12 relative).
    scale = np.abs(ha["displacement"]).max()
    assert np.abs(ha["displacement"] - hb["displacement"]).max() < 1e-9 * scale
    np.testing.assert_allclose(ha["force"], hb["force"], rtol=1e-9,
                               atol=1e-9 * np.abs(ha["force"]).max())


@pytest.mark.parametrize("quasi_static", [False, True])
def test_restart_matches_an_uninterrupted_run(tmp_path, quasi_static):
    raw = raw_scene(time={"end_time": 3.0}, coupling={"checkpoint_every": 5})
    if quasi_static:  # each window the plate's equilibrium, the fluid seeing it move
        raw["solid"]["dynamics"] = "quasi-static"
    # 20 windows straight; stopped after window 13, restarted (windows 10..19)
    _, resumed, checkpoint, h1, h2 = restarted_histories(raw, tmp_path)
    assert checkpoint == 10
    assert h2["windows/index"].tolist() == list(range(20))
    d1, d2 = h1["surface_displacement"], h2["surface_displacement"]
    f1, f2 = h1["windows/force"], h2["windows/force"]
    # The same run, bit for bit: before the checkpoint the same records, after it the fluid
    # continues from fields, time and time step written with 17 digits and the solid from its
    # whole state (docs/coupling.md, "What a restart preserves").
    np.testing.assert_array_equal(d2, d1)
    np.testing.assert_array_equal(f2, f1)
    assert np.abs(d1[10:]).max() > 0
    assert list((resumed / "after_checkpoint").iterdir())  # later fluid times kept aside


def _start_coupler(case: Path, nranks: int = 1) -> subprocess.Popen:
    code = ("import sys; from coupler.coupling.run import CoupledRun; "
            "CoupledRun(sys.argv[1], nranks=int(sys.argv[2])).run()")
    return subprocess.Popen([sys.executable, "-c", code, str(case), str(nranks)],
                            stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)


def _pids(pattern: str, case: Path) -> list[int]:
    """Processes whose command line matches ``pattern`` and that belong to ``case`` (working
    folder or an argument): never another run's solvers."""
    out = subprocess.run(["pgrep", "-f", pattern], capture_output=True, text=True, check=False)
    mine = []
    for pid in (int(p) for p in out.stdout.split()):
        try:
            cwd = os.readlink(f"/proc/{pid}/cwd")
            cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
        except OSError:
            continue
        if Path(cwd) == case or str(case) in cmdline:
            mine.append(pid)
    return mine


@pytest.mark.parametrize("victim", ["solid", "fluid", "coupler"])
def test_a_killed_process_ends_the_run_cleanly_with_a_checkpoint(tmp_path, victim):
    raw = raw_scene(time={"end_time": 5000.0}, coupling={"checkpoint_every": 5},
                    exchange={"timeout": 20.0})
    case = tmp_path / "case"
    write_case(scene_from_dict(raw), case)
    coupler = _start_coupler(case)
    deadline = time.monotonic() + 60
    while latest_checkpoint(case) is None and time.monotonic() < deadline:
        time.sleep(0.2)
    assert latest_checkpoint(case) is not None, "no checkpoint within 60 s"
    if victim == "coupler":
        os.kill(coupler.pid, signal.SIGKILL)
    else:
        pattern = "coupler.coupling.solid_process" if victim == "solid" else "pimpleFoam"
        pids = [p for p in _pids(pattern, case) if p != coupler.pid]
        assert pids, f"no {victim} process of this case found"
        os.kill(pids[0], signal.SIGKILL)
    out, _ = coupler.communicate(timeout=60)  # no hang: everything ends within the timeout
    if victim != "coupler":
        assert coupler.returncode != 0
        assert "closed the connection" in out or "has gone" in out
    # The survivors end too, and say why.
    time.sleep(1)
    if victim == "coupler":
        deadline = time.monotonic() + 40
        while (_pids("pimpleFoam", case) or _pids("solid_process", case)) and \
                time.monotonic() < deadline:
            time.sleep(0.5)
        assert not _pids("pimpleFoam", case) and not _pids("solid_process", case)
        log = (case / "log.pimpleFoam").read_text(errors="replace")
        assert "the coupler closed the connection" in log or "the coupler has gone" in log
        solid_log = (case / "log.solid").read_text(errors="replace")
        assert "coupler" in solid_log.splitlines()[-1]
    # The checkpoint is usable: the run continues from it.
    summary = CoupledRun(case, stream=None, restart=True).run(max_windows=3)
    assert summary.windows == 3


def test_a_terminated_run_stops_its_solvers_and_continues_with_restart(tmp_path):
    # SIGTERM is what a batch scheduler sends at the time limit: the run must stop as on
    # Ctrl-C (even when started in the background, where SIGINT is ignored), solvers included.
    scene = tmp_path / "scene.toml"
    raw = raw_scene(time={"end_time": 5000.0}, coupling={"checkpoint_every": 5})  # runs on
    scene.write_text(tomli_w.dumps(raw))
    case = tmp_path / "case"
    erosim = Path(sys.executable).parent / "erosim"
    run = subprocess.Popen([str(erosim), "run", str(scene), "-o", str(case)],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                           start_new_session=True)
    deadline = time.monotonic() + 90
    while latest_checkpoint(case) is None and time.monotonic() < deadline:
        time.sleep(0.2)
    assert latest_checkpoint(case) is not None, "no checkpoint within 90 s"
    run.send_signal(signal.SIGTERM)
    try:
        out, _ = run.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        run.kill()
        out, _ = run.communicate()
        pytest.fail(f"erosim run did not end within 60 s of SIGTERM; its output:\n{out[-3000:]}")
    assert run.returncode == 130, out[-2000:]
    assert "interrupted" in out
    deadline = time.monotonic() + 30
    while (_pids("pimpleFoam", case) or _pids("solid_process", case)) and \
            time.monotonic() < deadline:
        time.sleep(0.5)
    assert not _pids("pimpleFoam", case) and not _pids("solid_process", case)
    summary = CoupledRun(case, stream=None, restart=True).run(max_windows=2)
    assert summary.windows == 2


def test_a_parallel_run_whose_coupler_died_restarts_from_its_processor_folders(tmp_path):
    # With 2 fluid ranks the checkpoints' fields exist only in processor*/ when the coupler is
    # killed (nobody reconstructs them); --restart must find and use them.
    raw = raw_scene(time={"end_time": 5000.0}, coupling={"checkpoint_every": 5},
                    exchange={"timeout": 20.0}, parallel={"ranks": 2})
    case = tmp_path / "case"
    write_case(scene_from_dict(raw), case)
    coupler = _start_coupler(case, nranks=2)
    deadline = time.monotonic() + 90
    while not (case / "checkpoints" / "coupler_10.json").exists() and \
            time.monotonic() < deadline:
        time.sleep(0.2)
    assert (case / "checkpoints" / "coupler_10.json").exists(), "no checkpoint within 90 s"
    os.kill(coupler.pid, signal.SIGKILL)
    coupler.communicate(timeout=60)
    deadline = time.monotonic() + 40
    while (_pids("pimpleFoam", case) or _pids("solid_process", case)) and \
            time.monotonic() < deadline:
        time.sleep(0.5)
    times = [d.name for d in case.iterdir() if d.is_dir() and d.name[0].isdigit()]
    assert times == ["0"], f"expected the fields in processor*/ only, found {times}"
    run = CoupledRun(case, nranks=2, stream=None, restart=True)
    summary = run.run(max_windows=3)
    # the coupler may have gone past window 10 before the kill landed (idle cores)
    checkpoint = run.restart_window
    assert checkpoint is not None and checkpoint >= 10
    assert summary.windows == 3
    with h5py.File(case / "history.h5") as h:
        index = h["windows/index"][:].tolist()
    assert index[-3:] == [index[-4] + 1, index[-4] + 2, index[-4] + 3]
    assert index[-3] == checkpoint  # continued from the latest checkpoint, not the start


def test_bad_coupled_scenes_are_refused_with_the_key():
    cases = [
        ({"solid": {"youngs_modulus": -50.0}}, r"\[solid\] youngs_modulus = -50.0: expected > 0"),
        ({"coupling": {"window_steps": 0}}, r"\[coupling\] window_steps = 0"),
        ({"solid": {"safety_factor": 1.5}}, r"\[solid\] safety_factor = 1.5: expected in"),
        ({"domain": {"ny": 2, "ly": 0.0625}}, r"plane_strain.*ny = 1"),
        ({"plate": {"height": 0.2}}, r"\[plate\] height = 0.2.*whole number of cells"),
        ({"plate": {"markers": "file"}}, r"markers = 'coupler'"),
        ({"solid": {"horizon_ratio": 40.0}}, r"\[solid\] horizon_ratio = 40.0"),
    ]
    for overrides, pattern in cases:
        with pytest.raises(SceneError, match=pattern):
            scene_from_dict(raw_scene(**overrides))


def test_a_restart_takes_coupling_changes_and_refuses_material_changes(tmp_path, capsys):
    from coupler.foam.case_info import read_case_info
    from coupler.foam.prepare import apply_restart_changes

    case = tmp_path / "case"
    write_case(scene_from_dict(raw_scene()), case)
    # longer windows and a later end: applied, and said
    apply_restart_changes(scene_from_dict(raw_scene(coupling={"window_steps": 2},
                                                   time={"end_time": 40.0})), case, 1)
    info = read_case_info(case)
    assert info["scene"]["coupling"]["window_steps"] == 2
    assert info["scene"]["time"]["end_time"] == 40.0
    out = capsys.readouterr().out
    assert "[coupling] window_steps" in out and "[time] end_time" in out
    # another material: the checkpoints hold the old one
    with pytest.raises(SceneError, match=r"\[solid\] youngs_modulus = 30.0 -> 60.0"):
        apply_restart_changes(scene_from_dict(raw_scene(solid={"youngs_modulus": 60.0})),
                              case, 1)
    assert read_case_info(case)["scene"]["solid"]["youngs_modulus"] == 30.0


def test_a_scheme_is_found_by_its_name_and_by_its_earlier_name():
    # the scene maps the earlier names to the schemes' names, which name the recipes
    for earlier, name, scheme in (("serial", "serial-explicit", serial_explicit),
                                  ("parallel", "parallel-explicit", parallel_explicit)):
        for given in (earlier, name):
            assert raw_scene_scheme(given) == name
        assert scheme_named(name) is scheme
    with pytest.raises(ValueError, match="serial-explicit, parallel-explicit"):
        scheme_named("implicit")


def raw_scene_scheme(name: str) -> str:
    return scene_from_dict(raw_scene(coupling={"scheme": name}))["coupling"]["scheme"]
