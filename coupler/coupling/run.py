"""The coupled run: windows of fluid steps and solid subcycles until the fluid's end time.

A run, as a flat sequence:

1. start: on a restart the fluid is taken back to the checkpoint and the coupler's state read
   from it (:mod:`coupler.coupling.checkpoint`); the solid process and the fluid are launched
   (or attached to) and shake hands (:mod:`coupler.coupling.solid`,
   :mod:`coupler.coupling.fluid`); the solid's initial state is read;
2. each window: the scheme's recipe (:mod:`coupler.coupling.schemes`: spin-up, then serial or
   parallel explicit); the instability checks (:mod:`coupler.coupling.checks`); the particles'
   window-mean velocity; the history row, in which particles that reached damage 1 are
   detached: recorded, and switched off as markers from the next window
   (:mod:`coupler.coupling.recorder`); a checkpoint of all three processes every
   ``checkpoint_every`` windows;
3. a progress line per window; the run stops at the fluid's end time, when the plate is eroded
   through (``[coupling] stop_when_eroded_through``), after ``max_windows``, on an instability,
   on an interrupt, or when a file cannot be written; every process is closed and every file
   kept.

A write that fails (a full or read-only disk: the history, a checkpoint's files, the solid's
checkpoint, the fluid's time folder) stops the run with one message: what could not be written
and why, how many whole windows the history keeps, the latest complete checkpoint, and what to
do (:class:`~coupler.coupling.checkpoint.WriteFailure`). A solver that ends while the disk is
full or read-only gets the same advice after its own words.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

import numpy as np

from coupler.coupling.checkpoint import (
    CouplerState,
    WriteFailure,
    checkpoint_folder,
    checkpoint_info,
    disk_trouble,
    latest_checkpoint,
    restore_checkpoint,
    set_later_times_aside,
    solid_checkpoint,
    write_checkpoint,
    write_failure_advice,
)
from coupler.coupling.checks import CoupledInstability, WindowChecks
from coupler.coupling.fluid import FluidFinished, FluidPeer
from coupler.coupling.history import TIMING
from coupler.coupling.plate import plate_from_scene
from coupler.coupling.recorder import WindowRecorder
from coupler.coupling.schemes import Coupling, WindowClock, plate_at_rest, scheme_named
from coupler.coupling.solid import SolidPeer
from coupler.exchange.protocol import Forces, ProtocolError, State
from coupler.foam.case_info import case_scene
from coupler.foam.run import finish_fluid
from coupler.memory import keep_freed_memory
from coupler.scene import Scene
from peridynamics.material import lattice_offsets

__all__ = ["CoupledRun", "RunSummary"]


@dataclass
class RunSummary:
    """What a coupled run did."""

    windows: int = 0
    coupled_windows: int = 0
    fluid_time: float = 0.0
    eroded: int = 0
    first_detachment_window: int | None = None
    timings: np.ndarray = field(default_factory=lambda: np.zeros(4))
    ended_by: str = ""


class CoupledRun:
    """A coupled case: fluid (pimpleFoam + IBM option), solid process, and this coupler.

    Parameters
    ----------
    case
        The case folder written by ``erosim case`` for a scene with ``[coupling] enabled``.
    nranks
        MPI ranks of the fluid.
    restart
        Continue from the latest complete checkpoint.
    launch
        Start both solvers here; False attaches to solvers started by a job script.
    stream
        Where the progress lines go (None: nowhere).
    """

    def __init__(self, case: str | Path, nranks: int = 1, restart: bool = False,
                 launch: bool = True, stream: TextIO | None = sys.stdout) -> None:
        self.case = Path(case)
        self.scene: Scene = case_scene(self.case)
        self.settings = self.scene["coupling"]
        self.plate = plate_from_scene(self.scene)
        self.nranks, self.launch, self.stream = nranks, launch, stream
        self.scheme = scheme_named(self.settings["scheme"])
        if restart:  # a parallel fluid that died wrote its checkpoints into processor*/ only
            finish_fluid(self.case)
        self.restart_window = latest_checkpoint(self.case, self._say) if restart else None
        if restart and self.restart_window is None:
            raise FileNotFoundError(f"{self.case}: no complete checkpoint to restart from")
        self.coupling: Coupling | None = None
        self.memory: CouplerState | None = None  # the coupler's, from window to window
        self.state: State | None = None  # the solid's last
        self.recorder: WindowRecorder | None = None
        self.checks = WindowChecks(self.plate, self.scene["solid"], self._say,
                                   coupling=self.settings, plate_base=self.scene["plate"]["base"])
        self.summary = RunSummary()

    @property
    def window(self) -> int:
        """Windows done (the next window's number)."""
        return self.memory.window if self.memory is not None else 0

    def start(self) -> None:
        """Launch or attach to both solvers and read the solid's initial state."""
        n, w = self.plate.body.n_particles, self.restart_window
        memory = CouplerState.at_start(n)
        if w is not None:
            set_later_times_aside(self.case, w)
            memory = restore_checkpoint(self.case, w, n)
            if memory.checks is not None:
                self.checks.restore(memory.checks)
            self._say(f"restarting from the checkpoint of window {w} (t = "
                      f"{checkpoint_info(self.case, w)['fluid_time']:.6g} T0)")
        if not self.launch:  # a job script prepares the fluid once this is said
            self._say("waiting for the solid and the fluid to connect")
        solid = SolidPeer(self.case, self.scene["exchange"], self.launch,
                          restart=solid_checkpoint(self.case, w) if w is not None else None)
        fluid = FluidPeer(self.case, nranks=self.nranks, launch=self.launch)
        # what each may send at most: a frame over it is refused unread (memory stays bounded)
        fluid.max_payload = Forces.payload_bytes(self.plate.n_markers)
        family = len(lattice_offsets(self.plate.material.horizon_ratio,
                                     self.plate.material.dimension))
        solid.max_payload = State.payload_bytes(n, n * family)  # every bond at most
        self.coupling, self.memory = Coupling(self.plate, self.settings, fluid, solid), memory
        solid.start()
        fluid.start()
        self.state = solid.advance(np.zeros((n, 3)), 0.0)
        try:
            self.recorder = WindowRecorder(self.case, self.scene, self.plate, restart_window=w)
        except OSError as exc:
            raise WriteFailure.from_os_error(exc, self.case / "history.h5") from None

    def step_window(self) -> Forces:
        """One coupling window of the scheme; returns the fluid's forces."""
        clock = WindowClock()
        assert self.coupling is not None and self.state is not None and self.recorder is not None
        window, previous = self.memory.window, self.state
        coupled = window >= self.settings["spinup_windows"]
        done = (self.scheme if coupled else plate_at_rest)(self.coupling, self.memory,
                                                            previous, clock)
        forces, loads = done.forces, done.loads
        self.checks(window, forces, done.state, previous, coupled)
        self.state, self.memory = done.state, done.memory
        timing = clock.total()
        try:
            detached = self.recorder.append(window, forces, loads, self.state, previous, coupled,
                                            timing)
            written = time.perf_counter() - clock.start - timing.sum()
            self.recorder.add_coupler_time(written)  # the row's own writing is the coupler's
        except OSError as exc:  # raised before the window's rows are written
            raise WriteFailure.from_os_error(exc, self.case / "history.h5") from None
        timing[TIMING.coupler] += written
        self._count(forces, coupled, timing, detached)
        self.memory.window += 1
        if self.memory.window % self.settings["checkpoint_every"] == 0:
            self.checkpoint(forces.time)
        return forces

    def _count(self, forces: Forces, coupled: bool, timing: np.ndarray,
               detached: np.ndarray) -> None:
        assert self.state is not None
        s, state = self.summary, self.state
        if len(detached) and s.first_detachment_window is None:
            s.first_detachment_window = self.window
        s.windows += 1
        s.coupled_windows += int(coupled)
        s.fluid_time = forces.time
        s.eroded = int(state.eroded.sum())
        s.timings += timing

    def checkpoint(self, fluid_time: float) -> None:
        """Solid state, coupler state; the fluid writes the same window end by itself.

        Raises
        ------
        WriteFailure
            If a file of the checkpoint cannot be written (none is then taken for complete).
        """
        assert self.coupling is not None and self.memory is not None and self.state is not None
        self.memory.checks = self.checks.memory()
        write_checkpoint(self.case, self.memory, fluid_time, int(self.state.eroded.sum()),
                         self.coupling.solid.save)

    def close(self) -> None:
        """Stop whatever still runs (the solid first); keep every file."""
        if self.coupling is not None:
            self.coupling.solid.close()
            self.coupling.fluid.close()
        if self.recorder is not None:
            self.recorder.close()

    # -- the run ----------------------------------------------------------------------------
    def run(self, max_windows: int | None = None) -> RunSummary:
        """Windows until the fluid's end time (or ``max_windows``); always closes."""
        wall0 = time.perf_counter()
        keep_freed_memory()  # the window's whole-plate arrays without fresh pages (coupler.memory)
        end_time = float(self.scene["time"]["end_time"])
        try:
            self.start()
            self.summary.ended_by = self._windows(max_windows, end_time, wall0)
        except CoupledInstability as exc:
            self.summary.ended_by = "instability"
            self._say(f"stopped: {exc}")
            raise
        except KeyboardInterrupt:
            self.summary.ended_by = "interrupted"
            self._say("interrupted: everything written is kept; continue with --restart")
            raise
        except WriteFailure as exc:
            self.summary.ended_by = "write failed"
            raise WriteFailure(exc.path, self._stopped_by_a_write(exc.reason, exc.path)) \
                from None
        except ProtocolError as exc:
            trouble = self._disk_trouble()
            if trouble is None:
                raise
            self.summary.ended_by = "write failed"
            raise type(exc)(f"{exc}\n{self._stopped_by_a_write(trouble)}") from None
        finally:
            self.close()
        return self.summary

    def _disk_trouble(self, first: Path | None = None) -> str | None:
        """What keeps the run's folders (``first``, the case, its checkpoints) from being
        written, ``FOLDER: reason``, or None."""
        folders = [first] if first is not None else []
        for folder in (*folders, self.case, checkpoint_folder(self.case)):
            trouble = disk_trouble(folder)
            if trouble is not None:
                return f"{folder}: {trouble}"
        return None

    def _stopped_by_a_write(self, reason: str, path: Path | None = None) -> str:
        """The rest of the one message of a run stopped by a failed write: the disk's state
        (when the reason does not say it), what is kept, and what to do."""
        if path is None:  # a solver ended: the disk's state is the likely cause
            why = f"likely cause: {reason}"
        else:
            trouble = self._disk_trouble(path.parent)
            said = trouble is None or \
                trouble.split(": ", 1)[1].split(" (")[0].lower() in reason.lower()
            why = reason if said else f"{reason} [{trouble}]"
        windows = self.recorder.history.whole_windows if self.recorder is not None else 0
        return f"{why}\nThe run stopped: {write_failure_advice(self.case, windows, why)}"

    def _windows(self, max_windows: int | None, end_time: float, wall0: float) -> str:
        """Windows until one of the ends; returns which ended the run."""
        c = self.coupling
        assert c is not None
        while max_windows is None or self.summary.windows < max_windows:
            try:
                forces = self.step_window()
            except FluidFinished:
                return "end time"
            self._progress(forces, end_time, wall0)
            if self.settings["stop_when_eroded_through"] and not forces.final:
                through = self.plate.eroded_through(self.state.eroded)
                if len(through):
                    self._say(f"the plate is eroded through in {len(through)} column(s) at "
                              f"t = {forces.time:.5g} T0: stopping ([coupling] "
                              "stop_when_eroded_through)")
                    c.fluid.stop()
                    return "eroded through"
            if forces.final:  # the fluid's last window: BYE follows
                try:
                    c.fluid.receive_forces()
                except FluidFinished:
                    pass
                return "end time"
        c.fluid.stop()
        return "window limit"

    def _say(self, text: str) -> None:
        if self.stream is not None:
            print(f"[erosim] {text}", file=self.stream, flush=True)

    def _progress(self, forces: Forces, end_time: float, wall0: float) -> None:
        elapsed = time.perf_counter() - wall0
        rate = self.summary.windows / elapsed if elapsed > 0 else 0.0
        left = (end_time - forces.time) / max(forces.window_duration, 1e-30) / max(rate, 1e-30)
        broken = self.recorder.bonds_broken if self.recorder is not None else 0
        self._say(f"window {self.window}  t = {forces.time:.5g} / {end_time:g} T0  "
                  f"{rate:.2f} windows/s  eroded {self.summary.eroded}  bonds broken {broken}  "
                  f"F = ({forces.total[0]:.4g}, {forces.total[1]:.3g}, {forces.total[2]:.3g})  "
                  f"ETA {int(left // 60)}:{int(left % 60):02d}")
