"""Hostile peers against the coupler's end of the exchange: every malformed frame ends in one
clear ProtocolError that names the peer and the frame, within the timeout, without reading more
than the receiver expects; a peer that stops answering times out, one that comes back in time is
heard. The peers are real processes writing raw bytes to a real socket or exchange folder."""

from __future__ import annotations

import os
import signal
import stat
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from coupler.exchange.protocol import (
    HEADER,
    MAGIC,
    PROTOCOL_VERSION,
    Kind,
    ProtocolError,
    State,
    encode_frame,
)
from coupler.exchange.transport import FileLink, SocketListener

TIMEOUT = 3.0  # s: each receive's limit in these tests; every case must end well inside it

PEER = r"""
import socket, sys, time
path, data, then = sys.argv[1], bytes.fromhex(sys.argv[2]), sys.argv[3]
s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
s.connect(path)
if then == "late":  # connected; answers a second later
    time.sleep(1.0)
s.sendall(data)
if then == "stall":
    time.sleep(30)
elif then == "listen":  # read what the coupler answers (its ERROR frame), print its kind
    s.settimeout(10)
    head = s.recv(24)
    print(int.from_bytes(head[8:12], "little") if len(head) == 24 else -1, flush=True)
s.close()
"""


def header(kind: int, length: int, magic: bytes = MAGIC, version: int = PROTOCOL_VERSION) -> bytes:
    return HEADER.pack(magic, version, kind, 0, length)


def state_payload(n: int, claimed: int | None = None) -> bytes:
    """A STATE payload for n particles whose count field says ``claimed``."""
    s = State(0.1, 3, np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n), np.zeros(n, bool),
              np.zeros((0, 2), int), np.zeros((0, 3)))
    payload = s.encode()
    if claimed is not None:
        payload = struct.pack("<i", claimed) + payload[4:]
    return payload


def socket_peer(tmp_path, data: bytes, then: str = "close"):
    listener = SocketListener(tmp_path / "exchange" / "solid.sock", timeout=TIMEOUT)
    proc = subprocess.Popen([sys.executable, "-c", PEER, str(listener.path), data.hex(), then],
                            stdout=subprocess.PIPE, text=True)
    link = listener.accept(peer="solid", alive=lambda: proc.poll() is None)
    return listener, link, proc


def receive_error(link, expect=None) -> tuple[str, float]:
    t0 = time.monotonic()
    with pytest.raises(ProtocolError) as err:
        if expect is None:
            link.receive()
        else:
            link.expect(*expect)
    return str(err.value), time.monotonic() - t0


HOSTILE = {
    # name: (bytes on the wire, what the peer does next, words the message must hold)
    "truncated": (header(Kind.STATE, 1000) + b"\0" * 100, "close",
                  ["solid closed the connection while the coupler waited for a STATE payload"]),
    "length that lies": (header(Kind.STATE, 1000) + b"\0" * 100, "stall",
                         ["no STATE payload from the solid within"]),
    "unknown kind": (header(99, 0), "listen", ["frame from the solid", "unknown message kind 99"]),
    "wrong magic": (header(Kind.STATE, 0, magic=b"XXXX"), "listen", ["frame from the solid",
                                                                      "magic"]),
    "oversized": (header(Kind.STATE, 1 << 30), "listen", ["frame from the solid", "STATE",
                                                          str(1 << 30), "expects"]),
}


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_a_hostile_frame_on_the_socket_ends_with_one_clear_error(tmp_path, case):
    data, then, words = HOSTILE[case]
    listener, link, proc = socket_peer(tmp_path, data, then)
    link.max_payload = 1 << 20  # this receiver expects at most 1 MiB
    try:
        message, waited = receive_error(link)
    finally:
        link.close()
        listener.close()
    for word in words:
        assert word in message, message
    assert waited < TIMEOUT + 1.0
    if then == "listen":  # the coupler told the peer it gives up, before raising
        assert proc.communicate(timeout=10)[0].strip() == str(int(Kind.ERROR))
    proc.kill()
    proc.wait()


def test_counts_that_do_not_match_the_payload_are_refused_naming_the_frame(tmp_path):
    data = state_payload(5, claimed=10)
    listener, link, proc = socket_peer(tmp_path, header(Kind.STATE, len(data)) + data,
                                          "listen")
    try:
        message, _ = receive_error(link, (Kind.STATE, State.decode))
    finally:
        link.close()
        listener.close()
    assert "STATE from the solid" in message and "too short" in message, message
    assert proc.communicate(timeout=10)[0].strip() == str(int(Kind.ERROR))


