"""The scene files' machinery: typed keys with their defaults, checks and documentation, a
scene's sections validated in one pass, and the scenes a file's ``base`` names merged under it.

A scene is a TOML file of sections of keys. Every key has a type, a default, a check and a line
of documentation (:class:`Key`); a scene states only what differs from the defaults. Loading
checks everything in one pass before anything runs, and every error names the file, the
section and key, the value found and what was expected.

Scene inheritance: a top-level ``base = "other.toml"`` (relative to the scene's folder) loads
that scene first, then the keys given here replace its keys one by one (sections are merged,
not replaced). A base may have a base; a cycle or a missing file is an error naming the file.
A relative path that a key holds (``Key.path``) is relative to the file that states it. A key
may rename its values (``Key.renamed``, old -> new): a scene with an old value loads with the
new one and one notice line on stderr.

The solid's scenes (:mod:`peridynamics.scene`) and the coupled scenes (``coupler.scene``) are
both written in it; this package imports nothing from the coupler.
"""

from __future__ import annotations

import difflib
import math
import os
import sys
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "ALTERNATIVE_KEYS",
    "NUMBER",
    "Key",
    "Origins",
    "SceneError",
    "check_value",
    "expected_text",
    "file_prefix",
    "merge_base",
    "non_negative",
    "notice",
    "positive",
    "read_scene_file",
    "type_name",
    "unknown_name",
    "validate_sections",
]

#: the TOML types a number key takes (a bool is refused although Python counts it as an int)
NUMBER = (int, float)

#: which file set each (section, key) of a merged scene
Origins = dict[tuple[str, str], Path]


class SceneError(ValueError):
    """A scene that cannot be used; the message names the file, the key, the value found and
    what was expected."""


@dataclass(frozen=True)
class Key:
    """One scene key.

    Parameters
    ----------
    kind : type or tuple of types
        The TOML type: ``NUMBER``, ``int``, ``str``, ``bool`` or ``list``.
    default : Any
        The value when the scene does not state the key (``None``: not set).
    doc : str
        What the key is, in one sentence or a few.
    check : callable or None
        Extra condition on the value (after the type check).
    expected : str
        What ``check`` asks for, as the error message says it.
    choices : tuple of str
        The allowed values of a string key.
    renamed : mapping
        Old values that still load, each to its new value (with a notice).
    items : type or tuple of types or None
        Type of a list's entries.
    length : tuple of int
        Allowed lengths of a list.
    path : bool
        The value is a path, relative to the scene file that states it.
    """

    kind: type | tuple[type, ...]
    default: Any
    doc: str
    check: Callable[[Any], bool] | None = None
    expected: str = ""
    choices: tuple[str, ...] = ()
    renamed: Mapping[str, str] = field(default_factory=dict)
    items: type | tuple[type, ...] | None = None
    length: tuple[int, ...] = ()
    path: bool = False


def positive(v: float) -> bool:
    return v > 0


def non_negative(v: float) -> bool:
    return v >= 0


def type_name(spec: Key) -> str:
    """The key's type in words ('a number', 'a list of 3 numbers', ...)."""

    def one(kind: Any) -> str:
        if kind == NUMBER:
            return "a number"
        return {int: "an integer", str: "a string", bool: "true or false", list: "a list"}.get(
            kind, str(kind)
        )

    if spec.kind is list and spec.items is not None:
        plural = {"a number": "numbers", "an integer": "integers", "true or false": "booleans"}
        count = " or ".join(str(n) for n in spec.length)
        return f"a list of {count + ' ' if count else ''}{plural.get(one(spec.items), 'values')}"
    return one(spec.kind)


def expected_text(spec: Key) -> str:
    """What the key takes beyond its type ('> 0', "'verlet' or 'rk3'", ...), or ''."""
    if spec.choices:
        quoted = [repr(c) for c in spec.choices]
        if len(quoted) == 2:
            return " or ".join(quoted)
        return "one of " + ", ".join(quoted)
    return spec.expected


