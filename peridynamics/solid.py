"""The solid: a PMB body with damage, advanced in time by an explicit integrator.

``Solid`` owns the state (displacements, velocities, bond states, loads, damage) and exposes
what a driver needs: set loads per particle, advance by a physical time in stable substeps,
read positions/velocities/damage/eroded flags, save and restore (HDF5 restart files:
``Solid.save``, ``Solid.load``, bit-for-bit). One ``step()`` is a flat sequence of named calls
(see ``integrators``); the arithmetic lives in ``kernels``.

Equation of motion (4.7), per unit volume:

    rho_s a_i = sum_j f(xi, eta) beta_ij V_j - c (v_i - v_avg,i) - c_b v_i + b_i,

c the thesis's damping, c_b an optional absolute damping for dynamic relaxation (0 by
default), b_i the external load per unit volume [N/m^3]. A particle whose bonds are all broken
(damage 1, 3.14) is detached: it stops interacting, is flagged eroded and stays where it was.
"""

from __future__ import annotations

import contextlib
import math
import os
import zlib
from collections.abc import Iterator, Sequence

import numba
import numpy as np

from . import kernels as K
from .body import Body
from .damping_split import SplitDamping
from .integrators import take_step
from .material import PMBMaterial
from .neighbours import build_bonds
from .options import BOND_KERNELS, DAMPING_SCHEMES, check_options
from .quasi_static import QuasiStatic
from .restart import RESTART_ARRAYS, RESTART_OPTIONS, RESTART_SCALARS, read_state, write_state
from .stability import critical_time_step, instability_message, lattice_max_frequency
from .stencil import StencilBonds

__all__ = ["BOND_KERNELS", "DAMPING_SCHEMES", "RESTART_ARRAYS", "RESTART_OPTIONS", "RESTART_SCALARS",
           "InstabilityError", "Solid"]

class InstabilityError(RuntimeError):
    """The explicit integration blew up (NaN or energy growth)."""


