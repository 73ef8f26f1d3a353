"""The fvOption's exchange with the coupler: windows, MPI agreement, and faults.

Real pimpleFoam with the real immersedBoundaryForce option in coupler mode; the Python side is the
project's own coupler transport. Every wait is bounded, so a hang fails the test instead of
blocking it.
"""

from __future__ import annotations

import signal
import socket
import time

import numpy as np
import pytest
from PyFoam.RunDictionary.ParsedParameterFile import ParsedParameterFile

from coupler.coupling.fluid import FluidFinished, FluidPeer
from coupler.exchange.protocol import (
    PROTOCOL_VERSION,
    Hello,
    Kind,
    Markers,
    PeerError,
    ProtocolError,
    encode_frame,
)
from coupler.foam.case import write_case
from coupler.foam.records import IBM_TIMING_COLUMNS, read_ibm_base_drag, read_ibm_timings
from coupler.foam.rigid_plate import plate_markers
from coupler.scene import scene_from_dict

pytestmark = pytest.mark.openfoam

WINDOW = 5


def coupled_scene(transport="socket", end_time=1.0, tight=False):
    solver = {"pressure_tolerance": 1e-11, "velocity_tolerance": 1e-13} if tight else {}
    return scene_from_dict({
        "scene": {"name": "ibm-exchange"},
        "domain": {"lx": 0.25, "ly": 0.125, "lz": 1.125, "nx": 8, "ny": 4, "nz": 36},
        "flow": {"reynolds_bulk": 20.0, "initial": "laminar"},
        "time": {"end_time": end_time, "max_courant": 0.5, "max_dt": 0.01, "initial_dt": 0.01,
                 "write_interval": end_time},
        "plate": {"enabled": True, "height": 0.125, "iterations": 4, "markers": "coupler"},
        "exchange": {"transport": transport, "timeout": 20.0},
        "solver": solver,
    })


def markers_for(scene, steps=WINDOW):
    m = plate_markers(scene)
    m.window_steps = steps
    return m


def run_windows(case, scene, nranks, windows):
    """Drive ``windows`` coupling windows; return the FORCES of each."""
    out = []
    with FluidPeer(case, nranks=nranks) as fluid:
        hello = fluid.start()
        assert hello.role == Hello.ROLE_FLUID and hello.ranks == nranks
        for _ in range(windows):
            fluid.send_markers(markers_for(scene))
            out.append(fluid.receive_forces())
        assert fluid.stop() == 0
    return out


@pytest.mark.mpi
def test_serial_and_two_rank_marker_forces_agree(tmp_path):
    scene = coupled_scene(tight=True)
    serial, parallel = tmp_path / "serial", tmp_path / "parallel"
    write_case(scene, serial)
    write_case(scene, parallel, nranks=2)
    # Split across x, so that every marker row crosses the processor boundary.
    decomp = ParsedParameterFile(str(parallel / "system" / "decomposeParDict"))
    decomp["coeffs"]["n"] = "(2 1 1)"
    decomp.writeFile()
    f1 = run_windows(serial, scene, 1, 6)
    f2 = run_windows(parallel, scene, 2, 6)
    for a, b in zip(f1, f2):
        assert a.steps == b.steps == WINDOW
        scale = np.abs(a.forces).max()
        # Issue requirement: relative difference below 1e-6 (tight solver tolerances make the
        # two runs differ only by the linear solvers' convergence, ~1e-9 here).
        assert np.abs(a.forces - b.forces).max() / scale < 1e-6
        np.testing.assert_allclose(a.total, a.forces.sum(axis=0), rtol=1e-12, atol=1e-15)
        # the drag on the wall under the plate, summed over both ranks' faces
        assert abs(a.base_drag[0]) > 1e-5 * a.total[0]
        np.testing.assert_allclose(b.base_drag, a.base_drag, rtol=1e-6, atol=1e-9 * a.total[0])
    print(f"max relative difference {np.abs(f1[-1].forces - f2[-1].forces).max() / scale:.2e}")


