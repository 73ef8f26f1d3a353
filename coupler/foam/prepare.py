"""What ``erosim run`` does with the case on disk before it runs: write it, update it, take a
restart's scene changes, or run it as it is.

A case folder records the scene it was written from (``erosim_case.json``: the scene's values,
their digest and the MPI ranks). Before a run:

1. no case yet: write it;
2. a case whose scene digest and ranks match: run it as it is on disk (hand edits kept);
3. a case written from another scene (or for other ranks): update the entries the scene owns;
4. ``--restart``: continue the run from its checkpoints. The checkpoints hold the mesh, the
   plate and the material, so a restart refuses any change in :data:`RESTART_FROZEN`; changes
   elsewhere (time, coupling, exchange, ...) are written to the case and said.

Each decision prints one line (and one per entry set).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from coupler.foam.case import write_case
from coupler.foam.case_info import CASE_INFO, read_case_info
from coupler.scene import Scene, SceneError

__all__ = ["RESTART_FROZEN", "apply_restart_changes", "case_is_up_to_date", "frozen_changes",
           "prepare_case", "scene_changes"]

#: Sections a restart must not change: the checkpoints hold this mesh, plate and material.
RESTART_FROZEN = ("domain", "plate", "solid", "units")

Say = Callable[[str], None]


def _stored(scene: Scene) -> dict[str, dict[str, Any]]:
    """The scene's values as the case info stores them (lists, not tuples)."""
    return json.loads(json.dumps(scene.values))


def case_is_up_to_date(info: dict[str, Any], scene: Scene, nranks: int) -> bool:
    """Whether a case's info (:func:`~coupler.foam.case.read_case_info`) was written from this
    scene for ``nranks`` MPI ranks."""
    return info["scene_digest"] == scene.digest() and info.get("ranks") == nranks


def frozen_changes(old: dict[str, dict[str, Any]], new: dict[str, dict[str, Any]]) -> list[str]:
    """``[section] key = old -> new`` for every key of :data:`RESTART_FROZEN` that differs."""
    return [f"[{section}] {key} = {old.get(section, {}).get(key)!r} -> {value!r}"
            for section in RESTART_FROZEN for key, value in new[section].items()
            if old.get(section, {}).get(key) != value]


def scene_changes(old: dict[str, dict[str, Any]], new: dict[str, dict[str, Any]]) -> list[str]:
    """``[section] key`` for every key of ``new`` whose value differs from ``old``'s."""
    return [f"[{section}] {key}" for section in new for key in new[section]
            if old.get(section, {}).get(key) != new[section][key]]


def apply_restart_changes(scene: Scene, case: Path, nranks: int, say: Say = print) -> None:
    """``--restart``: write the scene's changes to time, coupling, exchange, ... into ``case``
    and refuse the ones the checkpoints cannot follow (mesh, plate, material, scales).

    Raises
    ------
    SceneError
        If the scene changes a key of :data:`RESTART_FROZEN`.
    """
    info = read_case_info(case)
    old = info["scene"]
    new = _stored(scene)
    frozen = frozen_changes(old, new)
    if frozen:
        raise SceneError(f"--restart continues the run in {case}, whose checkpoints hold its "
                         f"mesh, plate and material; the scene changes {'; '.join(frozen)}. "
                         "Write a new case (another -o) to run that")
    if case_is_up_to_date(info, scene, nranks):
        say(f"[erosim] {case}: continuing the case as it is on disk")
        return
    changed = scene_changes(old, new)
    write_case(scene, case, nranks=nranks)
    say(f"[erosim] {case}: continuing with the scene's changes: "
        f"{', '.join(changed) or f'{nranks} rank(s)'}")


def prepare_case(scene: Scene, case: Path, nranks: int, restart: bool = False,
                 say: Say = print) -> None:
    """Bring ``case`` to the scene before a run: write, update, take a restart's changes, or
    leave it as it is (see the module's steps).

    Raises
    ------
    FileNotFoundError
        ``restart`` without a case in ``case``.
    SceneError
        A restart that changes a key of :data:`RESTART_FROZEN`.
    """
    exists = (case / CASE_INFO).exists()
    if restart and not exists:
        raise FileNotFoundError(f"--restart: {case} holds no case to continue")
    if restart:
        apply_restart_changes(scene, case, nranks, say)
    elif exists:
        if case_is_up_to_date(read_case_info(case), scene, nranks):
            say(f"[erosim] {case}: case up to date with the scene; running it as it is on disk")
        else:
            changed = write_case(scene, case, nranks=nranks)
            say(f"[erosim] {case}: scene changed; updated {len(changed)} owned entries "
                "(hand edits elsewhere kept)")
            for entry in changed:
                say(f"[erosim]   set {entry}")
    else:
        write_case(scene, case, nranks=nranks)
        say(f"[erosim] wrote case '{scene.name}' to {case} ({scene.ncells} cells)")