class Solid:
    """A peridynamic body ready to be stepped.

    Parameters
    ----------
    body : Body
        Lattice particles, periodicity, anchors.
    material : PMBMaterial
        PMB constants (spacing must equal ``body.spacing``).
    integrator : str
        'verlet' (default) or 'rk3'.
    time_step : float or None
        dt [s]; ``None`` takes ``safety_factor`` times the critical step of the lattice.
    safety_factor : float
        Fraction of the critical step used by default (0.9).
    damping : float
        c of 4.7 [kg/(m^3 s)] (the thesis uses 1000).
    background_damping : float
        c_b of an absolute damping -c_b v [kg/(m^3 s)], for dynamic relaxation (0).
    damping_scheme : str
        'explicit' (default): the damping force in the acceleration, so the step resolves the
        damping's rate; 'split': the damping alone over half a step before and after each
        undamped step (``damping_split``), stable at the undamped step for any c.
    force_time_step : bool
        Accept a ``time_step`` above the critical step.
    energy_growth_limit : float
        Stop when the energy balance error exceeds this multiple of the energy scale.
    check_interval : int
        Steps between stability checks (Verlet checks are free; RK3 pays a bond pass).
    threads : int or None
        numba threads for this solid's kernels; ``None``: 1 below ``SERIAL_BONDS`` bonds
        (thread start-up costs more than it saves there), else numba's default.
    bond_kernel : str
        'stencil' (default): the bond pass in stencil form, vectorised (``stencil``); 'csr':
        the pass over the CSR bond list (``kernels.bond_forces``). Same forces to round-off,
        same breaks; the CSR bonds record the bond states either way.
    dynamics : str
        'inertial' (default): integrated in time by ``integrator``; 'quasi-static': each
        ``advance`` puts the body in equilibrium under its loads, breaks what that stretches
        beyond s0 and detaches what comes loose (``quasi_static``); no step, no inertia.
    quasi_static_iterations, quasi_static_rounds : int
        Conjugate-gradient iterations per solve and rounds of breaking per ``advance`` at most
        (quasi-static; past them the run stops with a message).
    """

    #: below this many bonds a step runs on one thread by default
    SERIAL_BONDS = 200_000

    def __init__(
        self,
        body: Body,
        material: PMBMaterial,
        *,
        integrator: str = "verlet",
        time_step: float | None = None,
        safety_factor: float = 0.9,
        damping: float = 0.0,
        background_damping: float = 0.0,
        force_time_step: bool = False,
        energy_growth_limit: float = 10.0,
        check_interval: int = 1,
        threads: int | None = None,
        bond_kernel: str = "stencil",
        damping_scheme: str = "explicit",
        dynamics: str = "inertial",
        quasi_static_iterations: int = 50,
        quasi_static_rounds: int = 100,
    ) -> None:
        check_options(body, material, integrator, damping, background_damping, safety_factor,
                      bond_kernel, damping_scheme, dynamics, check_interval)
        self.body = body
        self.material = material
        self.integrator = integrator
        self.damping = float(damping)
        self.background_damping = float(background_damping)
        self.damping_scheme = damping_scheme
        self.dynamics = dynamics
        self.quasi_static_iterations = int(quasi_static_iterations)
        self.quasi_static_rounds = int(quasi_static_rounds)
        self.safety_factor = float(safety_factor)
        self.energy_growth_limit = float(energy_growth_limit)
        self.check_interval = int(check_interval)
        self.bond_kernel = bond_kernel

        self._build_bonds(threads)
        self._allocate_state(body.n_particles)
        self._build_families()
        self.split_damping = SplitDamping(self) if damping_scheme == "split" else None
        self.quasi_static = None if dynamics == "inertial" else QuasiStatic(self)
        self._choose_time_step(time_step, force_time_step)
        self.step_count = 0
        self.time = 0.0
        self.bonds_broken = 0
        self._pending_anchor = 0.0
        self._anchors_move = False
        self.set_state()

    def _build_bonds(self, threads: int | None) -> None:
        """The particles' volumes, the bond lists and the threads that update them."""
        body, material = self.body, self.material
        n = body.n_particles
        self.volume = (
            np.full(n, material.particle_volume) if body.volume is None else body.volume.copy()
        )
        self.bonds = build_bonds(body, material)
        if threads is None:
            threads = (
                1 if self.bonds.n_bonds < self.SERIAL_BONDS else numba.config.NUMBA_NUM_THREADS
            )
        if not 1 <= int(threads) <= numba.config.NUMBA_NUM_THREADS:
            raise ValueError(f"threads = {threads!r}: expected 1..{numba.config.NUMBA_NUM_THREADS}")
        self.threads = int(threads)
        self._cbeta = material.micromodulus * self.bonds.beta

    def _allocate_state(self, n: int) -> None:
        """The state's arrays at rest: displacement, velocity, forces, loads, flags, scratch."""
        self.reference_positions = self.body.reference_positions
        self.anchored = self.body.anchored.copy()
        self.eroded = np.zeros(n, dtype=bool)
        self.free = ~self.anchored
        z = lambda: np.zeros((n, 3))
        self.displacement, self.velocity, self.acceleration = z(), z(), z()
        self.force, self.damping_force, self.load = z(), z(), z()
        self.prescribed_velocity = z()
        self.inertia = np.full(n, float(self.material.density))  # rho_s + added mass [kg/m^3]
        self._vsum, self._du_prev, self._dv_prev, self._work = z(), z(), z(), z()
        self._nchunk = len(self.bonds.chunk_start) - 1
        self._chunk_energy = np.zeros(self._nchunk)
        self._chunk_broken = np.zeros(self._nchunk, dtype=np.int64)
        self._chunk_released = np.zeros(self._nchunk)
        self.fracture_energy_released = 0.0
        self._ke = np.zeros(n)

    def _build_families(self) -> None:
        """Each particle's family volume (intact and at rest), its damage, and the stencil pass
        over the bonds."""
        n, b = self.body.n_particles, self.bonds
        self.family_volume = np.zeros(n)
        K.intact_family_volume(self.volume, b.indptr, b.partner, b.bond, b.chunk_start, b.beta,
                               self.family_volume)
        if (self.family_volume <= 0).any():
            p = int(np.argmax(self.family_volume <= 0))
            raise ValueError(f"particle {p} at lattice site {self.body.lattice_index[p]} has no "
                             "bond")
        self.intact_volume = self.family_volume.copy()
        self.damage = np.zeros(n)
        self._stencil = None
        if self.bond_kernel == "stencil":
            self._stencil = StencilBonds(self.body, self.bonds, self.material.horizon_ratio,
                                         self.material.spacing, self._cbeta, self.volume)
        self._touched = np.zeros(0, dtype=np.int64)
        self._new_breaks = 0
        #: with the stencil pass, a list that collects the CSR indices of the bonds each pass
        #: breaks once a driver sets it to ``[]`` (``None``: not kept)
        self.break_log: list[np.ndarray] | None = None

    def _choose_time_step(self, time_step: float | None, force_time_step: bool) -> None:
        """The critical step of the lattice and the integrator, and the step taken: the given
        one (refused above the critical one unless forced) or the safety factor of it."""
        material = self.material
        self.omega_max = lattice_max_frequency(material)
        self.critical_time_step = critical_time_step(self.omega_max, self.integrator,
                                                     self.damping_rate)
        default = self.safety_factor * self.critical_time_step
        self.time_step = default if time_step is None else float(time_step)
        if not math.isfinite(self.time_step) or self.time_step <= 0:
            raise ValueError(f"time_step = {time_step!r}: expected a positive time in s")
        if self.time_step > self.critical_time_step and not force_time_step:
            raise ValueError(
                f"time_step = {self.time_step:.6g} s exceeds the critical step "
                f"{self.critical_time_step:.6g} s of {self.integrator} on this lattice "
                f"(default {default:.6g} s = {self.safety_factor} x critical; thesis estimate "
                f"|xi|_min/sqrt(E/rho_s) = {material.thesis_time_step():.6g} s); "
                "pass force_time_step=True to run it anyway"
            )

    # -- the step --------------------------------------------------------------------------------
    def step(self, dt: float | None = None) -> None:
        """Advance one step of ``dt`` (default ``time_step``) [s]."""
        dt = self.time_step if dt is None else float(dt)
        if self.quasi_static is not None:
            self.advance(dt)
            return
        with self._thread_count():
            take_step(self, dt)
            self.advance_clock(dt)
            self.check_stability()

    def advance(self, duration: float) -> int:
        """Advance by ``duration`` [s] in equal substeps no longer than ``time_step``.

        Returns the number of substeps taken.
        """
        if duration <= 0:
            return 0
        if self.quasi_static is not None:  # one equilibrium for the whole span
            with self._thread_count():
                return self.quasi_static.advance(duration)
        n = max(1, math.ceil(duration / self.time_step * (1.0 - 1e-12)))
        h = duration / n
        with self._thread_count():
            for _ in range(n):
                self.step(h)
        return n

    # -- named stages (called by the integrators) -------------------------------------------------
    def kick(self, h: float) -> None:
        """v += h a on the free particles."""
        K.kick(self.velocity, self.acceleration, h, self.free)

    def drift(self, h: float) -> None:
        """u += h v (anchored: h v_prescribed), with the work of loads, damping and anchors."""
        K.drift(self.displacement, self.velocity, h, self.free, self.anchored,
                self.prescribed_velocity, self.volume, self.load, self.damping_force, self.force,
                self._work)
        self._account_work(h)

    def rk_stage(self, dt: float, gamma: float, zeta: float) -> None:
        """One low-storage RK3 stage (see ``integrators``)."""
        if zeta == 0.0:
            self._du_prev[:] = 0.0
            self._dv_prev[:] = 0.0
        K.rk_stage(self.displacement, self.velocity, self.acceleration, self._du_prev,
                   self._dv_prev, dt, gamma, zeta, self.free, self.anchored,
                   self.prescribed_velocity, self.volume, self.load, self.damping_force,
                   self.force, self._work)
        self._account_work(dt * (gamma + zeta))

    def compute_bond_forces(self, critical_stretch: float | None = None) -> None:
        """Bond force density (3.4-3.6) at the current displacements; breaks the bonds
        stretched beyond ``critical_stretch`` (default the material's s0; inf: none)."""
        s0 = self.material.critical_stretch if critical_stretch is None else critical_stretch
        if self._stencil is not None:
            st = self._stencil
            energy, released, n_new = st.bond_forces(
                self.displacement, self.velocity, s0, self.force, self._vsum,
                self._damping_in_forces)
            if n_new:
                self.bonds.bond[st.broken_csr, 3] = 0
                self._touched = np.concatenate([self._touched, st.touched])
                if self.break_log is not None:
                    self.break_log.append(st.broken_csr.astype(np.int64))
            self._account_pass(energy, released, n_new)
            return
        b = self.bonds
        K.bond_forces(self.displacement, self.volume, b.indptr, b.partner, b.bond, b.chunk_start,
                      b.bond_length, b.inverse_length, self._cbeta, self.material.spacing,
                      s0, self.force, self._chunk_energy,
                      self._chunk_broken, self._chunk_released, self.velocity, b.beta, self._vsum,
                      self._damping_in_forces)
        self._account_pass(float(self._chunk_energy.sum()), float(self._chunk_released.sum()),
                           int(self._chunk_broken.sum()))

    def _account_pass(self, energy: float, released: float, n_new: int) -> None:
        self.fracture_energy_released += released
        self.strain_energy = energy
        self._new_breaks += n_new
        self.bonds_broken += n_new
        if self._pending_anchor:
            self._anchor_half(self._pending_anchor)
            self._pending_anchor = 0.0

    def update_damage(self) -> int:
        """Damage phi (3.14) where bonds broke; detach the particles whose phi reached 1 and,
        on an anchored body, the fragments no intact bond joins to an anchor any more (a piece
        the cracks cut off is eroded as a whole). Returns the number detached."""
        if not self._new_breaks:
            return 0
        b = self.bonds
        if self._stencil is not None:  # only the particles the new breaks touched
            touched = np.unique(self._touched)
            self._stencil.intact_volume(touched, self.intact_volume)
            self.damage[touched] = 1.0 - self.intact_volume[touched] / self.family_volume[touched]
            self._touched = self._touched[:0]
        else:
            K.intact_family_volume(self.volume, b.indptr, b.partner, b.bond, b.chunk_start,
                                   b.beta, self.intact_volume)
            np.subtract(1.0, self.intact_volume / self.family_volume, out=self.damage)
        before = int(np.count_nonzero(self.eroded))
        self.detach((self.intact_volume == 0.0) & ~self.eroded)
        self.detach_fragments()
        self._new_breaks = 0
        return int(np.count_nonzero(self.eroded)) - before

    def detach_fragments(self) -> None:
        """Detach the pieces no intact bond path joins to an anchor (none without anchors)."""
        if self.anchored.any():
            b = self.bonds
            self.detach(K.unanchored(b.indptr, b.partner, b.bond, self.anchored, self.eroded))

    def detach(self, particles: np.ndarray) -> None:
        """Flag the particles of the mask ``particles`` eroded: they stop moving and stay put."""
        if particles.any():
            self.eroded |= particles
            self.free &= ~particles
            self.velocity[particles] = 0.0
            self.acceleration[particles] = 0.0

    def compute_acceleration(self) -> None:
        """a from bond forces, damping (4.7, v_avg over the intact family) and loads.

        The neighbourhood velocity sum comes from the last bond-force pass (same velocities).
        """
        K.acceleration(self.force, self.velocity, self._vsum, self.intact_volume, self.load,
                       self.free, self.inertia, self.damping if self._damping_in_forces else 0.0,
                       self.background_damping if self.damping_scheme == "explicit" else 0.0,
                       self.acceleration, self.damping_force)

    @property
    def damping_rate(self) -> float:
        """The damping's largest rate a step must resolve, (2 c + c_b) / rho_s [1/s]; 0 when
        the damping is split from the step."""
        if self.damping_scheme == "split":
            return 0.0
        return (2.0 * self.damping + self.background_damping) / self.material.density

    @property
    def _damping_in_forces(self) -> bool:
        return self.damping != 0.0 and self.damping_scheme == "explicit"

    def advance_clock(self, dt: float) -> None:
        """time += dt, step += 1."""
        self.time += dt
        self.step_count += 1

    def check_stability(self) -> None:
        """Stop with ``InstabilityError`` on NaN or when the energy balance blows up.

        Two criteria, both against the energy scale (the larger of the initial energy and the
        energy the loads and anchors supplied, the damping dissipated and fracture released):

        - balance: |KE + U - expected| above ``energy_growth_limit`` x scale;
        - damping must dissipate: net positive damping work above the same limit. Damping only
          removes energy; its bookkept work (force at the half-step velocity times the next
          displacement increment) can come out positive by at most about the energy of the
          fastest modes. When the damped step is unstable (a step above the damped bound,
          forced), the damping work and the kinetic energy grow together and the balance,
          whose scale grew with them, stays small. Positive damping work never enlarges the scale.
        """
        if self.step_count % self.check_interval:
            return
        if self.integrator != "verlet":
            self.compute_bond_forces()  # strain energy of the current state (idempotent)
            self.update_damage()
        ke, u = self.kinetic_energy(), self.strain_energy
        total = ke + u
        expected = (
            self.initial_energy
            + self.external_work
            + self.damping_work
            + self.anchor_work
            - self.fracture_energy_released
        )
        scale = max(
            self.initial_energy,
            abs(self.external_work)
            + abs(self.anchor_work)
            + max(-self.damping_work, 0.0)
            + self.fracture_energy_released,
            self._energy_floor,
        )
        limit = self.energy_growth_limit * scale
        error = abs(total - expected)
        if not math.isfinite(total) or (scale > 0 and error > limit):
            raise InstabilityError(self._instability_message(
                f"energy {total:.6g} J against {expected:.6g} J from the energy balance"))
        if scale > 0 and self.damping_work > limit:
            raise InstabilityError(self._instability_message(
                f"the damping did {self.damping_work:.6g} J of positive work (energy "
                f"{total:.6g} J, scale {scale:.6g} J); damping only dissipates"))

    def _instability_message(self, what: str) -> str:
        """What was seen, the step against its bound, and what to change."""
        return instability_message(
            f"unstable at step {self.step_count} (t = {self.time:.6g} s): {what}",
            self.time_step, self.critical_time_step, self.integrator, self.omega_max,
            self.damping_rate)

    # -- driver API ------------------------------------------------------------------------------
    def set_loads(self, loads: np.ndarray, indices: np.ndarray | None = None) -> None:
        """External load per unit volume b [N/m^3], all particles (N, 3) or ``indices``.

        Loads on eroded or anchored particles have no effect.
        """
        loads = np.asarray(loads, dtype=np.float64)
        if indices is None:
            if loads.shape != self.load.shape:
                raise ValueError(f"loads: expected shape {self.load.shape}, got {loads.shape}")
            new = loads
        else:
            new = self.load.copy()
            new[indices] = loads
        if not np.isfinite(new).all():
            raise ValueError("loads: expected finite values in N/m^3")
        if self.body.is_2d and np.any(new[:, 2] != 0.0):
            raise ValueError("loads: a 2D body takes no z component")
        K.replace_loads(self.load, np.ascontiguousarray(new), self.free, self.inertia,
                        self.acceleration)

    def set_added_density(self, added_density: np.ndarray | float) -> None:
        """Added mass per unit volume rho_a [kg/m^3] per particle: inertia rho_s + rho_a.

        A partitioned fluid-solid coupling gives the particles that the fluid loads the inertia
        of the fluid they drag (the added-mass correction of ``coupler.coupling.loads``); the loads then
        carry rho_a times the acceleration the fluid saw. Zero restores the plain solid.
        The acceleration follows at once (a = total force / inertia), and the kinetic energy's
        jump from the new inertia enters the energy balance, so the stability check is not
        tripped by it.
        """
        rho_a = np.broadcast_to(np.asarray(added_density, dtype=np.float64), self.inertia.shape)
        if not np.isfinite(rho_a).all() or (rho_a < 0).any():
            raise ValueError("added_density: expected finite values >= 0 in kg/m^3")
        new = self.material.density + rho_a
        if np.array_equal(new, self.inertia):
            return
        before = self.kinetic_energy()
        self.acceleration *= (self.inertia / new)[:, None]
        self.inertia[:] = new
        self.initial_energy += self.kinetic_energy() - before

    def set_bond_states(self, intact: np.ndarray) -> None:
        """Bond states (1 intact, 0 broken) in CSR order, as a restart file holds them.

        Only the states: damage and detachment are the caller's (a restart file holds them).
        """
        self.bonds.bond[:, 3] = intact
        if self._stencil is not None:
            self._stencil.read_states(self.bonds)

    def set_prescribed_velocity(
        self, velocity: Sequence[float] | np.ndarray, where: np.ndarray | None = None
    ) -> None:
        """Velocity [m/s] of anchored particles (all anchored, or the mask/indices ``where``)."""
        sel = self.anchored if where is None else where
        self.prescribed_velocity[sel] = velocity
        self.prescribed_velocity[~self.anchored] = 0.0
        self._anchors_move = bool(np.any(self.prescribed_velocity != 0.0))
        self.velocity[self.anchored] = self.prescribed_velocity[self.anchored]

    def set_state(
        self, displacement: np.ndarray | None = None, velocity: np.ndarray | None = None
    ) -> None:
        """Set u and/or v [SI], recompute forces, and restart the energy balance from here."""
        if displacement is not None:
            self.displacement[:] = displacement
        if velocity is not None:
            self.velocity[:] = velocity
        with self._thread_count():
            self.compute_bond_forces()
            self.update_damage()
            self.compute_acceleration()
        self.external_work = 0.0
        self.damping_work = 0.0
        self.anchor_work = 0.0
        self.fracture_energy_released = 0.0
        self.initial_energy = self.kinetic_energy() + self.strain_energy
        self._energy_floor = 0.0

    @property
    def positions(self) -> np.ndarray:
        """Current positions X + u [m] (not wrapped into a periodic box)."""
        return self.reference_positions + self.displacement

    @property
    def n_particles(self) -> int:
        """Number of particles."""
        return self.body.n_particles

    def kinetic_energy(self) -> float:
        """Kinetic energy of the free particles [J]."""
        K.kinetic_energy(self.velocity, self.volume, self.inertia, self.free, self._ke)
        return float(self._ke.sum())

    def strain_energy_density(self) -> np.ndarray:
        """Strain energy density of every particle, (1/2) sum_j w beta V_j [J/m^3]."""
        b = self.bonds
        out = np.zeros(self.n_particles)
        K.strain_energy_density(
            self.displacement,
            self.volume,
            b.indptr,
            b.partner,
            b.bond,
            b.chunk_start,
            b.bond_length,
            b.inverse_length,
            self._cbeta,
            self.material.spacing,
            out,
        )
        return out

    def momentum(self) -> np.ndarray:
        """Linear momentum of the free particles [kg m/s]."""
        w = self.material.density * self.volume * self.free
        return (w[:, None] * self.velocity).sum(axis=0)

    # -- restart files -------------------------------------------------------------------------
    def save(self, path: str | os.PathLike) -> None:
        """Write the full state to the HDF5 file ``path`` (layout: ``restart.write_state``)."""
        write_state(self, path)

    @classmethod
    def load(cls, path: str | os.PathLike) -> Solid:
        """Rebuild the ``Solid`` that ``save`` wrote; continuing it reproduces the original run."""
        return read_state(cls, path)

    # -- internals -------------------------------------------------------------------------------
    def bond_checksum(self) -> int:
        """CRC32 of the bond list (partners and offsets), the check of a restart file."""
        b = self.bonds
        return zlib.crc32(b.partner.tobytes()) ^ zlib.crc32(b.bond[:, :3].tobytes())

    @contextlib.contextmanager
    def _thread_count(self) -> Iterator[None]:
        before = numba.get_num_threads()
        if before == self.threads:
            yield
            return
        numba.set_num_threads(self.threads)
        try:
            yield
        finally:
            numba.set_num_threads(before)

    def _account_work(self, h: float) -> None:
        self.external_work += float(self._work[:, 0].sum())
        self.damping_work += float(self._work[:, 1].sum())
        # anchors: trapezoid of -V f . du with the forces before and after the increment
        self.anchor_work -= 0.5 * float(self._work[:, 2].sum())
        self._pending_anchor = h if self._anchors_move else 0.0

    def _anchor_half(self, h: float) -> None:
        a = self.anchored
        du = h * self.prescribed_velocity[a]
        self.anchor_work -= 0.5 * float((self.volume[a, None] * self.force[a] * du).sum())