def test_window_forces_average_the_steps_and_stop_writes(tmp_path):
    scene = coupled_scene()
    write_case(scene, tmp_path)
    forces = run_windows(tmp_path, scene, 1, 3)
    for f in forces:
        assert f.steps == WINDOW
        assert f.window_duration == pytest.approx(WINDOW * 0.01, rel=1e-9)
        assert len(f.forces) == len(plate_markers(scene).positions)
        assert f.total[0] > 0  # the flow drags the plate downstream
    # STOP: the fluid writes the time it reached and ends with exit code 0.
    written = [p.name for p in tmp_path.iterdir() if p.name[0].isdigit() and p.name != "0"]
    assert written


def test_the_force_record_times_the_fluid_waiting_for_the_coupler(tmp_path):
    # The coupler holds back the markers of windows 1 and 3 for HOLD seconds: the option's
    # master must have waited at least that long at those windows' first steps, and its wall
    # clock must cover the wait; it exchanges only at window starts, and the parts it times
    # lie within the step they are written with.
    hold = 0.5
    scene = coupled_scene(end_time=1.0)
    write_case(scene, tmp_path)
    with FluidPeer(tmp_path) as fluid:
        fluid.start()
        for window in range(4):
            if window % 2:
                time.sleep(hold)
            fluid.send_markers(markers_for(scene))
            fluid.receive_forces()
        assert fluid.stop() == 0
    rows = read_ibm_timings(tmp_path)
    col = {name: k + 1 for k, name in enumerate(IBM_TIMING_COLUMNS)}
    assert len(rows) > 4 * WINDOW  # STOP arrives at the 5th window's first step
    wait, exchange = rows[:, col["wait_s"]], rows[:, col["exchange_s"]]
    step = np.arange(len(rows))
    starts = (step % WINDOW == 0) & (step <= 4 * WINDOW)
    assert np.all(exchange[~starts] == 0) and np.all(rows[~starts, col["scatter_s"]] == 0)
    assert np.all(exchange[starts] > 0) and np.all(wait <= exchange)
    held, prompt = [WINDOW, 3 * WINDOW], [2 * WINDOW, 4 * WINDOW]
    assert np.all(wait[held] >= hold) and np.all(wait[prompt] < hold)
    step_wall = np.diff(rows[:, col["clock_s"]])
    assert np.all(step_wall[held] >= hold)
    parts = rows[:-1, col["predictor_s"]:].sum(axis=1) - wait[:-1]  # wait is within exchange
    assert np.all(parts <= step_wall + 1e-6) and np.all(rows[:, col["predictor_s"]] > 0)


def test_window_forces_carry_the_window_mean_drag_on_the_wall_under_the_plate(tmp_path):
    # The plate forced at its top layer only: the fluid inside it moves, and its drag on the
    # bottom wall (the option's baseWalls) goes to the coupler as the window mean of the
    # record's steps (equal steps of 0.01: their plain mean); tangential (early in the start
    # from the laminar profile the kernel pushes that fluid back: -2.6 % of the markers' drag).
    scene = coupled_scene()
    write_case(scene, tmp_path)
    top = plate_markers(scene, 1)
    top.window_steps = WINDOW
    with FluidPeer(tmp_path) as fluid:
        fluid.start()
        forces = []
        for _ in range(3):
            fluid.send_markers(top)
            forces.append(fluid.receive_forces())
        assert fluid.stop() == 0
    base = read_ibm_base_drag(tmp_path)[:, 1:]
    for k, f in enumerate(forces):  # the record's 6 digits
        window = base[k * WINDOW:(k + 1) * WINDOW].mean(axis=0)
        np.testing.assert_allclose(f.base_drag, window, rtol=1e-5, atol=1e-9 * f.total[0])
    last = forces[-1]
    print(f"base drag {last.base_drag} against the markers' {last.total}")
    assert 1e-3 * last.total[0] < abs(last.base_drag[0]) < 0.1 * last.total[0]
    assert last.base_drag[2] == 0.0


