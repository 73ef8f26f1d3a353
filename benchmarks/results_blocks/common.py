"""What the renderers of docs/results.md's blocks share: a record by name, the closing
line naming the command, a short number."""

from __future__ import annotations


def named(records: list[dict], name: str) -> dict:
    """The record of ``records`` whose ``name`` is ``name``."""
    for record in records:
        if record.get("name") == name:
            return record
    raise KeyError(f"no record named {name!r} (there are {[r.get('name') for r in records]})")


def written_by(command: str) -> str:
    """A block's closing line: the command that wrote its record."""
    return f"Written by `{command}`."


def short(x: float) -> str:
    """Two significant digits, the exponent without its padding: 2.6e-8, 4.3e-2, 0.25, 2.5."""
    if x == 0 or 0.1 <= abs(x) < 1000:
        return f"{x:.2g}"
    mantissa, exponent = f"{x:.1e}".split("e")
    return f"{mantissa}e{int(exponent)}"
