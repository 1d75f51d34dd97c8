"""Import the LAMMPS biaxial case into the engine's conventions (README.md beside this file).

Usage (from the repository root)::

    python dem/validation/lammps_biaxial_n4000/convert.py SOURCE_DIR

``SOURCE_DIR`` holds LAMMPS's ``packed.txt`` (line 1: the side L of the square periodic box
with its corner at the origin; then ``x y r vx vy omega`` a disk) and ``biax_lammps.csv`` (the
rows LAMMPS printed). Writes, beside this script:

* ``packing.txt`` -- the packing in the engine's text format with x and y swapped (LAMMPS loads
  along y, the engine along x), so that ``vx <-> vy`` and the spin changes sign (a swap of axes
  is a reflection);
* ``lammps_biaxial.csv`` -- LAMMPS's rows unchanged (LAMMPS axes: axial = y; its q/p is axial
  minus lateral already, and ``granfab dem compare-peer --swap-axes`` maps its stresses onto the
  engine's axes).

Both files are replaced atomically; running the script twice gives the same bytes.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from granfab_dem.atomic import atomic_write_text
from granfab_dem.packings import Packing, read_text, validate_packing

HERE = Path(__file__).resolve().parent
PACKING = HERE / "packing.txt"
CURVE = HERE / "lammps_biaxial.csv"
CURVE_COLUMNS = ("step", "eps_axial", "eps_lateral", "eps_vol", "sigma_xx", "sigma_yy",
                 "sigma_xy", "q_over_p", "Z", "Z_nonrattler", "rattler_frac", "phi")


def swapped_packing(source: Path) -> Packing:
    """LAMMPS's ``packed.txt`` as a :class:`Packing` with x and y swapped (spins negated)."""
    lines = source.read_text(encoding="utf-8").split("\n")
    side = float(lines[0].split()[0])
    data = np.loadtxt(lines[1:], ndmin=2)
    if data.shape[1] != 6:
        raise ValueError(f"{source}: expected 'x y r vx vy omega' rows, got {data.shape[1]} "
                         "columns")
    return Packing(cell=np.eye(2) * side, positions=data[:, [1, 0]].copy(),
                   radii=data[:, 2].copy(), velocities=data[:, [4, 3]].copy(),
                   spins=-data[:, 5])


def packing_text(pk: Packing) -> str:
    """The engine's text format with the shortest exact decimal of each number (Python's
    ``repr``), so the file keeps the digits LAMMPS wrote and reads back bitwise."""
    pk = validate_packing(pk)
    rows = np.column_stack([pk.positions, pk.radii, pk.velocities, pk.spins])
    head = f"# {pk.n} disks from LAMMPS, x and y swapped (README.md)\n"
    head += f"{float(pk.cell[0, 0])!r} {float(pk.cell[1, 1])!r}\n"
    return head + "".join(" ".join(repr(float(v)) for v in row) + "\n" for row in rows)


def check_curve_header(text: str, source: Path) -> None:
    """LAMMPS's rows must have the columns the comparisons expect (README.md)."""
    head = tuple(text.split("\n", 1)[0].strip().split(","))
    if head != CURVE_COLUMNS:
        raise ValueError(f"{source}: columns {list(head)}, expected {list(CURVE_COLUMNS)}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("source", type=Path, help="folder with packed.txt and biax_lammps.csv")
    args = ap.parse_args(argv)
    pk = swapped_packing(args.source / "packed.txt")
    atomic_write_text(PACKING, packing_text(pk))
    back = read_text(PACKING)  # the engine reads back exactly what LAMMPS wrote, swapped
    if not (np.array_equal(back.positions, pk.positions) and np.array_equal(back.spins, pk.spins)
            and np.array_equal(back.velocities, pk.velocities)):
        raise RuntimeError(f"{PACKING}: read-back differs")
    source = args.source / "biax_lammps.csv"
    text = source.read_text(encoding="utf-8")
    check_curve_header(text, source)
    atomic_write_text(CURVE, text)
    print(f"wrote {PACKING.name} ({pk.n} disks, cell {pk.cell[0, 0]:.10g}) and {CURVE.name} "
          f"({len(text.splitlines()) - 1} rows)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
