"""Fuzz the exchange's three receivers with malformed frames: seeded, bounded, loopback only.

Every frame is a mutation of a valid frame of the end's protocol (truncation, bit flips, a lying
payload length, a random kind or version, a huge or negative count, NaN/Inf or absurd numbers in
the arrays, trailing bytes, or garbage), written to a real Unix socket after the handshake:

- ``coupler``: the coupler's :class:`~coupler.exchange.transport.Link` expecting FORCES,
  STATE or HELLO from a hostile peer process (one long-lived process connecting once per frame);
- ``solid``: the real solid server (``python -m coupler.coupling.solid_process``) of the
  ``coupled_laminar_shear`` case receiving LOADS, SAVE and STOP; a process serves frames until
  one ends it;
- ``echo``: ``ibmExchangeEcho``, the option's receive without a flow solve (couplerLink and
  markersReceiver, the code the option runs), receiving MARKERS and STOP; one start per frame;
- ``fluid``: real ``pimpleFoam`` with the option in coupler mode, one start per frame (slower,
  so fewer frames).

Outcomes per frame: ``accepted`` (a frame that is still valid, answered as usual), ``refused``
(ERROR to the coupler, then exit 1 with one message), ``ended`` (exit 1 with one message and a
closed socket: the fuzz closed its end, or the receiver timed out), for the coupler's end
``refused``, ``timeout`` and ``closed`` (a ProtocolError naming the peer and the frame); and the
failures ``crash`` (a signal, a traceback, a sanitizer report, std::bad_alloc, or a ProtocolError
that is not one), ``unclear`` (not exactly one message) and ``hang`` (not ended within the
receiver's timeout plus a margin). The script exits 1 if any frame failed.

SAVE paths stay relative and inside the scratch folder (the solid runs there), so that mutated
paths cannot write elsewhere.

Usage::

    python benchmarks/fuzz_exchange.py [--seed 0] [--coupler 3000] [--echo 1500] [--solid 150] \
        [--fluid 400] [--budget 300] [--out benchmarks/results/fuzz_exchange.json]

About 10 minutes on 2 busy cores with the defaults; each end stops at its frame count or its
budget, whichever comes first, and the JSON says how many frames each end received.
"""

from __future__ import annotations

import argparse
import json
import shutil
import socket
import struct
import subprocess
import sys
import tempfile
import time
import tomllib
from collections import Counter
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

from coupler.exchange.protocol import (
    HEADER,
    Forces,
    Hello,
    Kind,
    Loads,
    PeerError,
    ProtocolError,
    State,
    encode_frame,
)
from coupler.exchange.transport import SocketLink, SocketListener
from coupler.foam.case import write_case
from coupler.foam.rigid_plate import plate_markers
from coupler.foam.run import foam_environment, prepare_fluid
from coupler.scene import scene_from_dict

TIMEOUT = {"coupler": 0.3, "echo": 0.5, "solid": 1.0, "fluid": 1.0}
"""Each receiver's exchange timeout in the fuzz [s] (short: lying lengths wait it out)."""
MARGIN = 8.0  # s: a receiver not ended this long after its timeout hangs
CRASH_SIGNS = ("Segmentation fault", "bad_alloc", "printStack", "Traceback", "Sanitizer",
               "sanitizer", "core dumped", "Aborted")
SOLID_SCENE = ROOT / "workflows" / "scenes" / "coupled_laminar_shear.toml"


# -- mutations ------------------------------------------------------------------------------

class Template:
    """A valid frame and where its payload's count and float64 arrays are."""

    def __init__(self, kind: Kind, payload: bytes, floats: tuple[int, int] = (0, 0),
                 counted: bool = True) -> None:
        self.kind, self.payload = kind, payload
        self.frame = encode_frame(kind, payload)
        self.floats = floats  # payload byte range holding float64 values
        self.counted = counted  # the payload starts with an int32 count


