"""Packings: text, LAMMPS and HDF5 round trips (exact), and clear errors for malformed files."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
from granfab_dem.errors import FileFormatError, InputError
from granfab_dem.packings import (
    Packing,
    format_lammps,
    read_lammps,
    read_packing,
    read_packing_h5,
    read_text,
    write_packing,
)
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st


def make_packing(n=5, seed=0, cell=((0.05, 0.0), (0.0, 0.04)), dynamic=True) -> Packing:
    rng = np.random.Generator(np.random.PCG64(seed))
    h = np.array(cell)
    return Packing(
        cell=h,
        positions=(h @ rng.random((2, n))).T,
        radii=rng.uniform(1e-3, 2e-3, n),
        velocities=rng.normal(size=(n, 2)) if dynamic else None,
        spins=rng.normal(size=n) if dynamic else None,
    )


def assert_same(a: Packing, b: Packing, fields=("cell", "positions", "radii")) -> None:
    for name in fields:
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None), name
        if x is not None:
            np.testing.assert_array_equal(x, y, err_msg=name)


@pytest.mark.parametrize("cell", [((0.05, 0.0), (0.0, 0.04)), ((0.05, 0.013), (0.002, 0.04))])
@pytest.mark.parametrize("dynamic", [True, False])
def test_text_round_trip_is_exact(tmp_path, cell, dynamic):
    p = make_packing(cell=cell, dynamic=dynamic)
    path = write_packing(tmp_path / "p.txt", p)
    head = path.read_text().splitlines()[0].split()
    assert len(head) == (2 if cell[0][1] == 0.0 else 4)
    q = read_packing(path)
    assert_same(p, q, ("cell", "positions", "radii", "velocities", "spins"))


def test_text_accepts_comments_blank_lines_and_full_cell(tmp_path):
    path = tmp_path / "p.dat"
    path.write_text("# a packing\n\n1.0 0.25 0 2.0   # sheared cell\n0.5 0.5 0.1\n\n1 1 0.2 # x\n")
    p = read_text(path)
    np.testing.assert_array_equal(p.cell, [[1.0, 0.25], [0.0, 2.0]])
    np.testing.assert_array_equal(p.radii, [0.1, 0.2])
    assert p.velocities is None


@pytest.mark.parametrize("tilt", [0.0, 0.007])
def test_lammps_round_trip_is_exact(tmp_path, tilt):
    p = make_packing(cell=((0.05, tilt), (0.0, 0.04)))._replace(
        density=np.full(5, 2500.0), types=np.array([1, 2, 1, 2, 2])
    )
    path = write_packing(tmp_path / "p.data", p)
    q = read_packing(path)
    assert_same(p, q, ("cell", "positions", "radii", "velocities", "spins", "density", "types"))
    assert ("xy xz yz" in path.read_text()) == (tilt != 0.0)


LAMMPS_SAMPLE = """\
# title line: anything, may start with a hash

3 atoms
2 atom types
0 bonds

-1.0 3.0 xlo xhi
2.0 4.0 ylo yhi
-0.5 0.5 zlo zhi
0.5 0.0 0.0 xy xz yz

Masses

1 1.0
2 2.0

Atoms # sphere

3 2 0.4 1000 1.0 2.5 0.0 0 0 0
1 1 0.2 1000 -0.5 3.0 0.0 1 -1 0   # image flags unwrap
2 1 0.3 1000 2.0 3.5 0.0

Velocities

