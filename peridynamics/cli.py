"""``erosim-solid``: run a standalone solid scene (e.g. a plate under a surface traction).

Usage::

    erosim-solid SCENE.toml [--output DIR] [--duration SECONDS] [--restart STATE.h5]

Writes to the output folder: ``particles.pvd`` + ``particles_*.vtu`` (open the .pvd in
ParaView), ``history.csv`` (time, energies, damage, erosion, top displacement), and
``state.h5`` (restart). One progress line per ``run.progress_every`` steps.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from .body import Body
from .build import material_from, solid_from
from .output import ParticleWriter, load_state, save_state
from .scene import load_scene
from .solid import InstabilityError, Solid

__all__ = ["build_solid", "main"]


def build_solid(scene: dict) -> Solid:
    """The ``Solid`` of a validated standalone scene, with its surface traction applied."""
    sol, lat, run = scene["solid"], scene["lattice"], scene["run"]
    material = material_from(sol, lat["spacing"], lat["thickness"])
    body = Body.box(lat["shape"], lat["spacing"], periodic=lat["periodic"],
                    anchored_layers=sol["anchored_layers"])
    solid = solid_from(body, material, sol, run["time_step"], run["force_time_step"])
    apply_surface_traction(solid, scene["load"]["surface_traction"])
    return solid


def apply_surface_traction(solid: Solid, traction) -> None:
    """Traction [Pa] on the top layer as the load per unit volume tau / dx."""
    loads = np.zeros((solid.n_particles, 3))
    loads[solid.body.layer(-1)] = np.asarray(traction, float) / solid.material.spacing
    solid.set_loads(loads)


def _history_line(solid: Solid, top: np.ndarray) -> str:
    ke = solid.kinetic_energy()
    u_top = solid.displacement[top].mean(axis=0)
    return (
        f"{solid.time:.9g},{solid.step_count},{ke:.9g},{solid.strain_energy:.9g},"
        f"{solid.external_work:.9g},{solid.damping_work:.9g},"
        f"{solid.fracture_energy_released:.9g},{solid.damage.max():.9g},"
        f"{int(solid.eroded.sum())},{u_top[0]:.9g},{u_top[1]:.9g},{u_top[2]:.9g}\n"
    )


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``erosim-solid``; returns the exit status."""
    parser = argparse.ArgumentParser(prog="erosim-solid", description=__doc__.split("\n")[0])
    parser.add_argument("scene", help="TOML scene file")
    parser.add_argument("--output", help="output folder (default: run.output_dir)")
    parser.add_argument("--duration", type=float, help="physical time [s] (default: run.duration)")
    parser.add_argument("--restart", help="continue from this state.h5")
    args = parser.parse_args(argv)
    try:
        scene = load_scene(args.scene)
    except (OSError, ValueError) as err:
        print(f"erosim-solid: {err}", file=sys.stderr)
        return 2
    run = scene["run"]
    out = Path(args.output or run["output_dir"])
    out.mkdir(parents=True, exist_ok=True)
    duration = args.duration if args.duration is not None else run["duration"]
    t0 = time.perf_counter()
    try:
        solid = load_state(args.restart) if args.restart else build_solid(scene)
    except ValueError as err:
        print(f"erosim-solid: {err}", file=sys.stderr)
        return 2
    b = solid.bonds
    print(
        f"erosim-solid: {solid.n_particles} particles, {b.n_bonds} bonds "
        f"({b.bytes_per_bond:.1f} B/bond), built in {time.perf_counter() - t0:.2f} s"
    )
    print(
        f"  dt = {solid.time_step:.6g} s (critical {solid.critical_time_step:.6g} s, "
        f"{solid.integrator}; thesis estimate {solid.material.thesis_time_step():.6g} s)"
    )
    writer = ParticleWriter(out)
    top = solid.body.layer(-1)
    history = (out / "history.csv").open("a" if args.restart else "w")
    if not args.restart:
        history.write(
            "time,step,kinetic_energy,strain_energy,external_work,damping_work,"
            "fracture_energy,max_damage,eroded,u_top_x,u_top_y,u_top_z\n"
        )
    writer.write(solid)
    history.write(_history_line(solid, top))
    t_end = solid.time + duration
    next_frame = solid.time + run["output_interval"]
    wall = time.perf_counter()
    try:
        while solid.time < t_end * (1 - 1e-12):
            window = min(next_frame, t_end) - solid.time
            steps = solid.advance(window)
            history.write(_history_line(solid, top))
            if solid.step_count // run["progress_every"] != (solid.step_count - steps) // run[
                "progress_every"
            ] or solid.time >= t_end * (1 - 1e-12):
                u = solid.displacement[top].mean(axis=0)
                print(
                    f"  step {solid.step_count:7d}  t = {solid.time:.5g} s  "
                    f"KE = {solid.kinetic_energy():.4g} J  U = {solid.strain_energy:.4g} J  "
                    f"u_top = ({u[0]:.4g}, {u[1]:.4g}, {u[2]:.4g}) m  "
                    f"max damage {solid.damage.max():.3f}  eroded {int(solid.eroded.sum())}  "
                    f"[{time.perf_counter() - wall:.1f} s]",
                    flush=True,
                )
            if solid.time >= next_frame * (1 - 1e-12):
                writer.write(solid)
                next_frame += run["output_interval"]
    except InstabilityError as err:
        print(f"erosim-solid: {err}", file=sys.stderr)
        save_state(solid, out / "state_unstable.h5")
        return 3
    finally:
        history.close()
    save_state(solid, out / "state.h5")
    print(f"erosim-solid: done, {solid.step_count} steps; output in {out}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