def mutate(rng: np.random.Generator, t: Template) -> tuple[str, bytes]:
    """One mutation of ``t``'s frame: (its name, the bytes on the wire)."""
    frame = bytearray(t.frame)
    name = str(rng.choice(["valid", "truncate", "flip", "header flip", "lying length", "kind",
                           "version", "count", "nonfinite", "absurd number", "trailing",
                           "garbage"],
                          p=[.04, .12, .12, .08, .12, .08, .04, .1, .1, .08, .04, .08]))
    h = HEADER.size
    if name == "truncate":
        frame = frame[:int(rng.integers(0, len(frame)))]
    elif name in ("flip", "header flip"):
        span = h if name == "header flip" else len(frame)
        for _ in range(int(rng.integers(1, 9))):
            bit = int(rng.integers(0, 8 * span))
            frame[bit // 8] ^= 1 << (bit % 8)
    elif name == "lying length":
        n = len(t.payload)
        lengths = [0, max(n - 1, 0), n + 1, n + int(rng.integers(2, 5000)),
                   int(rng.integers(0, 1 << 31)), 1 << 31, (1 << 31) + 1, 1 << 63, (1 << 64) - 1]
        length = lengths[int(rng.integers(0, len(lengths)))]  # exact ints, not numpy's
        frame[16:24] = struct.pack("<Q", length)
    elif name == "kind":
        kind = int(rng.integers(0, 13)) if rng.random() < 0.8 else int(rng.integers(0, 1 << 32))
        frame[8:12] = struct.pack("<I", kind)
    elif name == "version":
        versions = [0, 1, 3, 1 << 31, (1 << 32) - 1]
        frame[4:8] = struct.pack("<I", versions[int(rng.integers(0, len(versions)))])
    elif name == "count" and t.counted and len(t.payload) >= 4:
        counts = [-1, -(1 << 31), (1 << 31) - 1, 10**9, 10**6, 0, int(rng.integers(-1000, 100000))]
        count = counts[int(rng.integers(0, len(counts)))]
        frame[h:h + 4] = struct.pack("<i", count)
    elif name in ("nonfinite", "absurd number") and t.floats[1] > t.floats[0]:
        values = ([np.nan, np.inf, -np.inf] if name == "nonfinite"
                  else [1e300, -1e300, 1e30, -1e30, 5e-324, 1e12])
        for _ in range(int(rng.integers(1, 4))):
            slot = int(rng.integers(t.floats[0] // 8, t.floats[1] // 8))
            frame[h + 8 * slot:h + 8 * slot + 8] = struct.pack("<d", float(rng.choice(values)))
    elif name == "trailing":
        frame += rng.bytes(int(rng.integers(1, 64)))
    elif name == "garbage":
        garbage = bytearray(rng.bytes(int(rng.integers(0, 200))))
        if rng.random() < 0.5 and len(garbage) >= h:  # a plausible header, then anything
            garbage[:8] = t.frame[:8]
        frame = garbage
    elif name != "valid":
        name = "valid"  # a template without counts or floats: sent as it is
    return name, bytes(frame)


def then_for(rng: np.random.Generator, name: str) -> str:
    """After the frame the fuzz closes its sending side ('close') or waits ('hold')."""
    return "close" if rng.random() < (0.5 if name == "truncate" else 0.15) else "hold"


class Tally:
    """Outcome counts of one end, and the failures' details."""

    FAILURES = ("crash", "unclear", "hang")

    def __init__(self, end: str, command: str) -> None:
        self.end, self.command = end, command
        self.outcomes: Counter[str] = Counter()
        self.by_mutation: dict[str, Counter[str]] = {}
        self.findings: list[dict] = []
        self.t0 = time.monotonic()

    def add(self, mutation: str, outcome: str, data: bytes, detail: str = "") -> None:
        self.outcomes[outcome] += 1
        self.by_mutation.setdefault(mutation, Counter())[outcome] += 1
        if outcome in self.FAILURES and len(self.findings) < 20:
            self.findings.append({"mutation": mutation, "outcome": outcome,
                                  "frame_head_hex": data[:64].hex(), "detail": detail[-1500:]})

    def result(self) -> dict:
        n = sum(self.outcomes.values())
        return {"frames": n, "outcomes": dict(sorted(self.outcomes.items())),
                "failures": sum(self.outcomes[f] for f in self.FAILURES),
                "by_mutation": {k: dict(sorted(v.items()))
                                for k, v in sorted(self.by_mutation.items())},
                "wall_s": round(time.monotonic() - self.t0, 1), "timeout_s": TIMEOUT[self.end],
                "command": self.command, "findings": self.findings}


# -- the coupler's end ----------------------------------------------------------------------

PEER = r"""
import socket, sys
held = None
for line in sys.stdin:
    path, data, then = line.split()
    if held is not None:
        held.close()
        held = None
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    s.connect(path)
    try:
        s.sendall(bytes.fromhex(data) if data != "-" else b"")
    except OSError:
        pass
    if then == "close":
        s.close()
    else:
        held = s
    print("sent", flush=True)
"""


def coupler_templates(rng: np.random.Generator) -> list[tuple[Template, str, Callable]]:
    n, nb = 50, 3
    forces = Forces(5, 1.0, 0.05, np.ones(3), 1e-3, rng.normal(size=(n, 3)))
    state = State(1.0, 4, rng.normal(size=(n, 3)), rng.normal(size=(n, 3)), rng.random(n),
                  np.zeros(n, bool), rng.integers(0, n, (nb, 2)), rng.normal(size=(nb, 3)),
                  1.0, 2.0)
    hello = Hello(Hello.ROLE_FLUID, 2, 0.0, "pimpleFoam")
    fp, sp = forces.encode(), state.encode()
    return [(Template(Kind.FORCES, fp, (16, len(fp))), "fluid", Forces.decode),
            (Template(Kind.STATE, sp, (16, 16 + 56 * n)), "solid", State.decode),
            (Template(Kind.HELLO, hello.encode(), (8, 16), counted=False), "fluid",
             Hello.decode)]


def fuzz_coupler(count: int, rng: np.random.Generator, budget: float, scratch: Path) -> dict:
    tally = Tally("coupler", "Link.expect(kind, decode) on a SocketLink; max_payload = the "
                  "valid payload's size; hostile peer: a python process writing raw bytes")
    listener = SocketListener(scratch / "coupler" / "x.sock", timeout=10)
    peer = subprocess.Popen([sys.executable, "-c", PEER], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True)
    templates = coupler_templates(rng)
    try:
        for _ in range(count):
            if time.monotonic() - tally.t0 > budget:
                break
            template, role, decode = templates[int(rng.integers(0, len(templates)))]
            mutation, data = mutate(rng, template)
            then = then_for(rng, mutation)
            assert peer.stdin is not None and peer.stdout is not None
            peer.stdin.write(f"{listener.path} {data.hex() or '-'} {then}\n")
            peer.stdin.flush()
            link = listener.accept(peer=role, timeout=10)
            peer.stdout.readline()
            link.max_payload = len(template.payload)
            start = time.monotonic()
            detail = ""
            try:
                link.expect(template.kind, decode, timeout=TIMEOUT["coupler"])
                outcome = "accepted"
            except PeerError as exc:
                outcome, detail = "refused", str(exc)
            except ProtocolError as exc:
                detail = str(exc)
                outcome = ("timeout" if "within" in detail else
                           "closed" if "closed the connection" in detail or "has gone" in detail
                           else "refused")
                if f"the {role}" not in detail and f"from the {role}" not in detail:
                    outcome = "unclear"  # a refusal must name the peer
            except Exception as exc:  # noqa: BLE001 - what the fuzz is for
                outcome, detail = "crash", f"{type(exc).__name__}: {exc}"
            if time.monotonic() - start > TIMEOUT["coupler"] + MARGIN:
                outcome = "hang"
            link.close()
            tally.add(mutation, outcome, data, detail)
    finally:
        assert peer.stdin is not None
        peer.stdin.close()
        peer.wait(10)
        listener.close()
    return tally.result()


# -- the solver ends: common observation ----------------------------------------------------

def _messages(log: str, end: str) -> int:
    if end == "solid":
        return max(0, sum(line.startswith("[solid] ") for line in log.splitlines()) - 1)
    return log.count("FOAM FATAL ERROR")


def _answer(link: SocketLink, wait: float) -> tuple[str, object]:
    """The solver's next frame: ('frame', (kind, payload)), ('error', text), ('closed', text)
    or ('silent', text) when nothing came within ``wait``."""
    try:
        return "frame", link.receive(timeout=wait)
    except PeerError as exc:
        return "error", str(exc)
    except ProtocolError as exc:
        text = str(exc)
        return ("silent" if "within" in text else "closed"), text


def _ended(proc: subprocess.Popen, log_path: Path, end: str, answer: str) -> tuple[str, str]:
    """Classify a solver that should be ending: wait for it, read its log."""
    try:
        code = proc.wait(TIMEOUT[end] + MARGIN)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        return "hang", log_path.read_text(errors="replace")[-1500:]
    log = log_path.read_text(errors="replace")
    signs = [s for s in CRASH_SIGNS if s in log]
    if code < 0 or signs:
        return "crash", f"exit {code}, {signs}: {log[-1500:]}"
    if code == 0:
        return "accepted", ""
    if _messages(log, end) != 1:
        return "unclear", f"exit {code}, {_messages(log, end)} messages: {log[-1500:]}"
    return ("refused" if answer == "error" else "ended"), ""


# -- the solid server -----------------------------------------------------------------------

def solid_templates(n: int, rng: np.random.Generator) -> list[Template]:
    b = np.zeros((n, 3))
    b[:, 0] = rng.normal(scale=1e-3, size=n)  # plane strain: no load across the plate
    with_added = Loads(0.05, b, np.full(n, 5.0)).encode()
    plain = Loads(0.05, b).encode()
    return [Template(Kind.LOADS, with_added, (8, len(with_added))),
            Template(Kind.LOADS, plain, (8, len(plain))),
            Template(Kind.SAVE, b"checkpoints/solid_1.h5", counted=False),
            Template(Kind.STOP, b"", counted=False)]


def _save_escapes(data: bytes) -> bool:
    """Whether a frame could make the solid write outside its scratch folder."""
    text = data[HEADER.size:].decode(errors="replace")
    return text.startswith(("/", "~")) or ".." in text


def fuzz_solid(count: int, rng: np.random.Generator, budget: float, scratch: Path) -> dict:
    tally = Tally("solid", "python -m coupler.coupling.solid_process CASE (coupled_laminar_shear, "
                  "exchange timeout 1 s), run in a scratch folder; the fuzz as its coupler")
    raw = tomllib.loads(SOLID_SCENE.read_text())
    raw["exchange"] = {"timeout": TIMEOUT["solid"]}
    scene = scene_from_dict(raw)
    work = scratch / "solid"
    case = work / "case"
    write_case(scene, case)
    (work / "checkpoints").mkdir()
    address = case / "exchange" / "solid.sock"
    proc: subprocess.Popen | None = None
    link: SocketLink | None = None
    listener = SocketListener(address, timeout=30)
    log_path = work / "log.solid"
    templates: list[Template] = []
    try:
        for _ in range(count):
            if time.monotonic() - tally.t0 > budget:
                break
            if proc is None:
                log = log_path.open("w")
                proc = subprocess.Popen(
                    [sys.executable, "-m", "coupler.coupling.solid_process", str(case)],
                    cwd=work, stdout=log, stderr=subprocess.STDOUT, env=foam_environment())
                log.close()
                link = listener.accept(peer="solid", alive=lambda p=proc: p.poll() is None)
                link.expect(Kind.HELLO, Hello.decode)
                link.send(Kind.HELLO, Hello(Hello.ROLE_COUPLER, 1, 0.0, "fuzz").encode())
                if not templates:
                    n = int(log_path.read_text().split("[solid] ")[1].split()[0])
                    templates = solid_templates(n, rng)
            assert link is not None
            template = templates[int(rng.integers(0, len(templates)))]
            mutation, data = mutate(rng, template)
            while data[8:12] == struct.pack("<I", Kind.SAVE) and _save_escapes(data):
                mutation, data = mutate(rng, template)
            then = then_for(rng, mutation)
            _send(link, data, then)
            answer, what = _answer(link, TIMEOUT["solid"] + MARGIN)
            if answer == "frame" and then == "hold":
                kind = what[0]  # type: ignore[index]
                tally.add(mutation, "accepted", data)
                if kind == Kind.BYE:  # a valid STOP
                    outcome, detail = _ended(proc, log_path, "solid", answer)
                    if outcome != "accepted":
                        tally.add(mutation, outcome, data, detail)
                    link.close()
                    proc = None
                continue
            if answer == "silent":
                proc.kill()
                outcome, detail = "hang", str(what)
                proc.wait()
            else:
                outcome, detail = _ended(proc, log_path, "solid", answer)
                if answer == "frame" and outcome == "ended":
                    outcome = "accepted"  # answered, then ended at the fuzz's close: both fine
            tally.add(mutation, outcome, data, detail)
            link.close()
            proc = None
    finally:
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait()
        if link is not None:
            link.close()
        listener.close()
    return tally.result()


# -- the fluid's receive: ibmExchangeEcho and pimpleFoam --------------------------------------

def fluid_scene():
    return scene_from_dict({
        "scene": {"name": "fuzz-exchange"},
        "domain": {"lx": 0.25, "ly": 0.125, "lz": 1.125, "nx": 8, "ny": 4, "nz": 36},
        "flow": {"reynolds_bulk": 20.0, "initial": "laminar"},
        "time": {"end_time": 0.1, "max_courant": 0.5, "max_dt": 0.01, "initial_dt": 0.01,
                 "write_interval": 1.0},
        "plate": {"enabled": True, "height": 0.125, "iterations": 4, "markers": "coupler"},
        "exchange": {"transport": "socket", "timeout": TIMEOUT["fluid"]},
    })


def fluid_templates(rng: np.random.Generator) -> list[Template]:
    m = plate_markers(fluid_scene())
    m.window_steps = 2
    m.velocities = np.ascontiguousarray(rng.normal(scale=1e-3, size=m.positions.shape))
    payload = m.encode()
    n = len(m.positions)
    return [Template(Kind.MARKERS, payload, (8, 16 + 56 * n))] * 4 + \
        [Template(Kind.STOP, b"", counted=False)]


def _send(link: SocketLink, data: bytes, then: str) -> None:
    """Put a mutated frame on the wire; ``then == "close"`` ends our side after it (a peer
    that has gone already is part of the game)."""
    try:
        link.sock.sendall(data)
        if then == "close":
            link.sock.shutdown(socket.SHUT_WR)
    except OSError:
        pass


def _serve_fluid_frame(tally: Tally, end: str, rng: np.random.Generator,
                       templates: list[Template], link: SocketLink,
                       proc: subprocess.Popen, log_path: Path) -> None:
    """After the handshake: one mutated frame, then what the fluid does with it."""
    template = templates[int(rng.integers(0, len(templates)))]
    mutation, data = mutate(rng, template)
    then = then_for(rng, mutation)
    _send(link, data, then)
    answer, what = _answer(link, TIMEOUT[end] + MARGIN)
    if answer == "silent":
        proc.kill()
        proc.wait()
        tally.add(mutation, "hang", data, str(what))
        return
    if answer == "frame" and what[0] == Kind.FORCES and then == "hold":  # type: ignore[index]
        try:  # accepted: end it as the coupler would
            link.send(Kind.STOP)
            while link.receive(timeout=TIMEOUT[end] + MARGIN)[0] == Kind.FORCES:
                pass
        except ProtocolError:
            pass
    outcome, detail = _ended(proc, log_path, end, answer)
    if answer == "frame" and outcome == "ended":
        outcome = "accepted"  # answered, then ended at the fuzz's close
    tally.add(mutation, outcome, data, detail)


def fuzz_echo(count: int, rng: np.random.Generator, budget: float, scratch: Path) -> dict:
    max_markers = 8 * 8 * 4 * 36  # as the option bounds the fluid case's first window
    tally = Tally("echo", f"ibmExchangeEcho SOCKET -maxMarkers {max_markers} -timeout "
                  f"{TIMEOUT['echo']:g}")
    echo = shutil.which("ibmExchangeEcho", path=foam_environment()["PATH"])
    if echo is None:
        raise RuntimeError("ibmExchangeEcho not built: run workflows/build_fvoptions.sh")
    templates = fluid_templates(rng)
    listener = SocketListener(scratch / "echo" / "x.sock", timeout=30)
    log_path = scratch / "echo" / "log"
    try:
        for _ in range(count):
            if time.monotonic() - tally.t0 > budget:
                break
            with log_path.open("w") as log:
                proc = subprocess.Popen([echo, str(listener.path), "-maxMarkers",
                                         str(max_markers), "-timeout", str(TIMEOUT["echo"])],
                                        stdout=log, stderr=subprocess.STDOUT,
                                        env=foam_environment())
            link = listener.accept(peer="fluid", alive=lambda p=proc: p.poll() is None)
            link.expect(Kind.HELLO, Hello.decode)
            link.send(Kind.HELLO, Hello(Hello.ROLE_COUPLER, 1, 0.0, "fuzz").encode())
            try:
                _serve_fluid_frame(tally, "echo", rng, templates, link, proc, log_path)
            finally:
                link.close()
                if proc.poll() is None:
                    proc.kill()
                    proc.wait()
    finally:
        listener.close()
    return tally.result()


def fuzz_fluid(count: int, rng: np.random.Generator, budget: float, scratch: Path) -> dict:
    from coupler.coupling.fluid import FluidPeer

    tally = Tally("fluid", "pimpleFoam with immersedBoundaryForce (markerSource coupler), 8 x 4 x "
                  f"36 cells, exchange timeout {TIMEOUT['fluid']:g} s; one start per frame")
    template_case = scratch / "fluid_template"
    write_case(fluid_scene(), template_case)
    prepare_fluid(template_case)
    templates = fluid_templates(rng)
    for i in range(count):
        if time.monotonic() - tally.t0 > budget:
            break
        case = scratch / f"fluid_{i}"
        shutil.copytree(template_case, case)
        fluid = FluidPeer(case)
        try:
            fluid.start()
            assert fluid.link is not None and fluid.proc is not None
            _serve_fluid_frame(tally, "fluid", rng, templates, fluid.link,  # type: ignore
                               fluid.proc, case / "log.pimpleFoam")
        finally:
            fluid.close()
        shutil.rmtree(case, ignore_errors=True)  # a failure's log tail is in its finding
    return tally.result()


# -- the run --------------------------------------------------------------------------------

ENDS = {"coupler": fuzz_coupler, "echo": fuzz_echo, "solid": fuzz_solid, "fluid": fuzz_fluid}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=0)
    defaults = {"coupler": 3000, "echo": 1500, "solid": 150, "fluid": 400}
    for end, n in defaults.items():
        parser.add_argument(f"--{end}", type=int, default=n, help=f"frames (default {n})")
    parser.add_argument("--budget", type=float, default=300.0,
                        help="seconds at most per end (default 300)")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" /
                        "fuzz_exchange.json")
    args = parser.parse_args(argv)
    command = (f"python benchmarks/fuzz_exchange.py --seed {args.seed} "
               + " ".join(f"--{end} {getattr(args, end)}" for end in ENDS)
               + f" --budget {args.budget:g}")
    results: dict = {"seed": args.seed, "budget_s_per_end": args.budget, "command": command,
                     "ends": {}}
    with tempfile.TemporaryDirectory(prefix="fuzz_exchange_") as tmp:
        for k, (end, fuzz) in enumerate(ENDS.items()):
            n = getattr(args, end)
            if n <= 0:
                continue
            rng = np.random.default_rng([args.seed, k])
            scratch = Path(tmp) / end
            scratch.mkdir()
            print(f"[fuzz] {end}: up to {n} frames, {args.budget:g} s at most", flush=True)
            results["ends"][end] = r = fuzz(n, rng, args.budget, scratch)
            print(f"[fuzz] {end}: {r['frames']} frames in {r['wall_s']} s: {r['outcomes']}",
                  flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=1) + "\n")
    failures = sum(r["failures"] for r in results["ends"].values())
    print(f"[fuzz] {failures} failures (crash, unclear, hang); results in {args.out}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
