"""The coupling loop: windows of fluid steps and solid subcycles, erosion, checkpoints.

One window (serial scheme), as a flat sequence:

1. markers from the solid's state (SI -> fluid units) to the fluid;
2. the fluid advances ``window_steps`` steps and returns its window-mean marker forces;
3. loads b = f* F / dV (the reaction: exactly minus what the fluid received) to the solid, which
   advances the window's physical duration in stable substeps and returns its state;
4. particles that reached damage 1 are detached: recorded, and switched off as markers;
5. history row; checkpoint of all three processes every ``checkpoint_every`` windows.

The parallel scheme sends the markers and the previous window's loads at once, so that the
fluid and the solid run at the same time; the solid lags one window behind the fluid.
"""

from __future__ import annotations

import functools
import json
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

import numpy as np

from coupler.coupling.fluid import FluidFinished, FluidProcess
from coupler.coupling.history import History
from coupler.coupling.plate import plate_from_scene
from coupler.exchange.protocol import Forces, Hello, Kind, Loads, ProtocolError, State
from coupler.exchange.transport import Channel, FileChannel, SocketListener
from coupler.foam.case import case_scene
from coupler.foam.run import foam_environment, reconstruct_new_times
from coupler.foam.times import time_directories, time_directory, time_slack
from coupler.scene import Scene
from peridynamics.stability import lattice_max_frequency

__all__ = ["CoupledInstability", "CoupledRun", "RunSummary", "added_mass_correction",
           "latest_checkpoint", "window_problem"]


WINDOW_PHASE_LIMIT = 0.5
"""Largest omega_max * window duration before the coupler warns, unless the damping,
(c + c_b) / rho_s * window, takes 3 e-folds or more of a window (then the solid is
quasi-static within a window). The solid's fastest mode turns this many radians in a window;
measured on the reduced erosion scene (damping 0.007 e-folds per window): 1.2 unstable, 0.24
stable."""


class CoupledInstability(RuntimeError):
    """The coupled solution blew up; the message says what was seen and what to change."""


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