def test_an_unexpected_kind_is_refused_naming_both(tmp_path):
    listener, link, proc = socket_peer(tmp_path, header(Kind.BYE, 0), "listen")
    try:
        message, _ = receive_error(link, (Kind.STATE, State.decode))
    finally:
        link.close()
        listener.close()
    assert message == "expected STATE from the solid, received BYE"
    proc.communicate(timeout=10)


def test_a_stopped_peer_times_out_and_one_that_comes_back_in_time_is_heard(tmp_path):
    payload = state_payload(4)
    frame = header(Kind.STATE, len(payload)) + payload
    # The peer connects, then answers a second later; SIGSTOP holds it. Held for good: a
    # timeout that names the peer and the frame. Released (SIGCONT) before the timeout: the
    # frame arrives whole.
    for release in (False, True):
        listener = SocketListener(tmp_path / f"x{release}" / "solid.sock", timeout=TIMEOUT)
        proc = subprocess.Popen([sys.executable, "-c", PEER, str(listener.path), frame.hex(),
                                 "late"])
        link = listener.accept(peer="solid")
        time.sleep(0.3)
        os.kill(proc.pid, signal.SIGSTOP)
        try:
            if release:
                os.kill(proc.pid, signal.SIGCONT)
                state = link.expect(Kind.STATE, State.decode)
                assert len(state.positions) == 4
            else:
                message, waited = receive_error(link)
                assert message == f"no frame header from the solid within {TIMEOUT:g} s"
                assert TIMEOUT - 0.5 < waited < TIMEOUT + 1.0
        finally:
            os.kill(proc.pid, signal.SIGCONT)
            proc.kill()
            proc.wait()
            link.close()
            listener.close()


def write_frame_as_peer(folder: Path, name: str, data: bytes) -> None:
    code = ("import os, sys; p = sys.argv[1]; open(p + '.tmp', 'wb').write(sys.stdin.buffer."
            "read()); os.replace(p + '.tmp', p)")
    subprocess.run([sys.executable, "-c", code, str(folder / name)], input=data, check=True,
                   timeout=30)


@pytest.mark.parametrize("case", ["length that lies", "unknown kind", "oversized"])
def test_a_hostile_frame_file_ends_with_one_clear_error(tmp_path, case):
    data = {"length that lies": header(Kind.STATE, 1000) + b"\0" * 100,
            "unknown kind": header(99, 0),
            "oversized": header(Kind.STATE, 1 << 30) + b"\0" * (2 << 20)}[case]
    link = FileLink(tmp_path / "exchange", me="coupler", peer="solid", timeout=TIMEOUT)
    link.max_payload = 1 << 20
    write_frame_as_peer(link.dir, "solid_to_coupler.0.frame", data)
    message, waited = receive_error(link)
    assert "solid_to_coupler.0.frame from the solid" in message, message
    assert waited < 1.0
    assert {"length that lies": "its header says 1000", "unknown kind": "unknown message kind",
            "oversized": "this receiver expects"}[case] in message
    answer = link.dir / "coupler_to_solid.0.frame"  # the coupler's ERROR for the peer
    assert answer.read_bytes()[8:12] == struct.pack("<I", Kind.ERROR)


def test_exchange_files_and_sockets_are_owner_only(tmp_path):
    folder = tmp_path / "exchange"
    folder.mkdir(mode=0o755)
    folder.chmod(0o755)  # a folder that was there, open to others
    link = FileLink(folder, me="coupler", peer="solid", timeout=TIMEOUT)
    link.send(Kind.STOP)
    for path in (folder, folder / "coupler.pid", folder / "coupler_to_solid.0.frame"):
        assert stat.S_IMODE(path.stat().st_mode) & 0o077 == 0, (path, oct(path.stat().st_mode))
    listener = SocketListener(tmp_path / "sock" / "fluid.sock", timeout=TIMEOUT)
    try:
        assert stat.S_IMODE(listener.path.stat().st_mode) == 0o600
        assert stat.S_IMODE(listener.path.parent.stat().st_mode) == 0o700
    finally:
        listener.close()


def test_a_frame_within_the_limit_still_passes(tmp_path):
    payload = state_payload(1000)
    listener, link, proc = socket_peer(tmp_path, encode_frame(Kind.STATE, payload))
    link.max_payload = len(payload)  # exactly what is expected
    try:
        state = link.expect(Kind.STATE, State.decode)
    finally:
        link.close()
        listener.close()
        proc.wait(10)
    assert state.positions.shape == (1000, 3)