2 0.1 0.2 0 0 0 5.0
1 -0.1 0.0 0 0 0 -1.0
3 0 0 0 0 0 0
"""


def test_lammps_sample_values(tmp_path):
    path = tmp_path / "data.sample"
    path.write_text(LAMMPS_SAMPLE)
    p = read_packing(path)
    np.testing.assert_array_equal(p.cell, [[4.0, 0.5], [0.0, 2.0]])
    # sorted by id, shifted by (xlo, ylo) = (-1, 2), atom 1 unwrapped by +a - b
    a, b = np.array([4.0, 0.0]), np.array([0.5, 2.0])
    expect = np.array([[0.5, 1.0] + a - b, [3.0, 1.5], [2.0, 0.5]])
    np.testing.assert_allclose(p.positions, expect, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(p.radii, [0.1, 0.15, 0.2])
    np.testing.assert_array_equal(p.types, [1, 1, 2])
    np.testing.assert_array_equal(p.velocities, [[-0.1, 0.0], [0.1, 0.2], [0.0, 0.0]])
    np.testing.assert_array_equal(p.spins, [-1.0, 5.0, 0.0])


def test_lammps_export_refuses_lower_triangular_cell():
    p = make_packing(cell=((0.05, 0.0), (0.01, 0.04)))
    with pytest.raises(InputError, match="h21"):
        format_lammps(p)


def test_h5_round_trip_with_contact_history(tmp_path):
    p = make_packing()._replace(
        contact_keys=np.array([3, 17, 99], dtype=np.int64),
        contact_xi=np.arange(6.0).reshape(3, 2) * 1e-6,
    )
    path = write_packing(tmp_path / "p.h5", p, scene_text="a = 1\n", attrs={"pressure": 1e5})
    q, attrs = read_packing_h5(path)
    assert attrs["schema"] == "granfab.packing/1" and attrs["scene"] == "a = 1\n"
    assert attrs["pressure"] == 1e5
    assert_same(p, q, Packing._fields)
    with h5py.File(tmp_path / "run.h5", "w") as f:
        f.attrs["schema"] = "granfab.run/1"
    with pytest.raises(FileFormatError, match="not a granfab.packing file"):
        read_packing(tmp_path / "run.h5")


TEXT_BAD = [
    ("", None, "empty file"),
    ("1.0\n0 0 0.1\n", 1, "expected 2 or 4 numbers"),
    ("1.0 -1.0\n0 0 0.1\n", 1, "left-handed"),
    ("1.0 1.0\n", None, "no disks"),
    ("1.0 1.0\n0 0 0.1\n0 0 0.1 1 2 3\n", 3, "expected 3 numbers"),
    ("1.0 1.0\n0 0 0.1 1\n", 2, "expected 3 or 6 numbers"),
    ("1.0 1.0\n0 0 -0.1\n", 2, "radius must be > 0"),
    ("1.0 1.0\n0 x 0.1\n", 2, "not a number"),
    ("1.0 1.0\n0 nan 0.1\n", 2, "finite"),
]


@pytest.mark.parametrize(("text", "line", "pattern"), TEXT_BAD)
def test_text_malformed_names_file_and_line(tmp_path, text, line, pattern):
    refused_naming_file_and_line(read_packing, tmp_path / "bad.txt", text, line, pattern)


def refused_naming_file_and_line(reader, path, text, line, pattern) -> None:
    path.write_text(text)
    with pytest.raises(InputError, match=pattern) as info:
        reader(path)
    assert str(path) in str(info.value)
    if line is not None:
        assert f"line {line} " in str(info.value)


def _lammps_variant(old: str, new: str) -> str:
    assert old in LAMMPS_SAMPLE
    return LAMMPS_SAMPLE.replace(old, new)


LAMMPS_BAD = [
    (_lammps_variant("3 atoms", "3 atomz"), 3, "unknown header line"),
    (_lammps_variant("0 bonds", "2 bonds"), 5, "unsupported bonds count"),
    (_lammps_variant("-1.0 3.0 xlo xhi\n", ""), None, "'xlo xhi' missing"),
    (_lammps_variant("0.5 0.0 0.0 xy", "0.5 0.1 0.0 xy"), None, "xz and yz"),
    (_lammps_variant("Atoms # sphere", "Atoms # atomic"), 17, "atom style 'atomic'"),
    (_lammps_variant("-0.5 3.0 0.0 1 -1 0", "-0.5 3.0 0.1"), 20, "z must"),
    (_lammps_variant("2 1 0.3 1000 2.0 3.5 0.0", "2 1 0.3 1000 2.0"), 21, "7 or 10 values"),
    (_lammps_variant("2 1 0.3 1000 2.0 3.5 0.0", "1 1 0.3 1000 2.0 3.5 0.0"), None, "duplicate"),
    (_lammps_variant("2 1 0.3 1000", "2 1 -0.3 1000"), 21, "diameter and density"),
    (_lammps_variant("2 0.1 0.2 0 0 0 5.0", "2 0.1 0.2 0.3 0 0 5.0"), 25, "vz, wx and wy"),
    (_lammps_variant("2 0.1 0.2 0 0 0 5.0", "7 0.1 0.2 0 0 0 5.0"), 25, "unknown atom id"),
    (_lammps_variant("3 0 0 0 0 0 0\n", ""), 23, "expected 3 lines"),
    (_lammps_variant("Velocities", "Bonds"), 23, "unsupported or misplaced section"),
]


@pytest.mark.parametrize(("text", "line", "pattern"), LAMMPS_BAD)
def test_lammps_malformed_names_file_and_line(tmp_path, text, line, pattern):
    refused_naming_file_and_line(read_lammps, tmp_path / "bad.data", text, line, pattern)


def test_missing_and_binary_files(tmp_path):
    with pytest.raises(InputError, match="not found"):
        read_packing(tmp_path / "none.txt")
    path = tmp_path / "bin.txt"
    path.write_bytes(b"\xff\xfe\x00\x81garbage")
    with pytest.raises(InputError, match="not a text file"):
        read_packing(path)


finite = st.floats(-1e3, 1e3, allow_nan=False, allow_subnormal=False)


@st.composite
def packings(draw):
    n = draw(st.integers(1, 6))
    lx, ly = draw(st.floats(1e-3, 1e3)), draw(st.floats(1e-3, 1e3))
    tilt = draw(st.sampled_from([0.0, draw(st.floats(-0.5, 0.5))])) * lx
    pos = np.array(draw(st.lists(st.tuples(finite, finite), min_size=n, max_size=n)))
    radii = np.array(draw(st.lists(st.floats(1e-6, 10.0), min_size=n, max_size=n)))
    dyn = draw(st.booleans())
    vel = np.array(draw(st.lists(st.tuples(finite, finite), min_size=n, max_size=n)))
    spin = np.array(draw(st.lists(finite, min_size=n, max_size=n)))
    return Packing(
        np.array([[lx, tilt], [0.0, ly]]),
        pos,
        radii,
        vel if dyn else None,
        spin if dyn else None,
    )


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(p=packings())
def test_round_trips_exact_for_random_packings(tmp_path, p):
    fields = ("cell", "positions", "radii", "velocities", "spins")
    for name in ("p.txt", "p.data", "p.h5"):
        q = read_packing(write_packing(tmp_path / name, p))
        assert_same(p, q, fields)
