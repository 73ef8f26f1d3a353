"""Hostile couplers against the two other ends of the exchange: the fluid (real pimpleFoam with
the immersedBoundaryForce option in coupler mode) and the solid server (the real
``python -m coupler.coupling.solid_process``). After the handshake the test, acting as the
coupler, writes one hostile frame to the real socket; the solver must end within the exchange
timeout with exit code 1 (an exit, not a signal), one clear message in its log naming the peer
and the frame, and an ERROR frame for the coupler (or a clean close when the coupler itself
closed). No segfault, no std::bad_alloc, no Python traceback, no hang: every wait is bounded.

A coupler that stops answering is the test keeping silent (what a SIGSTOPped coupler looks like
from the solver's socket); one that comes back within the timeout is heard and the run goes on.
"""

from __future__ import annotations

import os
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Self

import h5py
import numpy as np
import pytest
from conftest import SCENES, shipped_raw

from coupler.coupling.fluid import FluidPeer
from coupler.exchange.protocol import (
    HEADER,
    MAGIC,
    PROTOCOL_VERSION,
    Hello,
    Kind,
    Loads,
    Markers,
    PeerError,
    ProtocolError,
    State,
    encode_frame,
)
from coupler.exchange.transport import SocketLink, SocketListener
from coupler.foam.case import write_case
from coupler.foam.rigid_plate import plate_markers
from coupler.foam.run import foam_environment
from coupler.scene import scene_from_dict

pytestmark = pytest.mark.openfoam

TIMEOUT = 3.0  # s: the solvers' exchange timeout in these tests
ENDED_WITHIN = TIMEOUT + 15.0  # s: a refusal ends the solver within this (start-up and load)
SOLID_SCENE = SCENES / "coupled_laminar_shear.toml"


def header(kind: int, length: int, magic: bytes = MAGIC) -> bytes:
    return HEADER.pack(magic, PROTOCOL_VERSION, kind, 0, length)


def crashed(log: str) -> list[str]:
    """Signs of a crash rather than a refusal in a solver's log."""
    signs = ("Segmentation fault", "bad_alloc", "printStack", "Traceback", "sanitizer",
             "Aborted", "core dumped")
    return [s for s in signs if s in log]


def answer_of(link: SocketLink) -> str:
    """What the solver told the coupler when it gave up: its ERROR text, or 'closed'."""
    try:
        kind, _ = link.receive(timeout=ENDED_WITHIN)
    except PeerError as exc:
        return str(exc)
    except ProtocolError as exc:
        assert "closed the connection" in str(exc) or "has gone" in str(exc), exc
        return "closed"
    raise AssertionError(f"the solver answered {kind.name} instead of giving up")


# -- the fluid: pimpleFoam with the option ------------------------------------------------------

def fluid_scene(timeout: float = TIMEOUT):
    return scene_from_dict({
        "scene": {"name": "hostile-coupler"},
        "domain": {"lx": 0.25, "ly": 0.125, "lz": 1.125, "nx": 8, "ny": 4, "nz": 36},
        "flow": {"reynolds_bulk": 20.0, "initial": "laminar"},
        "time": {"end_time": 1.0, "max_courant": 0.5, "max_dt": 0.01, "initial_dt": 0.01,
                 "write_interval": 1.0},
        "plate": {"enabled": True, "height": 0.125, "iterations": 4, "markers": "coupler"},
        "exchange": {"transport": "socket", "timeout": timeout},
    })


CELLS = 8 * 4 * 36


def start_fluid(case: Path, nranks: int = 1, timeout: float = TIMEOUT) -> tuple[FluidPeer,
                                                                               Markers]:
    scene = fluid_scene(timeout)
    write_case(scene, case, nranks=nranks)
    fluid = FluidPeer(case, nranks=nranks)
    fluid.start()
    markers = plate_markers(scene)
    markers.window_steps = 2
    return fluid, markers


