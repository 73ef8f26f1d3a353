"""``erosim wall --reference body-fitted``: a scene's immersed wall against a body-fitted wall
through the mean pressure gradient G.

From a scene with a plate on its bottom wall, :func:`pair_scenes` derives two channels of the
scene's fluid (its box, grid, fluid height lz - h_p, bulk Re and time step):

- ``two_plates``: a rigid plate of the scene's height on each wall ([plate] walls = 'both'),
  forced as the scene's plate at rest forces the flow: a coupled scene's plate as
  ``[plate] forcing = 'as_coupled'`` with its ``[coupling] marker_layers``,
  ``held_interior_from`` and ``held_interior_components``, a rigid plate as it is; the same
  interface offset and multidirect iterations;
- ``body_fitted``: the same fluid between two body-fitted walls.

:func:`check_wall_pair` runs both and gives G between the plates over G between the
body-fitted walls (:func:`coupler.immersed_wall.gradient.gradient_ratio`): the immersed
walls' mean stress over the body-fitted walls', which does not wander as one wall's stress over
the other's does in one run. Both start from the scene's initial state cut to its fluid
(:func:`fluid_above_plate`).
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np

from coupler.channel.errors import StatsError
from coupler.channel.reference import resolved_wall_gradient
from coupler.immersed_wall.gradient import (
    gradient_statistics,
    interior_layers,
    ratio_of,
    resolved_wall_statistics,
)
from coupler.scene import Scene, SceneError, scene_from_dict

__all__ = ["check_wall_pair", "fluid_above_plate", "pair_scenes"]

#: the state both runs start from, in the wall run's folder
FLUID_STATE = "fluid_state.npz"


def fluid_above_plate(source: Path, layers: int, out: Path) -> dict:
    """The cell layers of the state ``source`` above its bottom ``layers`` (a plate's), saved
    to ``out`` as a state of the fluid alone; returns its meta."""
    with np.load(source) as data:
        meta = json.loads(str(data["meta"]))
        u, p = data["U"], data["p"]
    cut = layers * meta["nx"] * meta["ny"]
    dz = meta["lz"] / meta["nz"]
    new = {**meta, "nz": meta["nz"] - layers, "lz": meta["lz"] - layers * dz,
           "note": f"the {meta['nz'] - layers} cell layers above the plate of {source.name}"}
    np.savez_compressed(out, U=u[cut:], p=p[cut:], meta=json.dumps(new))
    return new


def _fluid_state(scene: Scene, layers: int, out: Path) -> Path | None:
    """The scene's initial state as a state of its fluid alone: the state itself when it holds
    the fluid alone, else its cell layers above the plate written to ``out``; None for a scene
    that starts from no state."""
    f = scene["flow"]
    if f["initial"] != "state":
        return None
    path = scene.resolve(f["initial_state"])
    with np.load(path) as data:
        nz = json.loads(str(data["meta"]))["nz"]
    d = scene["domain"]
    if nz == d["nz"] - layers:
        return path
    if nz != d["nz"]:
        raise SceneError(f"[flow] initial_state = {f['initial_state']!r} holds {nz} cell layers: "
                         f"expected the scene's {d['nz']} or its fluid's {d['nz'] - layers}")
    out.parent.mkdir(parents=True, exist_ok=True)
    fluid_above_plate(path, layers, out)
    return out


def pair_scenes(scene: Scene, duration: float, write_every: float,
                fluid_state: Path) -> tuple[Scene, Scene]:
    """The two-plate channel and the body-fitted channel of ``scene``'s fluid, each to
    ``duration``, written every ``write_every`` (the two-plate channel keeps every written
    time: :func:`~coupler.immersed_wall.gradient.interior_layers` averages over them).
    ``fluid_state``: where the scene's start is written, cut to its fluid, if it needs cutting.

    Raises
    ------
    SceneError
        Without a plate, with a plate on both walls already, or with a moving plate.
    """
    p = scene["plate"]
    if not p["enabled"]:
        raise SceneError(f"{scene.name}: erosim wall needs a plate ([plate] enabled = true)")
    if p["walls"] != "bottom":
        raise SceneError(f"{scene.name}: [plate] walls = {p['walls']!r}: the reference pair is "
                         "derived from a scene with its plate on the bottom wall")
    if any(p["velocity"]):
        raise SceneError(f"{scene.name}: [plate] velocity = {list(p['velocity'])}: the "
                         "reference is a plate at rest")
    if duration <= 0 or write_every <= 0 or write_every > duration:
        raise SceneError(f"erosim wall: --time {duration:g} and --write-every {write_every:g}: "
                         "expected 0 < write-every <= time")
    layers = round(p["height"] / scene.cell_size)
    state = _fluid_state(scene, layers, fluid_state)
    values = copy.deepcopy(scene.values)
    values["time"].update(end_time=duration, write_interval=write_every)
    if state is not None:
        values["flow"]["initial_state"] = str(state.resolve())
    coupled = values["coupling"]["enabled"]
    values["coupling"]["enabled"] = False  # its forcing keys stay: as_coupled reads them
    d = values["domain"]
    fluid_lz, fluid_nz = d["lz"] - p["height"], d["nz"] - layers

    plates = copy.deepcopy(values)
    plates["scene"]["name"] = f"{scene.name}-two-plates"
    plates["domain"].update(lz=fluid_lz + 2 * p["height"], nz=fluid_nz + 2 * layers)
    plates["plate"].update(walls="both", markers="file", base="no_slip",
                           forcing="as_coupled" if coupled else p["forcing"])
    plates["time"]["purge_write"] = 0
    fitted = copy.deepcopy(values)
    fitted["scene"]["name"] = f"{scene.name}-body-fitted"
    fitted["domain"].update(lz=fluid_lz, nz=fluid_nz)
    fitted["plate"]["enabled"] = False
    return (scene_from_dict(plates, source=scene.source),
            scene_from_dict(fitted, source=scene.source))


def check_wall_pair(scene: Scene, case: Path, duration: float, average_from: float,
                    write_every: float, nranks: int, restart: bool = False, say=print,
                    reference: str = "body-fitted") -> dict:
    """Run :func:`pair_scenes` in ``case/two_plates`` and ``case/body_fitted`` (``restart``:
    continue both from their latest written times to the longer ``duration``) and return (and
    write to ``case/wall.json``) G's ratio from ``average_from`` on, each G's statistics and
    the interior's flow per layer (where 4 written times follow ``average_from``).
    ``reference = "resolved"`` runs the two-plate channel alone and takes the resolved wall's
    G for the reference (:func:`coupler.immersed_wall.gradient.resolved_wall_statistics`).

    Raises
    ------
    FileNotFoundError
        ``restart`` without the runs in ``case``.
    """
    if not 0 <= average_from < duration:
        raise SceneError(f"erosim wall: --average-from {average_from:g}: expected in "
                         f"[0, {duration:g}) (the run's time)")
    if reference not in ("body-fitted", "resolved"):
        raise SceneError(f"erosim wall: --reference {reference!r}: expected 'body-fitted' or "
                         "'resolved'")
    if reference == "resolved":  # refused before the run where the DNS does not apply
        try:
            resolved_wall_gradient(scene["flow"]["reynolds_bulk"])
        except StatsError as error:
            raise SceneError(f"erosim wall --reference resolved: {error}") from None
    from coupler.foam.prepare import prepare_case
    from coupler.foam.run import run_case

    case = Path(case)
    runs = dict(zip(("two_plates", "body_fitted"),
                    pair_scenes(scene, duration, write_every, case / FLUID_STATE)))
    if reference == "resolved":
        del runs["body_fitted"]
    labels = {"two_plates": "its fluid between two such plates",
              "body_fitted": "its fluid between body-fitted walls"}
    for name, run in runs.items():
        say(f"[erosim] '{scene.name}': {labels[name]} for {duration:g} T0; log: "
            f"{case / name / 'log.pimpleFoam'}")
        prepare_case(run, case / name, nranks, restart=restart, say=say)
        run_case(case / name, nranks=nranks)
    immersed = gradient_statistics(case / "two_plates", average_from)
    against = (resolved_wall_statistics(scene["flow"]["reynolds_bulk"], immersed["fluid_height"])
               if reference == "resolved" else
               gradient_statistics(case / "body_fitted", average_from))
    out = ratio_of(immersed, against)
    out.update(scene=scene.name, duration=duration, reference=reference)
    try:
        out["interior_layers"] = interior_layers(case / "two_plates", average_from)
    except StatsError as error:
        say(f"[erosim] no interior flow per layer: {error}")
    (case / "wall.json").write_text(json.dumps(out, indent=2) + "\n")
    say(f"[erosim] {describe_wall_pair(out)}")
    say(f"[erosim] wrote {case / 'wall.json'} (a rigid wall: 1)")
    return out


def describe_wall_pair(out: dict) -> str:
    """One line of :func:`check_wall_pair`'s result."""
    a = out["immersed"]
    resolved = out.get("reference") == "resolved"
    line = (f"G between the immersed plates / G between "
            f"{'resolved walls (DNS)' if resolved else 'body-fitted walls'} = "
            f"{out['ratio']:.4f} +- {out['standard_error']:.4f} over t = {a['span'][0]:.4g}-"
            f"{a['span'][1]:.4g}; (1.5 % needs {out['time_for_target']:.0f} T0 of "
            f"{'the run' if resolved else 'each run'})")
    if "interior_layers" in out:
        line += "; interior u from the faces down " + " ".join(
            f"{m:+.4f}" for m in out["interior_layers"]["mean"])
    return line
