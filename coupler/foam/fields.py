"""Read OpenFOAM ASCII field files and small dictionaries with numpy.

OpenFOAM writes a ``volScalarField`` or ``volVectorField`` as a ``FoamFile`` header
followed by ``internalField`` and ``boundaryField``. Only the internal field is read here:

.. code-block:: none

    internalField   nonuniform List<vector>
    4096
    (
    (0.1 0 0)
    ...
    )
    ;

or, for short lists, on one line (``3(1 2 3);``), or a single value
(``internalField uniform (0 0 0);``). PyFoam's ``ParsedParameterFile`` handles all of
OpenFOAM's syntax but takes minutes on a million cells; this reader cuts out the list and
hands it to numpy's C parser (about 0.3 s per million vectors). It reads ``writeFormat
ascii`` files, optionally gzip-compressed (``U.gz``); binary files are refused with a
message that says so.

Every problem raises :class:`FoamFileError` with the file's path in the message.
"""

from __future__ import annotations

import gzip
import re
import warnings
from pathlib import Path

import numpy as np

__all__ = [
    "FoamFileError",
    "read_internal_field",
    "read_patch_field",
    "read_scalar_entry",
]

#: Components per value for the OpenFOAM list types this reader knows.
_COMPONENTS = {"scalar": 1, "vector": 3, "symmTensor": 6, "tensor": 9}

_INTERNAL_FIELD = re.compile(rb"^\s*internalField\s+(nonuniform|uniform)\b", re.MULTILINE)
_LIST_HEADER = re.compile(rb"\s*List<(\w+)>\s*(\d+)\s*\(")
_FORMAT = re.compile(rb"^\s*format\s+(\w+)\s*;", re.MULTILINE)


class FoamFileError(ValueError):
    """An OpenFOAM file is missing, malformed, or in a format this reader does not handle."""


def _resolve(path: Path) -> Path:
    """Return ``path`` or its gzip-compressed sibling ``path.gz``, whichever exists."""
    if path.is_file():
        return path
    compressed = path.with_name(path.name + ".gz")
    if compressed.is_file():
        return compressed
    raise FoamFileError(f"{path}: file not found (nor {compressed.name})")


def _read_bytes(path: Path) -> bytes:
    """Read a file, decompressing it if its name ends in ``.gz``."""
    if path.suffix == ".gz":
        with gzip.open(path, "rb") as stream:
            return stream.read()
    return path.read_bytes()


def _parse_numbers(text: bytes, path: Path, what: str) -> np.ndarray:
    """Parse whitespace-separated numbers (parentheses ignored) with numpy's C parser."""
    cleaned = text.translate(None, b"()")
    try:
        with warnings.catch_warnings():
            # numpy < 2.3 only warns (DeprecationWarning) on a bad token: make it an error.
            warnings.simplefilter("error", DeprecationWarning)
            values = np.fromstring(cleaned, dtype=np.float64, sep=" ")
    except (ValueError, DeprecationWarning) as error:
        raise FoamFileError(f"{path}: {what} contains a non-numeric token ({error})") from None
    return values


def read_internal_field(path: str | Path, n_cells: int | None = None) -> np.ndarray:
    """Read the ``internalField`` of an OpenFOAM ASCII volume field file.

    Parameters
    ----------
    path : str or Path
        The field file, e.g. ``case/1.5/U``; ``U.gz`` is used when ``U`` is absent.
    n_cells : int, optional
        Expected number of cells. A ``nonuniform`` list of another length raises
        :class:`FoamFileError`; a ``uniform`` value is broadcast to this many cells. Without
        it a ``uniform`` value comes back as a single row.

    Returns
    -------
    numpy.ndarray
        Shape ``(n,)`` for a scalar field, ``(n, k)`` for k-component fields (vector: 3).

    Raises
    ------
    FoamFileError
        If the file is missing, binary, has no ``internalField``, or its list is malformed
        (wrong count, non-numeric content, missing terminator).
    """
    path = _resolve(Path(path))
    data = _read_bytes(path)

    file_format = _FORMAT.search(data, 0, 4096)
    if file_format is not None and file_format.group(1) != b"ascii":
        raise FoamFileError(
            f"{path}: format {file_format.group(1).decode()} is not supported; "
            "write fields with 'writeFormat ascii;' in system/controlDict"
        )

    entry = _INTERNAL_FIELD.search(data)
    if entry is None:
        raise FoamFileError(f"{path}: no 'internalField' entry")
    return _entry_values(data, entry, path, "internalField", n_cells)