def markers_payload(m: Markers, **change) -> bytes:
    """A MARKERS payload of ``m`` with one array's entry changed: position=(i, d, value)."""
    arrays = {"position": m.positions.copy(), "velocity": m.velocities.copy(),
              "volume": m.volumes.copy()}
    for name, (i, d, value) in change.items():
        if arrays[name].ndim == 1:
            arrays[name][i] = value
        else:
            arrays[name][i, d] = value
    return Markers(arrays["position"], arrays["velocity"], arrays["volume"], m.active,
                   window_steps=m.window_steps).encode()


def fluid_frames(m: Markers) -> dict[str, tuple[bytes, str, list[str]]]:
    """name: (bytes on the wire, what the coupler does next, words the fluid's log must hold)."""
    n = len(m.positions)
    good = m.encode()
    return {
        "truncated": (header(Kind.MARKERS, 1000) + bytes(100), "close",
                      [("the coupler closed the connection while the fluid waited for the "
                       "MARKERS payload of frame 2 (100 of 1000 bytes arrived)")]),
        "length that lies": (header(Kind.MARKERS, 1000) + bytes(100), "stall",
                             [(f"no MARKERS payload of frame 2 from the coupler within the "
                              f"timeout of {TIMEOUT:g} s (100 of 1000 bytes arrived)")]),
        "payload of 2 GB": (header(Kind.MARKERS, 1 << 31), "stall",
                            [(f"MARKERS frame 2 from the coupler announces {1 << 31} payload "
                             "bytes, more than the"), f"8 per cell of the {CELLS}-cell mesh"]),
        "10^9 markers": (encode_frame(Kind.MARKERS, struct.pack("<iid", 10**9, 2, 0.0)),
                         "stall", [("frame 2 from the coupler: MARKERS payload announces "
                                   f"1000000000 markers, more than the {8 * CELLS}")]),
        "count that lies": (encode_frame(Kind.MARKERS, struct.pack("<i", n // 2) + good[4:]),
                            "stall", [(f"frame 2 from the coupler: MARKERS payload has "
                                      f"{len(good)} bytes; {n // 2} markers take")]),
        "NaN position": (encode_frame(Kind.MARKERS, markers_payload(m, position=(3, 1, np.nan))),
                         "stall", [("frame 2 from the coupler: MARKERS payload: the position of "
                                   "marker 3 has the component nan")]),
        "Inf velocity": (encode_frame(Kind.MARKERS, markers_payload(m, velocity=(5, 0, np.inf))),
                         "stall", ["the velocity of marker 5 has the component inf"]),
        "NaN volume": (encode_frame(Kind.MARKERS, markers_payload(m, volume=(0, 0, np.nan))),
                       "stall", ["the volume of marker 0 is nan"]),
        # finite but absurd: refused by comparisons alone (squaring 1e300 would trip the FPE trap)
        "runaway marker": (encode_frame(Kind.MARKERS, markers_payload(m, velocity=(5, 0, 1e300))),
                           "stall", [("marker 5 moves at x velocity 1e+300 U0, faster than the "
                                     "1e+06 a plate can")]),
        "far-off marker": (encode_frame(Kind.MARKERS, markers_payload(m, position=(4, 2, -1e300))),
                           "stall", ["marker 4 lies at z = -1e+300, outside"]),
        "negative volume": (encode_frame(Kind.MARKERS, markers_payload(m, volume=(0, 0, -1.0))),
                            "stall", ["marker 0 has the volume -1 (expected 0 to"]),
        "unknown kind": (header(99, 0), "stall",
                         ["frame 2 from the coupler has the unknown message kind 99"]),
        "a solid's kind": (encode_frame(Kind.LOADS, bytes(16)), "stall",
                           [("expected MARKERS or STOP from the coupler, received LOADS "
                            "(frame 2 from the coupler)")]),
        "wrong magic": (header(Kind.MARKERS, 0, magic=b"XXXX"), "stall",
                        ["without the magic 'ERSM' (got 'XXXX', frame 2 from the coupler)"]),
        "STOP with a payload": (encode_frame(Kind.STOP, b"12345"), "stall",
                                ["STOP frame 2 from the coupler carries 5 payload bytes"]),
        "silent coupler": (b"", "stall", [(f"no header of frame 2 from the coupler within the "
                                          f"timeout of {TIMEOUT:g} s (0 of 24 bytes arrived)")]),
    }


FLUID_CASES = sorted(fluid_frames(Markers(np.zeros((8, 3)), 0.0, 1.0)))


def assert_fluid_refused(fluid: FluidPeer, case: Path, words: list[str], sent_at: float) -> str:
    """The fluid gave up: ERROR to the coupler (or closed), exit 1 in time, one clear message."""
    assert fluid.link is not None
    answer = answer_of(fluid.link)  # type: ignore[arg-type]
    code = fluid.wait(ENDED_WITHIN)
    waited = time.monotonic() - sent_at
    log = (case / "log.pimpleFoam").read_text(errors="replace")
    assert code > 0, (code, log[-2000:])  # an exit with a code, not a signal
    assert waited < ENDED_WITHIN
    assert not crashed(log), log[-2000:]
    assert log.count("FOAM FATAL ERROR") == 1, log[-2000:]
    for word in words:
        assert word in log, (word, log[-2000:])
    if answer != "closed":  # the ERROR frame names the fluid and says the same
        assert "fluid (immersedBoundaryForce): " in answer and words[0] in answer, answer
    return answer


@pytest.mark.parametrize("name", FLUID_CASES)
def test_the_fluid_refuses_a_hostile_frame_with_one_clear_message(tmp_path, name):
    fluid, markers = start_fluid(tmp_path)
    with fluid:
        data, then, words = fluid_frames(markers)[name]
        assert fluid.link is not None
        sock = fluid.link.sock  # type: ignore[attr-defined]
        sent_at = time.monotonic()
        sock.sendall(data)
        if then == "close":
            sock.shutdown(socket.SHUT_WR)
        answer = assert_fluid_refused(fluid, tmp_path, words, sent_at)
        if name in ("silent coupler", "length that lies"):
            assert TIMEOUT - 1.0 < time.monotonic() - sent_at  # it waited its timeout
        if then == "stall":
            assert answer != "closed"  # the connection still worked: ERROR came first


def test_the_fluid_refuses_more_markers_than_its_first_window(tmp_path):
    fluid, markers = start_fluid(tmp_path)
    with fluid:
        fluid.send_markers(markers)
        assert len(fluid.receive_forces().forces) == len(markers.positions)
        n = len(markers.positions)
        more = Markers(np.vstack([markers.positions, markers.positions[:1]]), 0.0, 1e-3,
                       window_steps=2)
        assert fluid.link is not None
        sent_at = time.monotonic()
        fluid.link.sock.sendall(encode_frame(Kind.MARKERS, more.encode()))  # type: ignore
        assert_fluid_refused(fluid, tmp_path, [
            f"MARKERS frame 3 from the coupler announces {len(more.encode())} payload bytes",
            f"({n} markers, as many as the first window's)"], sent_at)


def test_the_fluid_refuses_a_trickled_frame_at_its_timeout(tmp_path):
    # One byte every 0.4 s: each wait is short, the frame as a whole exceeds the timeout.
    fluid, markers = start_fluid(tmp_path)
    with fluid:
        assert fluid.link is not None
        sock = fluid.link.sock  # type: ignore[attr-defined]
        frame = encode_frame(Kind.MARKERS, markers.encode())
        stop = threading.Event()

        def trickle() -> None:
            for byte in frame[:HEADER.size]:
                if stop.wait(0.4):
                    return
                try:
                    sock.send(bytes([byte]))
                except OSError:
                    return

        sender = threading.Thread(target=trickle, daemon=True)
        sent_at = time.monotonic()
        sender.start()
        try:
            assert_fluid_refused(fluid, tmp_path, [
                f"no header of frame 2 from the coupler within the timeout of {TIMEOUT:g} s"],
                sent_at)
            assert time.monotonic() - sent_at < TIMEOUT + 10.0
        finally:
            stop.set()
            sender.join(5)


def test_a_fluid_whose_coupler_comes_back_within_the_timeout_goes_on(tmp_path):
    fluid, markers = start_fluid(tmp_path)
    with fluid:
        time.sleep(TIMEOUT / 2)  # the coupler is away, then back in time
        fluid.send_markers(markers)
        forces = fluid.receive_forces()
        assert forces.steps == 2 and np.isfinite(forces.forces).all()
        assert fluid.stop() == 0


def _processes_in(folder: Path) -> list[int]:
    """Processes whose working directory is ``folder`` (the ranks of a case)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if Path(os.readlink(entry / "cwd")) == folder.resolve():
                    pids.append(int(entry.name))
            except OSError:
                pass
    return pids


@pytest.mark.mpi
def test_a_refusal_on_the_master_rank_ends_every_rank(tmp_path):
    fluid, markers = start_fluid(tmp_path, nranks=2)
    with fluid:
        assert fluid.hello is not None and fluid.hello.ranks == 2
        assert fluid.link is not None
        sent_at = time.monotonic()
        fluid.link.sock.sendall(  # type: ignore[attr-defined]
            encode_frame(Kind.MARKERS, markers_payload(markers, position=(3, 1, np.nan))))
        assert_fluid_refused(fluid, tmp_path, [("the position of marker 3 has the component "
                                               "nan")], sent_at)
    assert not _processes_in(tmp_path)  # no rank left behind


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far [s] (/proc/PID/stat)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


@pytest.mark.mpi
def test_the_ranks_wait_for_the_coupler_asleep(tmp_path):
    """While the master rank waits for the coupler's markers (in a serial window, the solid's
    and the coupler's turn), every rank waits without spinning and leaves the cores to them:
    over 2 s of waiting each rank uses under a quarter of a core (a rank spinning in an MPI
    broadcast, as before, used most of one)."""
    fluid, markers = start_fluid(tmp_path, nranks=2, timeout=30.0)
    with fluid:
        ranks = [p for p in _processes_in(tmp_path)
                 if Path(f"/proc/{p}/comm").read_text().strip() == "pimpleFoam"]
        assert len(ranks) == 2
        time.sleep(1.5)  # past the handshake: both ranks reach the first window's wait
        before, start = [_cpu_seconds(p) for p in ranks], time.monotonic()
        time.sleep(2.0)
        wall = time.monotonic() - start
        used = [_cpu_seconds(p) - b for p, b in zip(ranks, before, strict=True)]
        assert max(used) < 0.25 * wall, f"CPU seconds of the waiting ranks over {wall:.2f} s: {used}"
        fluid.send_markers(markers)  # and the run goes on
        forces = fluid.receive_forces()
        assert forces.steps == 2 and np.isfinite(forces.forces).all()
        assert fluid.stop() == 0


# -- the solid server -----------------------------------------------------------------------

class SolidServer:
    """The real solid process of a small coupled case, and the test as its coupler."""

    def __init__(self, case: Path, timeout: float = TIMEOUT) -> None:
        raw = shipped_raw(SOLID_SCENE.name)
        raw["exchange"] = {"timeout": timeout}
        scene = scene_from_dict(raw)
        write_case(scene, case)
        self.case = case
        address = case / Path(scene["exchange"]["address"]).parent / "solid.sock"
        self.listener = SocketListener(address, timeout=30)
        self.log = case / "log.solid"
        with self.log.open("w") as log:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "coupler.coupling.solid_process", str(case)],
                stdout=log, stderr=subprocess.STDOUT, env=foam_environment())
        self.link = self.listener.accept(peer="solid", alive=lambda: self.proc.poll() is None)
        self.hello = Hello.decode(self.link.expect(Kind.HELLO))  # type: ignore[arg-type]
        self.link.send(Kind.HELLO, Hello(Hello.ROLE_COUPLER, 1, 0.0, "test").encode())
        self.n = int(self.log.read_text().split("[solid] ")[1].split()[0])

    def loads(self, n: int | None = None, duration: float = 0.01, added: bool = True) -> Loads:
        n = self.n if n is None else n
        rho = np.full(n, 10.0) if added else None
        b = np.zeros((n, 3))
        b[:, 0] = 1e-3  # along the flow (the plate is plane strain: no load across it)
        return Loads(duration, b, rho)

    def close(self) -> None:
        self.link.close()
        self.listener.close()
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(10)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def loads_payload(loads: Loads, **change) -> bytes:
    """A LOADS payload with one field changed: count=, duration=, load=(i, d, v), added=(i, v)."""
    payload = bytearray(loads.encode())
    if "count" in change:
        payload[0:4] = struct.pack("<i", change["count"])
    if "duration" in change:
        payload[8:16] = struct.pack("<d", change["duration"])
    if "load" in change:
        i, d, v = change["load"]
        payload[16 + 8 * (3 * i + d):24 + 8 * (3 * i + d)] = struct.pack("<d", v)
    if "added" in change:
        i, v = change["added"]
        start = 16 + 24 * len(loads.loads) + 8 * i
        payload[start:start + 8] = struct.pack("<d", v)
    return bytes(payload)


def solid_frames(server: SolidServer) -> dict[str, tuple[bytes, str, list[str]]]:
    """name: (bytes on the wire, what the coupler does next, words the solid's log must hold).

    Next: "close" its end, "stall" (the solid refuses the frame: ERROR), or "timeout" (the
    solid waits its timeout, then ends and closes).
    """
    good = server.loads()
    return {
        "truncated": (header(Kind.LOADS, 1000) + bytes(100), "close",
                      [("the coupler closed the connection while the solid waited for a LOADS "
                       "payload")]),
        "length that lies": (header(Kind.LOADS, 1000) + bytes(100), "timeout",
                             [f"no LOADS payload from the coupler within {TIMEOUT:g} s"]),
        "payload of 2 GB": (header(Kind.LOADS, 1 << 31), "stall",
                            [(f"frame from the coupler: LOADS frame announces {1 << 31} payload "
                             "bytes, more than the")]),
        "count that lies": (encode_frame(Kind.LOADS, loads_payload(good, count=10**9)), "stall",
                            ["LOADS from the coupler: LOADS payload too short"]),
        "wrong particle count": (encode_frame(Kind.LOADS, server.loads(server.n - 1).encode()),
                                 "stall", [(f"LOADS for {server.n - 1} particles; the solid has "
                                           f"{server.n}")]),
        "NaN load": (encode_frame(Kind.LOADS, loads_payload(good, load=(5, 2, np.nan))), "stall",
                     ["LOADS from the coupler: the load on particle 5 is nan"]),
        "Inf added density": (encode_frame(Kind.LOADS, loads_payload(good, added=(2, np.inf))),
                              "stall", [("LOADS from the coupler: the added density of particle "
                                        "2 is inf")]),
        "NaN duration": (encode_frame(Kind.LOADS, loads_payload(good, duration=np.nan)), "stall",
                         ["LOADS from the coupler: the window duration is nan s"]),
        "endless duration": (encode_frame(Kind.LOADS, loads_payload(good, duration=1e300)),
                             "stall", ["exceeds 100 of the case's longest windows"]),
        "unknown kind": (header(99, 0), "stall",
                         ["frame from the coupler: unknown message kind 99"]),
        "a fluid's kind": (encode_frame(Kind.MARKERS, bytes(16)), "stall",
                           ["the solid does not take MARKERS"]),
        "wrong magic": (header(Kind.LOADS, 0, magic=b"XXXX"), "stall",
                        ["frame from the coupler: frame without the magic 'ERSM'"]),
        "STOP with a payload": (encode_frame(Kind.STOP, b"12345"), "stall",
                                ["STOP from the coupler carries 5 payload bytes"]),
        "SAVE not UTF-8": (encode_frame(Kind.SAVE, b"\xff\xfe.h5"), "stall",
                           ["SAVE from the coupler: the checkpoint path is not UTF-8"]),
        "silent coupler": (b"", "timeout", [(f"no frame header from the coupler within "
                                            f"{TIMEOUT:g} s")]),
    }


SOLID_CASES = ["truncated", "length that lies", "payload of 2 GB", "count that lies",
               "wrong particle count", "NaN load", "Inf added density", "NaN duration",
               "endless duration", "unknown kind", "a fluid's kind", "wrong magic",
               "STOP with a payload", "SAVE not UTF-8", "silent coupler"]


def assert_solid_refused(server: SolidServer, words: list[str], sent_at: float) -> str:
    answer = answer_of(server.link)
    code = server.proc.wait(ENDED_WITHIN)
    log = server.log.read_text(errors="replace")
    assert code == 1, (code, log)
    assert time.monotonic() - sent_at < ENDED_WITHIN
    assert not crashed(log), log
    refusals = [line for line in log.splitlines() if line.startswith("[solid] ")][1:]
    assert len(refusals) == 1, log  # one message (after the start-up line)
    for word in words:
        assert word in refusals[0], (word, log)
    if answer != "closed":
        assert answer.startswith("the solid reported an error: solid: "), answer
    return answer


@pytest.mark.parametrize("name", SOLID_CASES)
def test_the_solid_refuses_a_hostile_frame_with_one_clear_message(tmp_path, name):
    with SolidServer(tmp_path) as server:
        data, then, words = solid_frames(server)[name]
        sent_at = time.monotonic()
        server.link.sock.sendall(data)
        if then == "close":
            server.link.sock.shutdown(socket.SHUT_WR)
        answer = assert_solid_refused(server, words, sent_at)
        if then == "stall":  # a refused frame: ERROR first (a timeout just ends, and closes)
            assert answer != "closed" and words[-1] in answer, answer
        if then == "timeout":
            assert TIMEOUT - 1.0 < time.monotonic() - sent_at


def test_a_checkpoint_the_solid_cannot_write_is_an_error_and_keeps_the_earlier_ones(tmp_path):
    with SolidServer(tmp_path / "case") as server:
        earlier = tmp_path / "solid_10.h5"
        server.link.send(Kind.SAVE, str(earlier).encode())
        assert server.link.expect(Kind.SAVE) == b""
        before = earlier.read_bytes()
        blocked = tmp_path / "not_a_folder"
        blocked.write_text("a file where the checkpoint folder should be")
        target = blocked / "solid_20.h5"
        sent_at = time.monotonic()
        server.link.send(Kind.SAVE, str(target).encode())
        answer = assert_solid_refused(server, [f"cannot write the checkpoint {target}: "],
                                      sent_at)
        assert answer.startswith(f"the solid reported an error: solid: cannot write the "
                                 f"checkpoint {target}: "), answer
    assert earlier.read_bytes() == before
    with h5py.File(earlier) as f:
        assert "state" in f


def test_a_solid_whose_coupler_comes_back_within_the_timeout_goes_on(tmp_path):
    with SolidServer(tmp_path) as server:
        time.sleep(TIMEOUT / 2)
        loads = server.loads()
        server.link.send(Kind.LOADS, loads.parts())
        state = server.link.expect(Kind.STATE, State.decode)
        assert state.positions.shape == (server.n, 3) and np.isfinite(state.positions).all()
        server.link.send(Kind.STOP)
        assert server.link.receive(timeout=10)[0] == Kind.BYE
        assert server.proc.wait(10) == 0
