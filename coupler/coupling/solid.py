"""The solid process seen from the coupler: the peridynamics solver of ``solid_process``.

:class:`SolidPeer` launches ``python -m coupler.coupling.solid_process CASE [--restart FILE]``
(or attaches to the one a job script started), shakes hands, and then serves the windows: LOADS
for a window's duration answered by the solid's STATE, SAVE of a checkpoint answered by SAVE
(a solid that cannot write the file answers ERROR, or ends: either raises
:class:`~coupler.coupling.checkpoint.WriteFailure` naming the file). Everything it trades is SI. At the end it sends STOP and waits at most 10 s for the solid's BYE
and 10 s for it to exit; a solid that is still inside a window is killed then (its checkpoints
are on disk).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from coupler.coupling.checkpoint import WriteFailure
from coupler.coupling.peers import Peer
from coupler.exchange.protocol import Kind, Loads, ProtocolError, State
from coupler.foam.run import foam_environment

__all__ = ["SolidPeer"]


class SolidPeer(Peer):
    """The solid process, driven window by window.

    Parameters
    ----------
    case
        The coupled case folder.
    exchange
        The scene's ``[exchange]`` settings.
    launch
        Start the solid process here; False only attaches.
    restart
        The solid checkpoint (``checkpoints/solid_<window>.h5``) a launched solid continues from.
    """

    role = "solid"
    log_name = "log.solid"
    hint_lines = 8

    def __init__(self, case: str | Path, exchange: dict, launch: bool = True,
                 restart: Path | None = None) -> None:
        super().__init__(case, exchange, launch)
        self.restart = restart

    def socket_path(self) -> Path:
        return self.case / Path(self.exchange["address"]).parent / "solid.sock"

    def frame_directory(self) -> Path:
        return self.case / self.exchange["directory"] / "solid"

    def _launch(self) -> None:
        cmd = [sys.executable, "-m", "coupler.coupling.solid_process", str(self.case)]
        if self.restart is not None:
            cmd += ["--restart", str(self.restart)]
        self._log = open(self.case / self.log_name, "a")  # noqa: SIM115
        self.proc = subprocess.Popen(cmd, stdout=self._log, stderr=subprocess.STDOUT,
                                     env={**foam_environment()})

    def _exited(self, code: int, log: Path) -> str:
        return f"the solid process exited ({code}); {log}"

    # -- one coupling window ------------------------------------------------------------------
    def send_loads(self, loads: np.ndarray, duration_s: float,
                   added_density: np.ndarray | None = None) -> None:
        """Loads b [N/m^3] for the next ``duration_s`` [s] (and the added density [kg/m^3])."""
        assert self.link is not None
        self.link.send(Kind.LOADS, Loads(duration_s, loads, added_density).parts())

    def receive_state(self) -> State:
        """The solid's state at the end of the window it was given."""
        return State.decode(self.expect(Kind.STATE))

    def advance(self, loads: np.ndarray, duration_s: float,
                added_density: np.ndarray | None = None) -> State:
        """One solid window: the loads out, the state back."""
        self.send_loads(loads, duration_s, added_density)
        return self.receive_state()

    def save(self, path: Path) -> None:
        """The solid writes its checkpoint to ``path`` and says when it is written.

        Raises
        ------
        WriteFailure
            If the solid answers ERROR (it could not write the file) or ends instead.
        """
        assert self.link is not None
        try:
            self.link.send(Kind.SAVE, str(path.resolve()).encode())
            self.expect(Kind.SAVE)
        except ProtocolError as exc:
            raise WriteFailure(path, f"the solid process did not write it: {exc}") from None

    # -- the end ------------------------------------------------------------------------------
    def request_end(self) -> None:
        """STOP; the solid answers at once unless it is inside a window (10 s at most)."""
        if self.link is None:
            return
        try:
            self.link.send(Kind.STOP)
            self.link.receive(timeout=10)
        except (ProtocolError, OSError):
            pass
