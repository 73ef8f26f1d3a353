"""``erosim wall``: a scene's plate held at rest under its own flow, and the stress it carries.

The immersed-boundary wall is calibrated per grid and forcing (docs/results.md, "Immersed
boundary"): a user who changes a scene's grid, its forcing layers (``[coupling] marker_layers``,
``held_interior_from``), its plate's base (``[plate] base``) or its interface offset checks the
wall with this before a coupled run. The scene's fluid runs for ``duration`` time units with the
plate at rest (a coupled scene: all of it its spin-up, the solid never released; a rigid plate:
the case as it is), writing about every ``write_every`` time units, and then
:func:`coupler.immersed_wall.budget.wall_budget` from ``average_from`` on gives the plate's stress
over the same run's rigid top wall (per step and at the written times, with standard errors),
the whole lower boundary's (plate and bottom wall), the bottom wall's share and the plate's
interior flow per cell layer. A rigid wall would give 1: the run's top wall is the reference.
Written to ``<case>/wall.json``.
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

from coupler.immersed_wall.budget import describe_wall_budget, wall_budget
from coupler.scene import Scene, SceneError, scene_from_dict

__all__ = ["check_wall", "wall_scene"]

#: the fastest velocity of a channel at Re_b 4500 over its bulk one is about 1.15; 1.3 keeps the
#: estimate of the time step (for the write interval of a coupled run) on the short side
PEAK_OVER_BULK = 1.3


def wall_scene(scene: Scene, duration: float, write_every: float) -> Scene:
    """The scene to ``duration`` with its plate at rest throughout: a coupled scene's spin-up
    covers the run (its checkpoints, and so its written times, about every ``write_every``:
    the number of windows estimated from the Courant-limited step); a rigid plate's written
    every ``write_every``.

    Raises
    ------
    SceneError
        Without a plate, or for a duration or interval that is not positive.
    """
    if not scene["plate"]["enabled"]:
        raise SceneError(f"{scene.name}: erosim wall needs a plate ([plate] enabled = true)")
    if duration <= 0 or write_every <= 0 or write_every > duration:
        raise SceneError(f"erosim wall: --time {duration:g} and --write-every {write_every:g}: "
                         "expected 0 < write-every <= time")
    values = copy.deepcopy(scene.values)
    values["time"]["end_time"] = duration
    c = values["coupling"]
    if c["enabled"]:
        step = min(values["time"]["max_dt"],
                   values["time"]["max_courant"] * scene.cell_size / PEAK_OVER_BULK)
        windows = math.ceil(duration / (step * c["window_steps"]))
        c["spinup_windows"] = 2 * windows + 10  # never released, whatever the steps
        c["checkpoint_every"] = max(1, round(write_every / (step * c["window_steps"])))
    else:
        values["time"]["write_interval"] = write_every
    return scene_from_dict(values, source=scene.source)


def check_wall(scene: Scene, case: Path, duration: float, average_from: float,
               write_every: float, nranks: int, restart: bool = False, say=print) -> dict:
    """Run :func:`wall_scene` in ``case`` and return (and write to ``case/wall.json``) its
    :func:`~coupler.immersed_wall.budget.wall_budget` from ``average_from`` on. ``restart``: continue
    the wall run in ``case`` from its latest checkpoint to the (longer) ``duration``, for a
    longer average.

    Raises
    ------
    FileNotFoundError
        ``restart`` without a run (or a checkpoint) in ``case``.
    """
    if not 0 <= average_from < duration:
        raise SceneError(f"erosim wall: --average-from {average_from:g}: expected in "
                         f"[0, {duration:g}) (the run's time)")
    from coupler.foam.prepare import prepare_case
    from coupler.foam.run import run_case

    held = wall_scene(scene, duration, write_every)
    prepare_case(held, case, nranks, restart=restart, say=say)
    if held["coupling"]["enabled"]:
        from coupler.coupling import CoupledRun

        say(f"[erosim] the plate of '{scene.name}' at rest for {duration:g} T0 (spin-up "
            f"windows only); logs in {case}")
        summary = CoupledRun(case, nranks=nranks, restart=restart).run()
        say(f"[erosim] {summary.windows} windows, t = {summary.fluid_time:.5g} T0")
    else:
        say(f"[erosim] the rigid plate of '{scene.name}' for {duration:g} T0; log: "
            f"{case / 'log.pimpleFoam'}")
        run_case(case, nranks=nranks)
    out = wall_budget(case, average_from)
    out["scene"] = scene.name
    out["duration"] = duration
    (case / "wall.json").write_text(json.dumps(out, indent=2) + "\n")
    say(f"[erosim] {describe_wall_budget(out)}")
    say(f"[erosim] wrote {case / 'wall.json'} (a rigid wall: 1; the stress ratio's standard "
        "error falls as 1 / sqrt(time averaged))")
    return out
