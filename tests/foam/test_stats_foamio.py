"""The numpy reader of OpenFOAM ASCII field files (coupler.foam.fields)."""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pytest

from coupler.foam.fields import (
    FoamFileError,
    read_internal_field,
    read_patch_field,
    read_scalar_entry,
)
from coupler.foam.times import time_directories

HEADER = """/*--------------------------------*- C++ -*----------------------------------*\\
  =========                 |
  \\\\      /  F ield         | OpenFOAM: The Open Source CFD Toolbox
\\*---------------------------------------------------------------------------*/
FoamFile
{{
    version     2.0;
    format      {fmt};
    class       {cls};
    location    "1";
    object      {obj};
}}
// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

dimensions      [0 1 -1 0 0 0 0];

"""

BOUNDARY = """
boundaryField
{
    bottom { type noSlip; }
    top { type fixedValue; value uniform (0 0 0); }
    front { type cyclic; }
}
"""


def write_field(path: Path, internal: str, cls: str = "volVectorField", fmt: str = "ascii") -> Path:
    """Write an OpenFOAM-style field file with the given internalField entry text."""
    path.write_text(HEADER.format(fmt=fmt, cls=cls, obj=path.name) + internal + BOUNDARY)
    return path


def vector_list(values: np.ndarray) -> str:
    rows = "\n".join(f"({float(u)!r} {float(v)!r} {float(w)!r})" for u, v, w in values)
    return f"internalField   nonuniform List<vector> \n{len(values)}\n(\n{rows}\n)\n;\n"


def test_reads_nonuniform_vector_field_exactly(tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    values = rng.normal(size=(50, 3))
    field = read_internal_field(write_field(tmp_path / "U", vector_list(values)), n_cells=50)
    # repr() round-trips float64 exactly, so the parse must be exact.
    np.testing.assert_array_equal(field, values)


def test_reads_scalar_list_short_inline_and_gzip(tmp_path: Path) -> None:
    inline = "internalField   nonuniform List<scalar> 3(1 2.5 -3e-2);\n"
    path = write_field(tmp_path / "p", inline, cls="volScalarField")
    np.testing.assert_array_equal(read_internal_field(path), [1.0, 2.5, -0.03])
    compressed = tmp_path / "q.gz"
    compressed.write_bytes(gzip.compress(path.read_bytes()))
    np.testing.assert_array_equal(read_internal_field(tmp_path / "q"), [1.0, 2.5, -0.03])


def test_uniform_values_broadcast(tmp_path: Path) -> None:
    path = write_field(tmp_path / "U", "internalField   uniform (1 0 -2);\n")
    np.testing.assert_array_equal(read_internal_field(path, n_cells=4), [[1, 0, -2]] * 4)
    assert read_internal_field(path).shape == (1, 3)
    scalar = write_field(tmp_path / "p", "internalField uniform 0.5;\n", cls="volScalarField")
    np.testing.assert_array_equal(read_internal_field(scalar, n_cells=3), [0.5, 0.5, 0.5])


@pytest.mark.parametrize(
    ("internal", "message"),
    [
        ("internalField nonuniform List<vector> 3\n(\n(1 2 3)\n(4 5 6)\n)\n;\n", "holds 6"),
        ("internalField nonuniform List<vector> 2\n(\n(1 2 3)\n(4 x 6)\n)\n;\n", "non-numeric"),
        ("internalField nonuniform List<vector> 2\n(\n(1 2 3)\n(4 5 6)\n)\n", "not closed"),
        ("internalField nonuniform 2\n(\n(1 2 3)\n(4 5 6)\n)\n;\n", "List<type>"),
        ("internalField uniform (1 2);\n", "components"),
        ("", "no 'internalField'"),
    ],
)
def test_malformed_file_raises_naming_the_file(tmp_path: Path, internal: str, message: str) -> None:
    path = write_field(tmp_path / "U", internal)
    with pytest.raises(FoamFileError, match=message) as error:
        read_internal_field(path)
    assert str(path) in str(error.value)


def test_refuses_binary_and_wrong_cell_count(tmp_path: Path) -> None:
    values = np.zeros((4, 3))
    binary = write_field(tmp_path / "U", vector_list(values), fmt="binary")
    with pytest.raises(FoamFileError, match="writeFormat ascii"):
        read_internal_field(binary)
    ascii_path = write_field(tmp_path / "V", vector_list(values))
    with pytest.raises(FoamFileError, match="4 values but the mesh has 5 cells"):
        read_internal_field(ascii_path, n_cells=5)
    with pytest.raises(FoamFileError, match="not found"):
        read_internal_field(tmp_path / "missing")


def test_scalar_entry_and_time_directories(tmp_path: Path) -> None:
    props = tmp_path / "momentumSourceProperties"
    props.write_text("FoamFile\n{\n    format ascii;\n}\ngradient        0.00266667;\n")
    assert read_scalar_entry(props, "gradient") == 0.00266667
    with pytest.raises(FoamFileError, match="no scalar entry 'missing'"):
        read_scalar_entry(props, "missing")
    for name in ("0", "0.5", "10", "1e-05", "constant", "system", "processor0"):
        (tmp_path / name).mkdir()
    assert [t for t, _ in time_directories(tmp_path)] == [0.0, 1e-05, 0.5, 10.0]


def test_a_patch_value_is_read_from_the_boundary_field(tmp_path):
    # as the wallShearStress function object writes it: internal field zero, values on walls
    text = HEADER.format(fmt="ascii", cls="volVectorField", obj="wallShearStress") + """
internalField   uniform (0 0 0);

boundaryField
{
    bottomWall
    {
        type            calculated;
        value           nonuniform List<vector>
3
(
(-1e-4 0 0)
(-2e-4 0 0)
(-3e-4 1e-12 0)
)
;
    }
    topWall
    {
        type            calculated;
        value           uniform (-0.29 0 0);
    }
    sides { type cyclic; }
}
"""
    path = tmp_path / "wallShearStress"
    path.write_text(text)
    bottom = read_patch_field(path, "bottomWall", 3)
    np.testing.assert_array_equal(bottom[:, 0], [-1e-4, -2e-4, -3e-4])
    np.testing.assert_array_equal(read_patch_field(path, "topWall", 2), [[-0.29, 0, 0]] * 2)
    with pytest.raises(FoamFileError, match="no patch 'wall'"):
        read_patch_field(path, "wall")
    with pytest.raises(FoamFileError, match="patch 'sides' has no 'value'"):
        read_patch_field(path, "sides")
    with pytest.raises(FoamFileError, match="3 values but the mesh has 4 faces"):
        read_patch_field(path, "bottomWall", 4)
