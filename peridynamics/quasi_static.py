"""The quasi-static plate (``[solid] dynamics = 'quasi-static'``): each window, equilibrium.

A stiff solid under the flow's loads (a soil: E of MPa under ~1 Pa) deforms by a millionth of
its size, its inertia plays no part, and its explicit step would be hundreds of times shorter
than a coupling window. What the window needs is the equilibrium under its loads, the bonds
that break there and the particles that detach. ``QuasiStatic.advance`` finds it:

1. equilibrium, f_bond(u) + b = 0 on the free particles (the PMB force of 3.4-3.6, nothing
   breaking), by Newton: u += K_t^-1 R(u), R = f_bond(u) + b, K_t the tangent stiffness at u
   over the intact bonds (its tension term holds a particle whose last bonds lie in a line),
   a step that raises |R| halved, until |R| <= tolerance |b| (1e-6 by default). Each solve is
   conjugate gradients (scipy) on V K_t (symmetric; a step CG leaves at its iteration cap is
   taken as it is, an inexact Newton step), preconditioned by the exact inverse of
   the intact lattice's stiffness at rest (``LatticeInverse``): along a body's periodic axes
   the intact lattice is translation invariant, so that stiffness is block diagonal over the
   wavevectors of those axes, a dense Hermitian block over the free sites of the other axes
   each, inverted once. The undamaged plate at small strain converges in one iteration;
   damage and strain cost a few (``benchmarks/quasi_static_solvers.py`` measures the
   alternatives);
2. the bonds stretched beyond s0 break (the same pass as the dynamic solver's); particles whose
   bonds are all broken detach, and so do fragments that no intact bond path joins to the
   anchors (no equilibrium holds them: the flow carries them off);
3. back to 1 until a round breaks nothing, at most ``rounds`` rounds: a window that still
   breaks bonds after them is a cascade, and the run stops saying so. Where Newton finds no
   equilibrium near the present state (a loaded patch half torn off), the bonds its last
   iterate stretches beyond s0 break and the round goes on: the plate fails where it cannot
   hold. If that iterate breaks none, the run stops.

The velocity a window reports is its displacement's change over the window.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse.linalg as spla

from . import kernels as K
from .material import lattice_offsets

if TYPE_CHECKING:  # pragma: no cover
    from .solid import Solid

__all__ = ["LatticeInverse", "NoEquilibrium", "QuasiStatic", "QuasiStaticError"]

NEWTON_STEPS = 50
"""Newton steps per equilibrium at most (one or two for the small strains of a soil)."""
STALL_STEPS = 6
"""Newton steps without halving the best residual so far after which no equilibrium is near."""
BACKTRACKS = 6
"""Halvings of a Newton step that raised the residual, at most, before the next step."""
LARGEST_BLOCK = 4000
"""The largest dense block ``LatticeInverse`` inverts (free sites of the non-periodic axes x
components); larger bodies are preconditioned by their diagonal."""


class QuasiStaticError(RuntimeError):
    """No equilibrium was found, or breaking cascaded through the plate."""


class NoEquilibrium(QuasiStaticError):
    """Newton found no equilibrium near the present state."""


class LatticeInverse:
    """The exact inverse of the intact lattice's linearised stiffness, by Fourier transform
    along the body's periodic axes (see the module doc), applied to free-particle vectors.

    ``LatticeInverse.of(solid)`` is ``None`` where it does not hold: not a full box, volumes
    not uniform, anchors not the same along a periodic axis, or a block above
    ``LARGEST_BLOCK``.
    """

    def __init__(self, solid: Solid) -> None:
        body = solid.body
        shape = np.array(body.shape)
        self.comps = 2 if body.is_2d else 3
        self.p_axes = [a for a in range(3) if body.periodic[a] and shape[a] > 1]
        self.d_axes = [a for a in range(3) if a not in self.p_axes]
        li = body.lattice_index.astype(np.int64)
        d_shape = tuple(int(shape[a]) for a in self.d_axes)
        self.d_of = np.ravel_multi_index(tuple(li[:, a] for a in self.d_axes), d_shape)
        anchored_d = np.zeros(int(np.prod(d_shape)), dtype=bool)
        anchored_d[self.d_of[solid.anchored]] = True
        free_d = np.flatnonzero(~anchored_d)
        self.slot = np.full(len(anchored_d), -1, dtype=np.int64)
        self.slot[free_d] = np.arange(len(free_d))
        self.p_shape = tuple(int(shape[a]) for a in self.p_axes)
        self.li = li
        m, c = len(free_d), self.comps
        # wavenumbers of the periodic axes (radians a site), the last one halved (rfftn)
        ks = [2 * np.pi * np.fft.fftfreq(n) for n in self.p_shape[:-1]]
        if self.p_shape:
            ks.append(2 * np.pi * np.fft.rfftfreq(self.p_shape[-1]))
        grids = np.meshgrid(*ks, indexing="ij") if ks else []
        nk = int(np.prod([len(k) for k in ks])) if ks else 1
        block = np.zeros((nk, m, c, m, c), dtype=np.complex128)
        b = solid.bonds
        offsets = lattice_offsets(solid.material.horizon_ratio, solid.material.dimension)
        volume = float(solid.volume[0])
        dx = solid.material.spacing
        d_coord = np.array(np.unravel_index(free_d, d_shape)).T  # (m, len(D))
        for o in offsets:
            n2 = int(o @ o)
            il = float(b.inverse_length[n2])
            e = (o * dx * il)[:c]
            coeff = float(solid._cbeta[n2]) * il * volume * np.outer(e, e)  # C_o
            phase = np.exp(1j * sum(g.ravel() * o[a] for g, a in zip(grids, self.p_axes,
                                                                      strict=True))) \
                if grids else np.ones(1)
            partner = d_coord + o[self.d_axes]
            inside = np.all((partner >= 0) & (partner < np.array(d_shape)), axis=1)
            for row in np.flatnonzero(inside):
                block[:, row, :, row, :] += coeff
                col = self.slot[np.ravel_multi_index(tuple(partner[row]), d_shape)]
                if col >= 0:
                    block[:, row, :, col, :] -= phase[:, None, None] * coeff
        self.inverse = np.linalg.inv(block.reshape(nk, m * c, m * c)) / volume  # (V A)^-1

    @classmethod
    def of(cls, solid: Solid) -> LatticeInverse | None:
        body = solid.body
        shape = np.array(body.shape)
        if body.n_particles != int(np.prod(shape)) or np.ptp(solid.volume) > 1e-12 * float(
                solid.volume.max()):
            return None
        p_axes = [a for a in range(3) if body.periodic[a] and shape[a] > 1]
        grid = np.zeros(tuple(shape), dtype=bool)
        li = body.lattice_index
        grid[li[:, 0], li[:, 1], li[:, 2]] = solid.anchored
        for a in p_axes:  # anchors the same along each periodic axis
            if not np.array_equal(grid, np.roll(grid, 1, axis=a)):
                return None
        d_sites = int(np.prod([shape[a] for a in range(3) if a not in p_axes]))
        comps = 2 if body.is_2d else 3
        if d_sites * comps > LARGEST_BLOCK:
            return None
        return cls(solid)

    def apply(self, r: np.ndarray, particles: np.ndarray) -> np.ndarray:
        """(V A)^-1 r for r (n, comps) on ``particles`` (free ones), zero elsewhere."""
        c = self.comps
        m = self.inverse.shape[1] // c
        work = np.zeros((*self.p_shape, m, c))
        li = self.li[particles]
        where = tuple(li[:, a] for a in self.p_axes) + (self.slot[self.d_of[particles]],)
        work[where] = r
        p = len(self.p_axes)
        spectrum = np.fft.rfftn(work, axes=tuple(range(p))) if p else work.astype(complex)
        flat = spectrum.reshape(-1, m * c)
        solved = np.einsum("kij,kj->ki", self.inverse, flat).reshape(spectrum.shape)
        back = np.fft.irfftn(solved, s=self.p_shape, axes=tuple(range(p))) if p \
            else solved.real
        return back[where]


class QuasiStatic:
    """Equilibrium, breaking and detachment of one ``Solid`` per window (see the module doc)."""

    def __init__(self, solid: Solid, tolerance: float = 1e-6) -> None:
        if not solid.anchored.any():
            raise ValueError("dynamics = 'quasi-static' needs anchored particles (an unanchored "
                             "body has no equilibrium under loads)")
        self.solid = solid
        self.tolerance = float(tolerance)
        self.comps = 2 if solid.body.is_2d else 3
        self.inverse = LatticeInverse.of(solid)
        self.last_iterations = 0  # conjugate-gradient iterations of the last window
        self.last_rounds = 0
        self.last_residual = 0.0  # |R| / |b| of the last equilibrium
        #: called with a line of progress each round that broke bonds and at the end of such a
        #: window (None: quiet)
        self.progress: Callable[[str], None] | None = None

    @property
    def iterations(self) -> int:
        """CG iterations a Newton step at most (``Solid.quasi_static_iterations``)."""
        return self.solid.quasi_static_iterations

    @property
    def rounds(self) -> int:
        """Rounds of breaking a window at most (``Solid.quasi_static_rounds``)."""
        return self.solid.quasi_static_rounds

    # -- pieces -------------------------------------------------------------------------------
    def _force(self) -> np.ndarray:
        """f_bond(u) [N/m^3] with no bond breaking."""
        self.solid.compute_bond_forces(critical_stretch=math.inf)
        return self.solid.force

    def _operator(self, particles: np.ndarray) -> spla.LinearOperator:
        """V K_t on the free particles' components: the tangent stiffness at the present
        displacement over the intact bonds (``kernels.tangent_stiffness_product``)."""
        s, b, c = self.solid, self.solid.bonds, self.comps
        full, out = np.zeros((s.n_particles, 3)), np.zeros((s.n_particles, 3))
        vol = s.volume[particles, None]

        def product(x):
            full[particles, :c] = x.reshape(-1, c)
            K.tangent_stiffness_product(s.displacement, full, s.volume, b.indptr, b.partner,
                                        b.bond, b.chunk_start, b.inverse_length, s._cbeta,
                                        s.material.spacing, out)
            return (-vol * out[particles, :c]).ravel()

        n = len(particles) * c
        return spla.LinearOperator((n, n), matvec=product, dtype=np.float64)

    def _preconditioner(self, particles: np.ndarray) -> spla.LinearOperator:
        s, c, n = self.solid, self.comps, len(self.solid.free)
        if self.inverse is not None:
            inverse = self.inverse

            def apply(x):
                return inverse.apply(x.reshape(-1, c), particles).ravel()
        else:  # the diagonal of V A over the intact bonds
            b = s.bonds
            owner = b.owner()
            n2 = (b.bond[:, :3].astype(np.int64) ** 2).sum(axis=1)
            il = b.inverse_length[n2]
            e = b.bond[:, :3] * s.material.spacing * il[:, None]
            w = (b.bond[:, 3] != 0) * s._cbeta[n2] * il * s.volume[owner] * s.volume[b.partner]
            diag = np.zeros((n, 3))
            for a in range(3):
                diag[:, a] = np.bincount(owner, w * e[:, a] ** 2, n) + np.bincount(
                    b.partner, w * e[:, a] ** 2, n)
            inv = 1.0 / np.maximum(diag[particles, :c], 1e-300).ravel()

            def apply(x):
                return inv * x
        size = len(particles) * c
        return spla.LinearOperator((size, size), matvec=apply, dtype=np.float64)

    def equilibrate(self) -> None:
        """Newton to |R| <= tolerance |b| on the free particles (module doc, 1; without loads,
        to a tolerance of the bonds' first residual)."""
        s, c = self.solid, self.comps
        particles = np.flatnonzero(s.free)
        if len(particles) == 0:
            return
        load = s.load[particles, :c]
        scale = float(np.linalg.norm(load))
        a, m = self._operator(particles), self._preconditioner(particles)
        vol = s.volume[particles, None]
        step, previous, halvings = None, math.inf, 0
        best, best_at, short = math.inf, 0, 0
        for newton in range(NEWTON_STEPS):
            r = self._force()[particles, :c] + load
            norm = float(np.linalg.norm(r))
            if scale == 0.0:  # no load (what it held has left): relax the bonds' own force
                scale = norm
            self.last_residual = norm / scale if scale > 0 else 0.0
            if not math.isfinite(norm):
                raise QuasiStaticError(self._message(f"the equilibrium's residual is {norm}"))
            if norm <= self.tolerance * scale or norm == 0.0:
                return
            if norm < 0.5 * best:
                best, best_at = norm, newton
            elif newton - best_at >= STALL_STEPS:
                raise NoEquilibrium(self._message(
                    f"no equilibrium: {STALL_STEPS} Newton steps did not halve the residual "
                    f"({norm / scale:.3g} of the load; CG stopped at its cap of "
                    f"{self.iterations} iterations in {short} of {newton} steps): raise [solid] "
                    "quasi_static_iterations if CG stopped short, else use [solid] dynamics = "
                    "'inertial'"))
            if step is not None and norm > previous and halvings < BACKTRACKS:
                step *= 0.5  # the step overshot: take back half of it
                s.displacement[particles, :c] -= step
                halvings += 1
                continue
            du, info = spla.cg(a, (vol * r).ravel(), rtol=0.0,
                               atol=0.1 * self.tolerance * scale * float(vol.max()),
                               maxiter=self.iterations, M=m, callback=self._count)
            short += info != 0  # an inexact Newton step: CG stopped at its cap
            step, previous, halvings = du.reshape(-1, c), norm, 0
            s.displacement[particles, :c] += step
        raise NoEquilibrium(self._message(
            f"no equilibrium in {NEWTON_STEPS} Newton steps (residual {norm / scale:.3g} of the "
            "load): the plate has no equilibrium near this one (a collapse); use [solid] "
            "dynamics = 'inertial'"))

    def _count(self, _x: np.ndarray) -> None:
        self.last_iterations += 1

    def _message(self, what: str) -> str:
        s = self.solid
        return (f"quasi-static plate at t = {s.time:.6g} s (window {s.step_count + 1}): {what}; "
                "everything written so far is kept")

    # -- the window ---------------------------------------------------------------------------
    def advance(self, duration: float) -> int:
        """Equilibrium, breaking and detachment under the present loads for a window of
        ``duration`` [s] (module doc); the velocity is the displacement's change over it."""
        s = self.solid
        before = s.displacement.copy()
        s.displacement[s.anchored] += duration * s.prescribed_velocity[s.anchored]
        self.last_iterations = 0
        window_start = s.bonds_broken
        for rounds in range(1, self.rounds + 1):
            failed = None
            try:
                self.equilibrate()
            except NoEquilibrium as stop:  # it fails where its last iterate overstretches
                failed = stop
            round_start = s.bonds_broken
            s.compute_bond_forces()  # breaks the bonds stretched beyond s0
            detached = s.update_damage()  # and detaches the fragments it cuts off
            if s.bonds_broken == round_start:
                if failed is not None:
                    raise failed
                break  # the equilibrium holds every bond left
            if self.progress is not None:
                self.progress(f"round {rounds}: {s.bonds_broken - round_start} bonds broke"
                              f"{' (no equilibrium before)' if failed else ''}, {detached} "
                              f"particles detached, {self.last_iterations} CG "
                              "iterations so far this window")
        else:
            n, total = s.bonds_broken - round_start, s.bonds_broken - window_start
            raise QuasiStaticError(self._message(
                f"breaking cascades: round {rounds} still broke {n} bonds ({total} in this "
                f"window, {100 * total / s.bonds.n_bonds:.3g} % of the plate's): the window's "
                "loads break what the last break loaded; raise [solid] quasi_static_rounds if "
                "the plate is still settling, or the material's strength ([solid] "
                "fracture_energy)"))
        self.last_rounds = rounds
        if self.progress is not None and rounds > 1:
            self.progress(f"t = {s.time + duration:.6g} s: {rounds} rounds of breaking, "
                          f"{self.last_iterations} CG iterations, {s.bonds_broken} bonds broken")
        s.velocity[:] = (s.displacement - before) / duration
        s.velocity[~s.free & ~s.anchored] = 0.0
        s.acceleration[:] = 0.0
        s.advance_clock(duration)
        return 1