def file_prefix(file: Path | str | None) -> str:
    return f"{file}: " if file else ""


def unknown_name(name: str, known: list[str], what: str, file: Path | str | None,
             value: Any = None) -> SceneError:
    close = difflib.get_close_matches(name, known, n=1)
    given = f" = {value!r}" if value is not None else ""
    hint = f" (did you mean '{close[0]}'?)" if close else ""
    return SceneError(f"{file_prefix(file)}unknown {what} '{name}'{given}{hint}; expected one of: "
                      f"{', '.join(known)}")


def notice(text: str) -> None:
    """One notice line on stderr (an old name that still loads)."""
    print(f"notice: {text}", file=sys.stderr)


# -- one value -----------------------------------------------------------------------------------
def check_value(section: str, key: str, spec: Key, value: Any, file: Path | str | None) -> Any:
    """``value`` checked against ``spec``; numbers as floats, old names as the new ones."""
    where = f"{file_prefix(file)}[{section}] {key} = {value!r}: expected"
    if isinstance(value, str) and value in spec.renamed:
        new = spec.renamed[value]
        notice(f"{file_prefix(file)}[{section}] {key} = {value!r} is now called {new!r} "
               f"(loaded as {key} = {new!r})")
        value = new
    if isinstance(value, bool) and spec.kind is not bool:
        raise SceneError(f"{where} {type_name(spec)}")
    if not isinstance(value, spec.kind):
        raise SceneError(f"{where} {type_name(spec)}")
    if isinstance(value, float) and not math.isfinite(value):
        raise SceneError(f"{where} a finite number")
    if spec.kind is list and spec.items is not None and (
        (spec.length and len(value) not in spec.length)
        or not all(
            isinstance(v, spec.items)
            and (spec.items is bool or not isinstance(v, bool))
            and (not isinstance(v, float) or math.isfinite(v))
            for v in value
        )
    ):
        raise SceneError(f"{where} {type_name(spec)}")
    if spec.choices and value not in spec.choices:
        old = f" (old names: {', '.join(map(repr, spec.renamed))})" if spec.renamed else ""
        raise SceneError(f"{where} {expected_text(spec)}{old}")
    if spec.check is not None and not spec.check(value):
        raise SceneError(f"{where} {expected_text(spec)}")
    if spec.kind is list and spec.items == NUMBER:
        return [float(v) for v in value]
    return float(value) if spec.kind == NUMBER else value


def validate_sections(
    raw: Mapping[str, Any],
    schema: Mapping[str, Mapping[str, Key]],
    origins: Origins | None = None,
    file: Path | str | None = None,
) -> dict[str, dict[str, Any]]:
    """Every section and key of ``raw`` checked against ``schema``, the defaults filled in.

    ``origins`` names the file that set each key (errors name it); ``file`` is the scene file
    otherwise (``None``: a scene given as a dict).
    """
    origins = origins or {}

    def origin(section: str, key: str | None = None) -> Path | str | None:
        if key is not None:
            return origins.get((section, key), file)
        return next((f for (s, _), f in origins.items() if s == section), file)

    for section, table in raw.items():
        if section not in schema:
            raise unknown_name(section, list(schema), "section", origin(section))
        if not isinstance(table, dict):
            raise SceneError(f"{file_prefix(origin(section))}[{section}] = {table!r}: expected a "
                             "table of keys")
        for key in table:
            if key not in schema[section]:
                raise unknown_name(key, list(schema[section]), f"key in [{section}]",
                               origin(section, key), table[key])
    values: dict[str, dict[str, Any]] = {}
    for section, keys in schema.items():
        given = raw.get(section, {})
        values[section] = {  # None for a key that may be unset (a case's JSON of a scene) is unset
            key: check_value(section, key, spec, given[key], origin(section, key))
            if key in given and not (given[key] is None and spec.default is None)
            else spec.default
            for key, spec in keys.items()
        }
    return values


# -- files and their bases -----------------------------------------------------------------------
def _parse(path: Path) -> dict[str, Any]:
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{path}: not valid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"{path}: cannot be read: {exc}") from None