def latest_checkpoint(case: Path) -> int | None:
    """The newest window with a complete checkpoint (coupler, solid and fluid)."""
    best = None
    for path in (case / "checkpoints").glob("coupler_*.json"):
        w = int(path.stem.split("_")[1])
        try:
            info = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError):
            continue  # not a complete checkpoint
        if (case / "checkpoints" / f"solid_{w}.h5").exists() and time_directory(case, info["fluid_time"]):
            best = w if best is None else max(best, w)
    return best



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
    """

    def __init__(self, case: str | Path, nranks: int = 1, restart: bool = False,
                 launch: bool = True, stream: TextIO | None = sys.stdout) -> None:
        self.case = Path(case)
        self.scene: Scene = case_scene(self.case)
        self.coupling = self.scene["coupling"]
        self.plate = plate_from_scene(self.scene)
        self.scaling = self.plate.scaling
        self.nranks, self.launch, self.stream = nranks, launch, stream
        self.window = 0
        if restart:  # a parallel fluid that died wrote its checkpoints into processor*/ only
            reconstruct_new_times(self.case)
        self.restart_window = latest_checkpoint(self.case) if restart else None
        if restart and self.restart_window is None:
            raise FileNotFoundError(f"{self.case}: no complete checkpoint to restart from")
        self.fluid: FluidProcess | None = None
        self.solid_channel: Channel | None = None
        self.solid_proc: subprocess.Popen[bytes] | None = None
        self._listener: SocketListener | None = None
        self.history: History | None = None
        self.state: State | None = None
        self.pending: tuple[np.ndarray, float] | None = None  # parallel: loads, duration
        self.summary = RunSummary()
        self._mean_normal = bool(self.coupling["remove_mean_normal_load"])
        self._last_dt: float | None = None
        self._moved: np.ndarray | None = None  # window-mean velocity of the particles [m/s]
        self._relaxed: np.ndarray | None = None  # the loads last given to the solid [N/m^3]
        n = self.plate.body.n_particles
        self._seen = np.zeros((n, 3))  # marker velocity the fluid saw this window [m/s]
        self._seen_before = np.zeros((n, 3))  # ... and the window before
        self._bonds_broken: int | None = None
        self._window_checked = False

    # -- start and stop ---------------------------------------------------------------------
    def _prepare_restart(self) -> None:
        w = self.restart_window
        assert w is not None
        info = json.loads((self.case / "checkpoints" / f"coupler_{w}.json").read_text())
        keep = time_directory(self.case, info["fluid_time"])
        assert keep is not None
        later = [d for t, d in time_directories(self.case)
                 if t > float(keep.name) + time_slack(float(keep.name))]
        if later:  # written after the checkpoint: kept aside, never deleted
            aside = self.case / "after_checkpoint" / time.strftime("%Y%m%d-%H%M%S")
            aside.mkdir(parents=True)
            for d in later:
                shutil.move(str(d), aside / d.name)
        for d in self.case.glob("processor*"):
            shutil.rmtree(d)
        self.window = w
        pending = self.case / "checkpoints" / f"coupler_{w}.npz"
        if pending.exists():
            with np.load(pending) as data:
                if "loads" in data:
                    self.pending = (data["loads"], float(data["duration"]),
                                    data.get("added"))
                if "moved" in data:
                    self._moved = data["moved"]
                if "relaxed" in data:
                    self._relaxed = data["relaxed"]
                if "seen" in data:
                    self._seen = data["seen"]

    def _start_solid(self) -> None:
        ex = self.scene["exchange"]
        timeout = float(ex["timeout"])
        if ex["transport"] == "socket":
            path = self.case / Path(ex["address"]).parent / "solid.sock"
            self._listener = SocketListener(path, timeout)
        else:
            self.solid_channel = FileChannel(self.case / ex["directory"] / "solid",
                                             me="coupler", peer="solid", timeout=timeout)
        if self.launch:
            cmd = [sys.executable, "-m", "coupler.coupling.solid_process", str(self.case)]
            if self.restart_window is not None:
                cmd += ["--restart", str(self.case / "checkpoints" /
                                         f"solid_{self.restart_window}.h5")]
            log = open(self.case / "log.solid", "a")  # noqa: SIM115
            self.solid_proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                               env={**foam_environment()})
        if self._listener is not None:
            alive = (lambda: self.solid_proc.poll() is None) if self.solid_proc else None
            try:
                self.solid_channel = self._listener.accept(peer="solid", alive=alive)
            except ProtocolError as exc:
                raise ProtocolError(f"{exc}{self._solid_log_hint()}") from None
        assert self.solid_channel is not None
        kind, _ = self.solid_channel.receive()
        if kind != Kind.HELLO:
            self.solid_channel.fail(f"expected HELLO from the solid, received {kind.name}")
        self.solid_channel.send(Kind.HELLO, Hello(Hello.ROLE_COUPLER, 1, 0.0, "erosim").encode())

    def _solid_log_hint(self) -> str:
        log = self.case / "log.solid"
        if self.solid_proc is None or self.solid_proc.poll() is None or not log.exists():
            return ""
        tail = log.read_text(errors="replace").splitlines()[-8:]
        return f"\nthe solid process exited ({self.solid_proc.returncode}); {log}:\n" + \
            "\n".join(tail)

    def start(self) -> None:
        """Launch or attach to both solvers and read the solid's initial state."""
        if self.restart_window is not None:
            self._prepare_restart()
        self._start_solid()
        self.fluid = FluidProcess(self.case, nranks=self.nranks, launch=self.launch)
        self.fluid.start()
        self.state = self._solid_window(np.zeros((self.plate.body.n_particles, 3)), 0.0)
        top = self._surface
        static = {
            "arrays": {
                "reference_positions": (self.plate.body.reference_positions, "m",
                                        "particle positions at rest"),
                "anchored": (self.plate.body.anchored, "", "fixed particles (4.17)"),
                "surface": (top, "", "indices of the top-layer particles"),
            },
            "attrs": {"scene": self.scene.values, "L0": self.scaling.length,
                      "U0": self.scaling.velocity, "rho_f": self.scaling.fluid_density,
                      "T0": self.scaling.time, "dx": self.plate.dx},
            "n_surface": len(top), "n_particles": self.plate.body.n_particles,
        }
        self.history = History(self.case / "history.h5", static,
                               truncate_to=self.restart_window)

    @functools.cached_property
    def _surface(self) -> np.ndarray:
        """Indices of the plate's top layer at rest (the history keeps their loads)."""
        ref = self.plate.body.reference_positions
        axis = 1 if self.plate.plane_strain else 2
        return np.flatnonzero(np.isclose(ref[:, axis], ref[:, axis].max()))

    def close(self) -> None:
        """Stop whatever still runs; keep every file."""
        # The solid answers STOP at once unless it is inside a window; 10 s each way bound
        # the wait (a solid that does not end is killed: its checkpoints are on disk).
        if self.solid_channel is not None:
            try:
                self.solid_channel.send(Kind.STOP)
                self.solid_channel.receive(timeout=10)
            except (ProtocolError, OSError):
                pass
            self.solid_channel.close()
        if self.solid_proc is not None:
            try:
                self.solid_proc.wait(10)
            except subprocess.TimeoutExpired:
                self.solid_proc.kill()
                self.solid_proc.wait()
        if self._listener is not None:
            self._listener.close()
        if self.fluid is not None:
            self.fluid.close()
        if self.history is not None:
            self.history.close()

    # -- the window --------------------------------------------------------------------------
    def _solid_window(self, loads: np.ndarray, duration_s: float,
                      added_density: np.ndarray | None = None) -> State:
        assert self.solid_channel is not None
        self.solid_channel.send(Kind.LOADS, Loads(duration_s, loads, added_density).parts())
        return self._solid_state()

    def _solid_state(self) -> State:
        assert self.solid_channel is not None
        kind, payload = self.solid_channel.receive()
        if kind != Kind.STATE:
            self.solid_channel.fail(f"expected STATE from the solid, received {kind.name}")
        return State.decode(payload)

    def _markers(self, coupled: bool):
        assert self.state is not None
        layers = self.coupling["marker_layers"] or None
        self._seen_before = self._seen
        if coupled:
            velocity = self.state.velocities
            if self.coupling["marker_velocity"] == "displacement" and self._moved is not None:
                velocity = self._moved  # the window-mean particle velocity
            self._seen = velocity
            return self.plate.markers(self.state.positions, velocity,
                                      self.state.eroded, self.coupling["window_steps"], 0.0,
                                      layers)
        ref = self.plate.body.reference_positions  # spin-up: the plate at rest
        self._seen = np.zeros_like(ref)
        return self.plate.markers(ref, np.zeros_like(ref), self.state.eroded,
                                  self.coupling["window_steps"], 0.0, layers)

    def step_window(self) -> Forces:
        """One coupling window (serial or parallel); returns the fluid's forces."""
        assert self.fluid is not None and self.state is not None and self.history is not None
        t0 = time.perf_counter()
        coupled = self.window >= self.coupling["spinup_windows"]
        markers = self._markers(coupled)
        parallel = self.coupling["scheme"] == "parallel" and coupled
        timing = np.zeros(4)
        previous = self.state
        if parallel and self.pending is not None:
            loads, duration, added = self.pending
            self.fluid.send_markers(markers)
            self.solid_channel.send(Kind.LOADS, Loads(duration, loads, added).parts())
            t1 = time.perf_counter()
            forces = self.fluid.receive_forces()
            t2 = time.perf_counter()
            self.state = self._solid_state()
            t3 = time.perf_counter()
            timing[:3] = (t2 - t1, t3 - t2, t1 - t0)
        else:
            self.fluid.send_markers(markers)
            t1 = time.perf_counter()
            forces = self.fluid.receive_forces()
            t2 = time.perf_counter()
            if coupled and not parallel:
                loads = self._relax(self.plate.loads(forces.forces, markers,
                                                     self._mean_normal))
                self.state = self._solid_window(
                    *self._with_added_mass(loads, markers, forces.window_duration))
            t3 = time.perf_counter()
            timing[:3] = (t2 - t1, t3 - t2, t1 - t0)
        self._check(forces, previous)
        if self.state is not previous and self.state.time > previous.time:
            self._moved = (self.state.positions - previous.positions) / \
                (self.state.time - previous.time)
        if parallel:
            loads = self._relax(self.plate.loads(forces.forces, markers,
                                                 self._mean_normal))
        elif coupled:
            loads = self._relaxed
        else:
            loads = self.plate.loads(forces.forces, markers, self._mean_normal)
        if parallel:
            self.pending = self._with_added_mass(loads, markers, forces.window_duration)
        self._record(forces, loads, previous, coupled, timing, t0)
        self.window += 1
        if self.window % self.coupling["checkpoint_every"] == 0:
            self.checkpoint(forces.time)
        return forces

    def _with_added_mass(self, loads: np.ndarray, markers,
                         duration: float) -> tuple[np.ndarray, float, np.ndarray | None]:
        """(loads, duration [s], added density) for the solid: the added-mass correction.

        The fluid's window-mean force holds the reaction of the fluid that the markers dragged
        when their velocity changed from the last window's to this one's, -rho_f w (dv/dt)
        (w: the dragged fluid's volume per particle volume, 1 to 8). Given to the solid as it
        is, the solid's reply comes one window late and the exchange amplifies by
        w rho_f / rho_s per window: explicit coupling fails for light solids and for isolated
        particles. The exposed particles therefore get the inertia rho_s + rho_a (rho_a =
        C_a rho_f, ``[coupling] added_mass``) and the load rho_a dv/dt of the acceleration the
        fluid saw: at constant acceleration the two cancel exactly; a change of acceleration
        is amplified by |rho_a - w rho_f| / (rho_s + rho_a) < 1 whenever rho_a > w rho_f / 2.
        """
        duration_s = self.scaling.time_to_solid(duration)
        coefficient = float(self.coupling["added_mass"])
        if coefficient == 0.0:
            return loads, duration_s, None
        exposed = self.plate.free[markers.active.astype(bool)]
        loads, rho_a = added_mass_correction(loads, exposed,
                                             coefficient * self.scaling.fluid_density,
                                             self._seen, self._seen_before, duration_s)
        return loads, duration_s, rho_a

    def _relax(self, loads: np.ndarray) -> np.ndarray:
        """b = omega b_fluid + (1 - omega) b_previous ([coupling] load_relaxation)."""
        omega = float(self.coupling["load_relaxation"])
        if omega < 1.0 and self._relaxed is not None:
            loads = omega * loads + (1.0 - omega) * self._relaxed
        self._relaxed = loads
        return loads

    def _check(self, forces: Forces, previous: State) -> None:
        assert self.state is not None
        problem = window_problem(forces, self.state, previous, self.plate.material.spacing,
                                 self.plate.material.horizon_ratio, self._last_dt)
        if problem:
            raise CoupledInstability(
                f"window {self.window}: {problem}: lower [coupling] window_steps or "
                "load_relaxation, use scheme = 'serial', raise [solid] damping, or lower "
                "[time] max_courant; everything written so far is kept")
        if forces.steps:
            self._last_dt = forces.window_duration / forces.steps
        if not self._window_checked and self.window >= self.coupling["spinup_windows"]:
            self._window_checked = True
            window_s = self.scaling.time_to_solid(forces.window_duration)
            omega_dt = lattice_max_frequency(self.plate.material) * window_s
            s = self.scene["solid"]
            damped = (s["damping"] + s["background_damping"]) / s["density"] * window_s
            if omega_dt > WINDOW_PHASE_LIMIT and damped < 3.0:
                self._say(f"warning: the window lasts {omega_dt:.2g} / omega_max of the solid "
                          f"(above {WINDOW_PHASE_LIMIT}) and the damping takes only "
                          f"{damped:.2g} e-folds of it: the exchange lags the solid's fastest "
                          "motion and may feed it (channel_erosion_reduced.toml: 1.2 grew, "
                          "0.24 held); lower [coupling] window_steps or raise [solid] damping")

    def _record(self, forces: Forces, loads: np.ndarray, previous: State, coupled: bool,
                timing: np.ndarray, t0: float) -> None:
        state = self.state
        assert state is not None and self.history is not None
        new = np.flatnonzero(state.eroded & ~previous.eroded)
        detach = np.column_stack([np.full(len(new), self.window), np.full(len(new), state.time),
                                  new, state.positions[new], loads[new]]) if len(new) else \
            np.zeros((0, 9))
        broken = np.column_stack([np.full(len(state.broken), self.window), state.broken,
                                  state.broken_vector]) if len(state.broken) else np.zeros((0, 6))
        if len(new) and self.summary.first_detachment_window is None:
            self.summary.first_detachment_window = self.window
        timing[3] = time.perf_counter() - t0 - timing[:3].sum()
        top = self._surface
        if self._bonds_broken is None:  # a continued history holds the count so far
            self._bonds_broken = (int(self.history.h5["windows/bonds_broken"][-1])
                                  if self.history.windows else 0)
        self._bonds_broken += len(state.broken)
        self.history.append(
            {"index": self.window, "time": forces.time,
             "time_s": self.scaling.time_to_solid(forces.time),
             "duration": forces.window_duration, "steps": forces.steps, "coupled": int(coupled),
             "force": forces.total, "force_n": self.scaling.force_to_newton(forces.total),
             "solid_load_n": self.plate.to_fluid_axes(
                 (loads * self.plate.particle_volume[:, None]).sum(axis=0, keepdims=True))[0],
             "eroded": int(state.eroded.sum()), "bonds_broken": self._bonds_broken,
             "residual": forces.residual, "timing": timing},
            loads[top], state.positions[top] - self.plate.body.reference_positions[top],
            state.damage, broken, detach, exposed=self._exposed_loads(loads, state.eroded))
        self.summary.windows += 1
        self.summary.coupled_windows += int(coupled)
        self.summary.fluid_time = forces.time
        self.summary.eroded = int(state.eroded.sum())
        self.summary.timings += timing

    def _exposed_loads(self, loads: np.ndarray, eroded: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
        """Per column the particle the fluid sees and its load (zero where eroded through)."""
        index = self.plate.exposed_particles(eroded)
        return index, np.where((index >= 0)[:, None], loads[np.maximum(index, 0)], 0.0)

    def checkpoint(self, fluid_time: float) -> None:
        """Solid state, coupler state; the fluid writes the same window end by itself."""
        assert self.solid_channel is not None
        ck = self.case / "checkpoints"
        ck.mkdir(exist_ok=True)
        self.solid_channel.send(Kind.SAVE, str((ck / f"solid_{self.window}.h5").resolve())
                                .encode())
        kind, _ = self.solid_channel.receive()
        if kind != Kind.SAVE:
            self.solid_channel.fail(f"expected SAVE from the solid, received {kind.name}")
        arrays = {}
        if self.pending is not None:
            arrays.update(loads=self.pending[0], duration=self.pending[1])
            if self.pending[2] is not None:
                arrays["added"] = self.pending[2]
        if self._moved is not None:
            arrays["moved"] = self._moved
        if self._relaxed is not None:
            arrays["relaxed"] = self._relaxed
        arrays["seen"] = self._seen
        # Each file appears whole (written aside, then renamed), the JSON last: a coupler
        # killed while it writes leaves no checkpoint that looks complete and is not.
        if arrays:
            partial = ck / f"coupler_{self.window}.partial.npz"
            np.savez(partial, **arrays)
            partial.replace(ck / f"coupler_{self.window}.npz")
        partial = ck / f"coupler_{self.window}.json.partial"
        partial.write_text(json.dumps(
            {"window": self.window, "fluid_time": fluid_time,
             "eroded": int(self.state.eroded.sum()) if self.state is not None else 0}))
        partial.replace(ck / f"coupler_{self.window}.json")

    # -- the run ----------------------------------------------------------------------------
    def run(self, max_windows: int | None = None) -> RunSummary:
        """Windows until the fluid's end time (or ``max_windows``); always closes."""
        wall0 = time.perf_counter()
        end_time = float(self.scene["time"]["end_time"])
        try:
            self.start()
            while max_windows is None or self.summary.windows < max_windows:
                try:
                    forces = self.step_window()
                except FluidFinished:
                    self.summary.ended_by = "end time"
                    break
                self._progress(forces, end_time, wall0)
                if self.coupling["stop_when_eroded_through"] and not forces.final:
                    through = self.plate.eroded_through(self.state.eroded)
                    if len(through):
                        self.summary.ended_by = "eroded through"
                        self._say(f"the plate is eroded through in {len(through)} column(s) at "
                                  f"t = {forces.time:.5g} T0: stopping ([coupling] "
                                  "stop_when_eroded_through)")
                        self.fluid.stop()
                        break
                if forces.final:  # the fluid's last window: BYE follows
                    self.summary.ended_by = "end time"
                    try:
                        self.fluid.receive_forces()
                    except FluidFinished:
                        pass
                    break
            else:
                self.summary.ended_by = "window limit"
                if self.fluid is not None:
                    self.fluid.stop()
        except CoupledInstability as exc:
            self.summary.ended_by = "instability"
            self._say(f"stopped: {exc}")
            raise
        except KeyboardInterrupt:
            self.summary.ended_by = "interrupted"
            self._say("interrupted: everything written is kept; continue with --restart")
            raise
        finally:
            self.close()
        return self.summary

    def _say(self, text: str) -> None:
        if self.stream is not None:
            print(f"[erosim] {text}", file=self.stream, flush=True)

    def _progress(self, forces: Forces, end_time: float, wall0: float) -> None:
        elapsed = time.perf_counter() - wall0
        rate = self.summary.windows / elapsed if elapsed > 0 else 0.0
        left = (end_time - forces.time) / max(forces.window_duration, 1e-30) / max(rate, 1e-30)
        self._say(f"window {self.window}  t = {forces.time:.5g} / {end_time:g} T0  "
                  f"{rate:.2f} windows/s  eroded {self.summary.eroded}  "
                  f"F = ({forces.total[0]:.4g}, {forces.total[1]:.3g}, {forces.total[2]:.3g})  "
                  f"ETA {int(left // 60)}:{int(left % 60):02d}")


def added_mass_correction(loads: np.ndarray, exposed: np.ndarray, added_density: float,
                          seen: np.ndarray, seen_before: np.ndarray,
                          duration: float) -> tuple[np.ndarray, np.ndarray]:
    """Loads [N/m^3] and added density [kg/m^3] per particle for the added-mass correction.

    ``exposed``: indices of the particles the fluid loads; ``seen``/``seen_before``: the
    marker velocities [m/s] the fluid saw in this window and the one before; ``duration`` [s].
    The exposed particles get ``added_density`` and the load ``added_density`` times the
    acceleration the fluid saw, (seen - seen_before) / duration; the others get neither.
    """
    rho_a = np.zeros(len(loads))
    rho_a[exposed] = added_density
    return loads + rho_a[:, None] * ((seen - seen_before) / duration), rho_a


def window_problem(forces: Forces, state: State, previous: State, spacing: float,
                   horizon_ratio: float, last_dt: float | None) -> str | None:
    """What makes a window's result a blow-up, or None.

    Non-finite forces or positions; a no-slip residual above twice the bulk velocity (no
    particle outruns the flow so); an intact particle (damage < 0.5) that moved more than the
    horizon in one window (damaged particles may be torn away); a fluid time step that
    collapsed by 1000x (a Courant blow-up).
    """
    if not (np.isfinite(forces.forces).all() and np.isfinite(state.positions).all()):
        return "non-finite forces or positions"
    if forces.residual > 2.0:
        return (f"the fluid cannot follow the markers (no-slip residual {forces.residual:.3g} "
                "U0, the plate moves faster than the flow)")
    intact = (state.damage < 0.5) & ~state.eroded
    jump = np.abs(state.positions - previous.positions)[intact].max(initial=0.0)
    if jump > horizon_ratio * spacing:
        return (f"an intact particle (damage < 0.5) moved {jump / spacing:.3g} dx in one "
                "window (more than the horizon)")
    if last_dt is not None and forces.steps:
        dt = forces.window_duration / forces.steps
        if dt < 1e-3 * last_dt:
            return f"the fluid's time step collapsed from {last_dt:.3g} to {dt:.3g} T0"
    return None