def test_fluid_reaching_end_time_says_bye(tmp_path):
    scene = coupled_scene(end_time=0.05)  # exactly one window of 5 steps of 0.01
    write_case(scene, tmp_path)
    with FluidPeer(tmp_path) as fluid:
        fluid.start()
        fluid.send_markers(markers_for(scene))
        f = fluid.receive_forces()
        assert f.steps == WINDOW
        with pytest.raises(FluidFinished):
            fluid.receive_forces()
        assert fluid.wait(30) == 0


def test_file_buffer_transport_round_trip(tmp_path):
    scene = coupled_scene(transport="file")
    write_case(scene, tmp_path)
    forces = run_windows(tmp_path, scene, 1, 2)
    assert [f.steps for f in forces] == [WINDOW, WINDOW]
    assert not list((tmp_path / "exchange").glob("*.frame"))  # every frame was consumed


def _fault_case(tmp_path):
    # an end time the fluid cannot reach while a test kills or confuses its peers (1e5 steps)
    scene = coupled_scene(end_time=1000.0)
    write_case(scene, tmp_path)
    fluid = FluidPeer(tmp_path)
    fluid.connect()
    return scene, fluid


def _log(case):
    return (case / "log.pimpleFoam").read_text(errors="replace")


def test_malformed_frame_ends_both_sides_with_a_message(tmp_path):
    _, fluid = _fault_case(tmp_path)
    with fluid:
        kind, _ = fluid.link.receive(timeout=20)
        assert kind == Kind.HELLO
        fluid.link.sock.sendall(b"GARBAGE!" * 3)
        with pytest.raises(PeerError, match="magic 'ERSM'"):
            fluid.link.receive(timeout=20)
        assert fluid.wait(30) != 0
    assert "without the magic 'ERSM'" in _log(tmp_path)


def test_wrong_protocol_version_ends_both_sides_with_a_message(tmp_path):
    _, fluid = _fault_case(tmp_path)
    with fluid:
        fluid.link.receive(timeout=20)
        hello = Hello(Hello.ROLE_COUPLER, 1, 0.0, "old coupler").encode()
        fluid.link.sock.sendall(encode_frame(Kind.HELLO, hello, version=PROTOCOL_VERSION + 1))
        with pytest.raises(PeerError, match=f"version {PROTOCOL_VERSION + 1}"):
            fluid.link.receive(timeout=20)
        assert fluid.wait(30) != 0
    assert (f"protocol version mismatch: the peer speaks version {PROTOCOL_VERSION + 1}"
            in _log(tmp_path))


def test_vanished_coupler_ends_the_fluid_with_a_message(tmp_path):
    _, fluid = _fault_case(tmp_path)
    with fluid:
        fluid.handshake()
        fluid.link.sock.shutdown(socket.SHUT_RDWR)
        fluid.link.close()
        assert fluid.wait(30) != 0
    assert "the coupler closed the connection" in _log(tmp_path)


def test_vanished_fluid_ends_the_coupler_with_a_message(tmp_path):
    scene, fluid = _fault_case(tmp_path)
    with fluid:
        fluid.handshake()
        fluid.send_markers(markers_for(scene, steps=10_000))
        time.sleep(0.5)
        fluid.proc.send_signal(signal.SIGKILL)
        start = time.monotonic()
        # a killed peer's socket reads as closed or, when data was in flight, as reset
        with pytest.raises(ProtocolError, match="closed the connection|has gone"):
            fluid.receive_forces()
        assert time.monotonic() - start < 20


def test_markers_payload_round_trip_and_bad_sizes():
    m = Markers(np.random.default_rng(1).random((7, 3)), [1.0, 0, 0], 0.5, window_steps=3,
                time=2.5)
    back = Markers.decode(m.encode())
    np.testing.assert_array_equal(back.positions, m.positions)
    np.testing.assert_array_equal(back.active, np.ones(7))
    assert back.window_steps == 3 and back.time == 2.5
    with pytest.raises(ProtocolError, match="too short"):
        Markers.decode(m.encode()[:-1])
    with pytest.raises(ProtocolError, match="expected"):
        Markers.decode(m.encode() + b"x")
