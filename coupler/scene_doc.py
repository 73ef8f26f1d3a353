"""The scene key tables of ``docs/scenes.md``, made from the scene schemas.

Usage (the page's path is given: the package knows nothing of the repository's docs)::

    python -m coupler.scene_doc docs/scenes.md           # rewrite the page
    python -m coupler.scene_doc docs/scenes.md --check   # exit status 1 if it is out of date

The page's text above its ``MARKER`` line is hand-written and kept as it is;
everything below the marker is made here from ``coupler.scene.SCHEMA`` (coupled scenes) and
``peridynamics.scene.SCHEMA`` (standalone solid scenes), so a key's documentation lives in one
place, next to its default and its check.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from peridynamics.scene import SCHEMA as SOLID_SCENE_SCHEMA

from .scene import SCHEMA, schema_markdown

__all__ = ["MARKER", "REGENERATE", "generated_tables", "scene_doc"]

#: the command that rewrites the page, from the repository's root
REGENERATE = "python -m coupler.scene_doc docs/scenes.md"
#: the line between the hand-written introduction and the generated tables
MARKER = f"<!-- Generated below from the scene schemas by `{REGENERATE}`: edit the schemas. -->"


def generated_tables() -> str:
    """The Markdown below the marker: one key table per kind of scene."""
    standalone = {s: keys for s, keys in SOLID_SCENE_SCHEMA.items() if s != "solid"}
    return f"""## Coupled and fluid scenes (`erosim`)

In `workflows/scenes/`; defaults in `coupler/scene.py`.

{schema_markdown(SCHEMA)}

## Standalone solid scenes (`erosim-solid`)

In `peridynamics/scenes/`; defaults in `peridynamics/scene.py`. Their `[solid]` is the `[solid]`
of the table above: the same keys with the same defaults. The other sections:

{schema_markdown(standalone)}
"""


def scene_doc(current: str) -> str:
    """The whole page: ``current``'s text above the marker, then the tables."""
    intro, found, _ = current.partition(MARKER)
    if not found:
        raise ValueError(f"the page has no line '{MARKER}': put it under the introduction")
    return f"{intro}{MARKER}\n\n{generated_tables()}"


def main(argv: list[str] | None = None) -> int:
    """Rewrite (or with ``--check`` compare) the page; returns the exit status."""
    parser = argparse.ArgumentParser(prog="python -m coupler.scene_doc",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("page", type=Path, help="the scenes page (docs/scenes.md)")
    parser.add_argument("--check", action="store_true",
                        help="only check that the file is up to date")
    args = parser.parse_args(argv)
    doc = args.page
    current = doc.read_text()
    wanted = scene_doc(current)
    if args.check:
        if current != wanted:
            print(f"{doc} is out of date with the scene schemas: run {REGENERATE}",
                  file=sys.stderr)
            return 1
        return 0
    if current != wanted:
        doc.write_text(wanted)
        print(f"wrote {doc}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