def _entry_values(data: bytes, entry: re.Match, path: Path, what: str,
                  n_values: int | None) -> np.ndarray:
    """The values of an entry whose ``uniform``/``nonuniform`` keyword ``entry`` matched."""
    end = data.find(b";", entry.end())
    if end < 0:
        raise FoamFileError(f"{path}: '{what}' is not terminated by ';'")

    if entry.group(1) == b"uniform":
        value = _parse_numbers(data[entry.end() : end], path, f"uniform {what}")
        if value.size not in _COMPONENTS.values():
            raise FoamFileError(
                f"{path}: uniform {what} has {value.size} components, "
                f"expected one of {sorted(_COMPONENTS.values())}"
            )
        row = value if value.size > 1 else value.reshape(())
        count = 1 if n_values is None else n_values
        return np.broadcast_to(row, (count, *row.shape)).copy()

    header = _LIST_HEADER.match(data, entry.end())
    if header is None:
        raise FoamFileError(
            f"{path}: expected 'nonuniform List<type> N (' after {what} "
            f"(got {data[entry.end() : entry.end() + 40]!r})"
        )
    type_name = header.group(1).decode()
    if type_name not in _COMPONENTS:
        raise FoamFileError(f"{path}: unsupported list type List<{type_name}>")
    components = _COMPONENTS[type_name]
    count = int(header.group(2))
    if n_values is not None and count != n_values:
        raise FoamFileError(
            f"{path}: {what} has {count} values but the mesh has {n_values} "
            f"{'cells' if what == 'internalField' else 'faces there'}"
        )

    body = data[header.end() : end]
    if not body.rstrip().endswith(b")"):
        raise FoamFileError(
            f"{path}: {what} list of {count} values is not closed by ')' and ';'"
        )
    values = _parse_numbers(body, path, f"{what} list")
    if values.size != count * components:
        raise FoamFileError(
            f"{path}: {what} declares {count} {type_name} values "
            f"({count * components} numbers) but holds {values.size} numbers"
        )
    if components == 1:
        return values
    return values.reshape(count, components)


def read_patch_field(path: str | Path, patch: str, n_faces: int | None = None) -> np.ndarray:
    """Read the ``value`` of one patch in the ``boundaryField`` of an ASCII field file.

    For fields that live on the walls, such as the ``wallShearStress`` that OpenFOAM's function
    object of that name writes (its internal field is zero). ``n_faces``: the expected number
    of faces (a ``uniform`` value is broadcast to it). Shapes as :func:`read_internal_field`.

    Raises
    ------
    FoamFileError
        If the file is missing or binary, or has no such patch or no ``value`` in it.
    """
    path = _resolve(Path(path))
    data = _read_bytes(path)
    file_format = _FORMAT.search(data, 0, 4096)
    if file_format is not None and file_format.group(1) != b"ascii":
        raise FoamFileError(f"{path}: format {file_format.group(1).decode()} is not supported")
    boundary = re.search(rb"^\s*boundaryField\b", data, re.MULTILINE)
    block = None if boundary is None else re.compile(
        rb"^\s*" + re.escape(patch.encode()) + rb"\s*\{", re.MULTILINE).search(
        data, boundary.end())
    if block is None:
        raise FoamFileError(f"{path}: no patch '{patch}' in boundaryField")
    close = data.find(b"}", block.end())
    entry = re.compile(rb"^\s*value\s+(nonuniform|uniform)\b", re.MULTILINE).search(
        data, block.end(), close if close > 0 else len(data))
    if entry is None:
        raise FoamFileError(f"{path}: patch '{patch}' has no 'value' entry")
    return _entry_values(data, entry, path, f"value of patch {patch}", n_faces)


def read_scalar_entry(path: str | Path, key: str) -> float:
    """Read one scalar entry ``key value;`` from an OpenFOAM dictionary file.

    Used for ``<time>/uniform/<option>Properties`` written by the ``meanVelocityForce``
    fvOption (entry ``gradient``).

    Parameters
    ----------
    path : str or Path
        The dictionary file.
    key : str
        The entry name.

    Returns
    -------
    float
        The entry's value.

    Raises
    ------
    FoamFileError
        If the file is missing or has no scalar entry ``key``.
    """
    path = _resolve(Path(path))
    text = _read_bytes(path)
    match = re.search(rb"^\s*" + re.escape(key.encode()) + rb"\s+([^;\s]+)\s*;", text, re.MULTILINE)
    if match is None:
        raise FoamFileError(f"{path}: no scalar entry '{key}'")
    try:
        return float(match.group(1))
    except ValueError:
        raise FoamFileError(
            f"{path}: entry '{key}' is {match.group(1).decode()!r}, expected a number"
        ) from None