Upgrade = Callable[[dict[str, Any], Path], dict[str, Any]]


#: keys that state one thing in two ways: a file that gives one of a group replaces what its
#: bases give of the group (both in one file is the loader's to refuse)
ALTERNATIVE_KEYS: dict[str, tuple[frozenset[str], ...]] = {
    "solid": (frozenset({"damping", "damping_number"}),),
}


def _merged(
    raw: dict[str, Any],
    file: Path,
    chain: list[Path],
    path_keys: frozenset[tuple[str, str]],
    upgrade: Upgrade | None,
) -> tuple[dict[str, Any], Origins]:
    """``raw`` (read from ``file``) over the merged chain of its bases."""
    raw = upgrade(dict(raw), file) if upgrade else dict(raw)
    base = raw.pop("base", None)
    own: Origins = {(s, k): file for s, t in raw.items() if isinstance(t, dict) for k in t}
    if base is None:
        return raw, own
    if not isinstance(base, str) or not base:
        raise SceneError(f"{file}: base = {base!r}: expected the path of a scene file, "
                         "relative to this file's folder")
    base_path = Path(base) if Path(base).is_absolute() else file.parent / base
    chain = [*chain, file.resolve()]
    if base_path.resolve() in chain:
        names = [p.name for p in chain[chain.index(base_path.resolve()):]] + [base_path.name]
        raise SceneError(f"{file}: base = {base!r}: a cycle of bases: {' -> '.join(names)}")
    if not base_path.is_file():
        raise SceneError(f"{file}: base = {base!r}: expected an existing scene file; there is "
                         f"no file {base_path}")
    under, origins = _merged(_parse(base_path), base_path, chain, path_keys, upgrade)
    if base_path.parent.resolve() != file.parent.resolve():
        for section, key in path_keys:  # the base's paths: relative to the base's folder
            value = under.get(section, {}).get(key) if isinstance(under.get(section), dict) \
                else None
            if isinstance(value, str) and value and not Path(value).is_absolute():
                under[section][key] = os.path.relpath(base_path.parent / value, file.parent)
    merged = {s: dict(t) if isinstance(t, dict) else t for s, t in under.items()}
    for section, table in raw.items():
        if isinstance(table, dict) and isinstance(merged.get(section), dict):
            for group in ALTERNATIVE_KEYS.get(section, ()):
                if group & table.keys():  # this file's statement replaces its bases' one
                    for key in group - table.keys():
                        merged[section].pop(key, None)
                        origins.pop((section, key), None)
            merged[section].update(table)
        else:
            merged[section] = table
    origins.update(own)
    return merged, origins


def _path_keys(schema: Mapping[str, Mapping[str, Key]]) -> frozenset[tuple[str, str]]:
    return frozenset((s, k) for s, keys in schema.items() for k, spec in keys.items() if spec.path)


def read_scene_file(
    path: str | Path,
    schema: Mapping[str, Mapping[str, Key]],
    upgrade: Upgrade | None = None,
) -> tuple[dict[str, Any], Origins]:
    """A scene file's keys merged over the chain of its bases, and the file of each key.

    Raises
    ------
    SceneError
        A missing or unreadable file, bad TOML, a bad or missing base, a cycle of bases.
    """
    path = Path(path)
    if not path.is_file():
        raise SceneError(f"scene file {path} does not exist")
    return _merged(_parse(path), path, [], _path_keys(schema), upgrade)


def merge_base(
    raw: Mapping[str, Any],
    source: Path | None,
    schema: Mapping[str, Mapping[str, Key]],
    upgrade: Upgrade | None = None,
) -> tuple[dict[str, Any], Origins]:
    """A scene given as a dict (as read from ``source``, if known) merged over its bases."""
    file = Path(source) if source is not None else Path("scene")
    merged, origins = _merged(dict(raw), file, [], _path_keys(schema), upgrade)
    if source is None:
        origins = {k: f for k, f in origins.items() if f != file}
    return merged, origins
