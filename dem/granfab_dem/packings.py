"""Packings in and out: a plain text format, LAMMPS data files and HDF5 (``granfab.packing/1``).

A :class:`Packing` is a periodic cell ``h`` (2, 2) and N disks. The cell's *columns* are the two
cell vectors, ``a = (h11, h21)`` and ``b = (h12, h22)``; a point with fractional coordinates
``s`` is at ``x = h s``. ``det h > 0`` (right-handed, non-degenerate). Positions are taken as
given (they may lie outside the cell; the engine wraps them); an imported LAMMPS box is shifted so
that its corner ``(xlo, ylo)`` is the origin.

Text format (``.txt``, ``.dat``, ``.xy`` or anything not recognised as LAMMPS or HDF5)::

    # comments (from '#' to the end of a line) and blank lines are ignored anywhere
    0.05 0.05                 <- the cell: "Lx Ly" (rectangular) or "h11 h12 h21 h22" (general)
    0.0125 0.0100 0.0011      <- one disk per line: x y r                       [m m m]
    0.0310 0.0207 0.0009 ...  <- or x y r vx vy omega (all lines alike)   [m m m m/s m/s rad/s]

Both cell forms are accepted because a sheared periodic cell is not rectangular; the writer uses
"Lx Ly" when ``h`` is diagonal and the four numbers otherwise, with 17 significant digits, so a
text round trip is exact.

LAMMPS data files (``.data``, ``.lmp``, ``.lammps``, or a name starting ``data.``), atom style
sphere, 2D: header counts (``N atoms``, ``T atom types``; topology counts must be 0), box
``xlo xhi``, ``ylo yhi``, ``zlo zhi`` and optional tilt ``xy xz yz`` (``xz = yz = 0``), a cell
``h = [[xhi - xlo, xy], [0, yhi - ylo]]`` (LAMMPS boxes are upper triangular, so a cell with
``h21 != 0`` cannot be exported), sections ``Atoms # sphere`` with lines
``id type diameter density x y z [ix iy iz]`` (image flags unwrap the position), optional
``Velocities`` (``id vx vy vz wx wy wz``; spin = wz) and ``Masses`` (skipped). ``z``, ``vz``,
``wx``, ``wy`` must be 0. Atoms are sorted by id. Note: LAMMPS gives a sphere the mass
``4/3 pi r^3 density`` even in 2D, whereas a granfab disk per unit thickness has ``pi r^2
density``; ``Packing.density`` keeps the file's number.

HDF5 (``.h5``, ``.hdf5``): root attrs ``schema = "granfab.packing/1"``, ``granfab_version``,
``created``, ``scene`` (TOML text, may be empty) and any extra attrs; datasets ``cell``,
``positions``, ``radii`` and the optional ``velocities``, ``spins``, ``density``, ``types``,
``contact_keys`` (M,) int64, ``contact_xi`` (M, k) float64 (tangential history of a prepared
frictional packing).

Every malformed file gives an :class:`InputError` naming the file and the line.
"""

from __future__ import annotations

import datetime as _dt
import math
import os
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from granfab_dem.atomic import atomic_h5, atomic_write_text
from granfab_dem.errors import InputError
from granfab_dem.h5files import create_dataset, open_h5_checked, plain

PACKING_SCHEMA_FAMILY = "granfab.packing"
PACKING_SCHEMA_VERSION = 1
LAMMPS_SUFFIXES = (".data", ".lmp", ".lammps")
H5_SUFFIXES = (".h5", ".hdf5")


class Packing(NamedTuple):
    """N disks in a periodic cell (struct of arrays, float64 unless noted).

    Attributes:
        cell: (2, 2) cell matrix h, columns = cell vectors [m].
        positions: (N, 2) disk centres [m].
        radii: (N,) radii > 0 [m].
        velocities: (N, 2) [m/s] or None.
        spins: (N,) angular velocities, counter-clockwise positive [rad/s] or None.
        density: (N,) material density [kg/m^3] or None.
        types: (N,) int64 type ids or None.
        contact_keys: (M,) int64 stable contact keys (:func:`granfab_dem.contactset.contact_key`)
            or None.
        contact_xi: (M, k) tangential history rows of those contacts [m] or None.
    """

    cell: np.ndarray
    positions: np.ndarray
    radii: np.ndarray
    velocities: np.ndarray | None = None
    spins: np.ndarray | None = None
    density: np.ndarray | None = None
    types: np.ndarray | None = None
    contact_keys: np.ndarray | None = None
    contact_xi: np.ndarray | None = None

    @property
    def n(self) -> int:
        return int(self.radii.shape[0])


def _bad(source: str, message: str, line: int | None = None, text: str | None = None,
         allowed: str | None = None) -> InputError:  # fmt: skip
    key = f"line {line}" if line is not None else None
    return InputError(message, key=key, value=text, allowed=allowed, source=source)


def validate_packing(p: Packing, source: str = "<packing>") -> Packing:
    """Check shapes, dtypes and values; return a copy with contiguous float64/int64 arrays.

    Raises:
        InputError: wrong shapes, non-finite values, radii <= 0, ``det(cell) <= 0``.
    """
    cell = np.array(p.cell, dtype=np.float64)
    if cell.shape != (2, 2) or not np.all(np.isfinite(cell)):
        raise _bad(source, f"cell must be a finite 2x2 matrix, got shape {cell.shape}")
    if not np.linalg.det(cell) > 0.0:
        raise _bad(
            source,
            f"cell {cell.tolist()} is degenerate or left-handed",
            allowed="det(h) > 0, e.g. positive Lx and Ly",
        )
    x = np.array(p.positions, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 2:
        raise _bad(source, f"positions must have shape (N, 2), got {x.shape}")
    n = x.shape[0]
    if n == 0:
        raise _bad(source, "a packing needs at least one disk")
    r = np.array(p.radii, dtype=np.float64)
    if r.shape != (n,):
        raise _bad(source, f"radii must have shape ({n},), got {r.shape}")
    if not np.all(np.isfinite(x)):
        raise _bad(source, "positions must be finite")
    if not np.all(np.isfinite(r) & (r > 0.0)):
        raise _bad(source, "radii must be finite and > 0", allowed="r > 0")

    def opt(value: Any, shape: tuple[int, ...], dtype: type, name: str) -> np.ndarray | None:
        if value is None:
            return None
        arr = np.array(value, dtype=dtype)
        if arr.shape != shape:
            raise _bad(source, f"{name} must have shape {shape}, got {arr.shape}")
        if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
            raise _bad(source, f"{name} must be finite")
        return arr

    keys = None
    if p.contact_keys is not None:
        keys = np.array(p.contact_keys, dtype=np.int64)
        if keys.ndim != 1:
            raise _bad(source, f"contact_keys must have shape (M,), got {keys.shape}")
    xi = None
    if p.contact_xi is not None:
        xi = np.array(p.contact_xi, dtype=np.float64)
        m = 0 if keys is None else keys.shape[0]
        if xi.ndim != 2 or xi.shape[0] != m or not np.all(np.isfinite(xi)):
            raise _bad(source, f"contact_xi must be finite with shape ({m}, k), got {xi.shape}")
    dens = opt(p.density, (n,), np.float64, "density")
    if dens is not None and not np.all(dens > 0.0):
        raise _bad(source, "density must be > 0")
    return Packing(
        cell=cell,
        positions=x,
        radii=r,
        velocities=opt(p.velocities, (n, 2), np.float64, "velocities"),
        spins=opt(p.spins, (n,), np.float64, "spins"),
        density=dens,
        types=opt(p.types, (n,), np.int64, "types"),
        contact_keys=keys,
        contact_xi=xi,
    )


def _fmt(x: float) -> str:
    return f"{float(x):.17g}"


def _lines(path: Path) -> list[tuple[int, str]]:
    """(line number, text without comment and surrounding blanks) of the non-empty lines."""
    try:
        raw = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise _bad(str(path), f"not a text file ({exc.reason})") from exc
    out = []
    for no, line in enumerate(raw.splitlines(), start=1):
        text = line.split("#", 1)[0].strip()
        if text:
            out.append((no, text))
    return out


def _floats(source: str, no: int, text: str, count: int | tuple[int, ...]) -> list[float]:
    counts = (count,) if isinstance(count, int) else count
    parts = text.split()
    allowed = " or ".join(str(c) for c in counts) + " numbers"
    if len(parts) not in counts:
        raise _bad(source, f"expected {allowed}, found {len(parts)}", no, text, allowed)
    try:
        values = [float(v) for v in parts]
    except ValueError as exc:
        raise _bad(source, "not a number", no, text, allowed) from exc
    if not all(math.isfinite(v) for v in values):
        raise _bad(source, "values must be finite", no, text, allowed)
    return values


# -- text format -------------------------------------------------------------------------------


def read_text(path: str | os.PathLike[str]) -> Packing:
    """Read the plain text format (module docstring)."""
    path = Path(path)
    source = str(path)
    lines = _lines(path)
    if not lines:
        raise _bad(source, "empty file: expected the cell line 'Lx Ly' or 'h11 h12 h21 h22'")
    no, text = lines[0]
    c = _floats(source, no, text, (2, 4))
    cell = np.array([[c[0], 0.0], [0.0, c[1]]]) if len(c) == 2 else np.array(c).reshape(2, 2)
    if not np.linalg.det(cell) > 0.0:
        raise _bad(source, "degenerate or left-handed cell", no, text, "det(h) > 0")
    if len(lines) < 2:
        raise _bad(source, "no disks after the cell line", allowed="lines 'x y r [vx vy omega]'")
    width = len(lines[1][1].split())
    rows = []
    for no, text in lines[1:]:
        row = _floats(source, no, text, width if width in (3, 6) else (3, 6))
        if row[2] <= 0.0:
            raise _bad(source, "radius must be > 0", no, text, "r > 0")
        rows.append(row)
    data = np.array(rows, dtype=np.float64)
    packing = Packing(
        cell=cell,
        positions=data[:, 0:2],
        radii=data[:, 2],
        velocities=data[:, 3:5] if width == 6 else None,
        spins=data[:, 5] if width == 6 else None,
    )
    return validate_packing(packing, source)


def format_text(packing: Packing) -> str:
    """The text format of ``packing`` (exact: 17 significant digits)."""
    p = validate_packing(packing)
    h = p.cell
    if h[0, 1] == 0.0 and h[1, 0] == 0.0:
        head = f"{_fmt(h[0, 0])} {_fmt(h[1, 1])}"
    else:
        head = " ".join(_fmt(v) for v in h.ravel())
    cols = [p.positions[:, 0], p.positions[:, 1], p.radii]
    if p.velocities is not None or p.spins is not None:
        v = p.velocities if p.velocities is not None else np.zeros((p.n, 2))
        w = p.spins if p.spins is not None else np.zeros(p.n)
        cols += [v[:, 0], v[:, 1], w]
    body = "\n".join(" ".join(_fmt(c[i]) for c in cols) for i in range(p.n))
    return f"{head}\n{body}\n"


def write_text(path: str | os.PathLike[str], packing: Packing) -> Path:
    """Write the text format atomically."""
    atomic_write_text(path, format_text(packing))
    return Path(path)


# -- LAMMPS data -------------------------------------------------------------------------------

_HEADER_COUNTS = {
    "atoms", "atom types", "bonds", "angles", "dihedrals", "impropers", "bond types",
    "angle types", "dihedral types", "improper types", "ellipsoids", "lines", "triangles",
    "bodies", "extra bond per atom", "extra angle per atom", "extra dihedral per atom",
    "extra improper per atom", "extra special per atom",
}  # fmt: skip
_MUST_BE_ZERO = {"bonds", "angles", "dihedrals", "impropers", "ellipsoids", "lines", "triangles",
                 "bodies"}  # fmt: skip
_SECTIONS = {"Atoms", "Velocities", "Masses"}


def _lammps_header(source: str, lines: list[tuple[int, str]]) -> tuple[dict, int]:
    header: dict[str, Any] = {}
    k = 1  # lines[0] is the title line (always skipped, LAMMPS convention)
    while k < len(lines):
        no, text = lines[k]
        if text.split()[0] in _SECTIONS or text[0].isalpha():
            break
        parts = text.split()
        for keyword, n_num in (("xlo xhi", 2), ("ylo yhi", 2), ("zlo zhi", 2), ("xy xz yz", 3)):
            if text.endswith(keyword):
                header[keyword] = _floats(source, no, " ".join(parts[:n_num]), n_num)
                if len(parts) != n_num + len(keyword.split()):
                    raise _bad(source, f"malformed '{keyword}' line", no, text)
                break
        else:
            keyword = " ".join(parts[1:])
            if keyword not in _HEADER_COUNTS:
                raise _bad(
                    source, "unknown header line", no, text,
                    "'N atoms', 'T atom types', 'xlo xhi', 'ylo yhi', 'zlo zhi', 'xy xz yz'",
                )  # fmt: skip
            try:
                count = int(parts[0])
            except ValueError as exc:
                raise _bad(source, "count is not an integer", no, text) from exc
            if count < 0 or (keyword in _MUST_BE_ZERO and count != 0):
                raise _bad(source, f"unsupported {keyword} count", no, text,
                           "0 (atom style sphere has no topology)")  # fmt: skip
            header[keyword] = count
        k += 1
    for need in ("atoms", "xlo xhi", "ylo yhi"):
        if need not in header:
            raise _bad(source, f"header line '{need}' missing", allowed="a LAMMPS data file")
    if header["atoms"] < 1:
        raise _bad(source, "no atoms", allowed="N >= 1 atoms")
    return header, k


def _lammps_sections(source: str, lines: list[tuple[int, str]], start: int, header: dict):
    raw_lines = {}
    sections: dict[str, list[tuple[int, str]]] = {}
    k = start
    while k < len(lines):
        no, text = lines[k]
        name = text.split()[0]
        if name not in _SECTIONS:
            raise _bad(source, "unsupported or misplaced section", no, text,
                       "sections Atoms, Velocities, Masses")  # fmt: skip
        if name in sections:
            raise _bad(source, f"section {name} given twice", no, text)
        count = header.get("atom types", 1) if name == "Masses" else header["atoms"]
        raw_lines[name] = no
        body = lines[k + 1 : k + 1 + count]
        if len(body) < count:
            raise _bad(source, f"section {name}: expected {count} lines, found {len(body)}", no)
        sections[name] = body
        k += 1 + count
    if "Atoms" not in sections:
        raise _bad(source, "section 'Atoms # sphere' missing")
    return sections, raw_lines


def _atom_style_hint(path: Path, line_no: int) -> str | None:
    line = path.read_text(encoding="utf-8").splitlines()[line_no - 1]
    return line.split("#", 1)[1].strip() if "#" in line else None


def read_lammps(path: str | os.PathLike[str]) -> Packing:
    """Read a LAMMPS data file, atom style sphere, 2D (module docstring)."""
    path = Path(path)
    source = str(path)
    lines = _lines(path)
    # the title line is the first raw line even when it is empty or starts with '#'
    title_text = path.read_text(encoding="utf-8").splitlines()[:1]
    if not lines or not title_text:
        raise _bad(source, "empty LAMMPS data file")
    if lines[0][0] != 1:
        lines.insert(0, (1, "(title)"))
    header, start = _lammps_header(source, lines)
    sections, sec_line = _lammps_sections(source, lines, start, header)
    hint = _atom_style_hint(path, sec_line["Atoms"])
    if hint is not None and hint != "sphere":
        raise _bad(source, f"atom style '{hint}'", sec_line["Atoms"], "Atoms # " + hint,
                   "atom style sphere")  # fmt: skip
    xlo, xhi = header["xlo xhi"]
    ylo, yhi = header["ylo yhi"]
    xy, xz, yz = header.get("xy xz yz", (0.0, 0.0, 0.0))
    if xz != 0.0 or yz != 0.0:
        raise _bad(source, "xz and yz tilts must be 0 in 2D", allowed="xy xz yz = t 0 0")
    if not (xhi > xlo and yhi > ylo):
        raise _bad(source, "box bounds must satisfy xhi > xlo and yhi > ylo")
    cell = np.array([[xhi - xlo, xy], [0.0, yhi - ylo]])
    n = header["atoms"]
    ids = np.empty(n, dtype=np.int64)
    types = np.empty(n, dtype=np.int64)
    data = np.empty((n, 5))  # diameter density x y z
    images = np.zeros((n, 2))
    for a, (no, text) in enumerate(sections["Atoms"]):
        parts = text.split()
        if len(parts) not in (7, 10):
            raise _bad(source, f"Atoms line needs 7 or 10 values, found {len(parts)}", no, text,
                       "id type diameter density x y z [ix iy iz]")  # fmt: skip
        try:
            ids[a], types[a] = int(parts[0]), int(parts[1])
            img = [int(v) for v in parts[7:10]]
        except ValueError as exc:
            raise _bad(source, "id, type and image flags must be integers", no, text) from exc
        data[a] = _floats(source, no, " ".join(parts[2:7]), 5)
        if img:
            if img[2] != 0:
                raise _bad(source, "image flag iz must be 0 in 2D", no, text)
            images[a] = img[:2]
        if data[a, 0] <= 0.0 or data[a, 1] <= 0.0:
            raise _bad(source, "diameter and density must be > 0", no, text)
        if data[a, 4] != 0.0:
            raise _bad(source, "z must be 0 in a 2D packing", no, text, "z = 0")
    order = np.argsort(ids, kind="stable")
    sorted_ids = ids[order]
    duplicate = sorted_ids[1:][np.diff(sorted_ids) == 0]
    if duplicate.size:
        raise _bad(source, f"duplicate atom id {duplicate[0]}", allowed="unique atom ids")
    velocities = spins = None
    if "Velocities" in sections:
        row_of = {int(i): a for a, i in enumerate(ids)}
        vel = np.zeros((n, 6))
        seen = np.zeros(n, dtype=bool)
        for no, text in sections["Velocities"]:
            parts = text.split()
            if len(parts) != 7:
                raise _bad(source, f"Velocities line needs 7 values, found {len(parts)}", no,
                           text, "id vx vy vz wx wy wz")  # fmt: skip
            try:
                a = row_of[int(parts[0])]
            except (ValueError, KeyError) as exc:
                raise _bad(source, "unknown atom id", no, text) from exc
            if seen[a]:
                raise _bad(source, "atom id listed twice", no, text)
            seen[a] = True
            vel[a] = _floats(source, no, " ".join(parts[1:]), 6)
            if vel[a, 2] != 0.0 or vel[a, 3] != 0.0 or vel[a, 4] != 0.0:
                raise _bad(source, "vz, wx and wy must be 0 in 2D", no, text)
        velocities, spins = vel[order][:, 0:2], vel[order][:, 5]
    pos = data[:, 2:4] - np.array([xlo, ylo]) + images @ cell.T
    packing = Packing(
        cell=cell,
        positions=pos[order],
        radii=0.5 * data[order, 0],
        velocities=velocities,
        spins=spins,
        density=data[order, 1],
        types=types[order],
    )
    return validate_packing(packing, source)


def format_lammps(packing: Packing, density: float = 2650.0, title: str = "") -> str:
    """A LAMMPS data file (atom style sphere, 2D) of ``packing``.

    ``density`` fills disks without a density [kg/m^3]. Raises InputError for a cell with
    ``h21 != 0`` (LAMMPS boxes are upper triangular).
    """
    p = validate_packing(packing)
    h = p.cell
    if h[1, 0] != 0.0:
        raise _bad("<LAMMPS export>", f"cell {h.tolist()} has h21 != 0",
                   allowed="an upper-triangular cell [[Lx, xy], [0, Ly]]")  # fmt: skip
    dens = p.density if p.density is not None else np.full(p.n, float(density))
    types = p.types if p.types is not None else np.ones(p.n, dtype=np.int64)
    zhalf = float(2.0 * p.radii.max())
    out = [
        f"LAMMPS data file (atom style sphere, 2D) written by granfab {title}".rstrip(),
        "",
        f"{p.n} atoms",
        f"{int(types.max())} atom types",
        "",
        f"0 {_fmt(h[0, 0])} xlo xhi",
        f"0 {_fmt(h[1, 1])} ylo yhi",
        f"{_fmt(-zhalf)} {_fmt(zhalf)} zlo zhi",
    ]
    if h[0, 1] != 0.0:
        out.append(f"{_fmt(h[0, 1])} 0 0 xy xz yz")
    out += ["", "Atoms # sphere", ""]
    for i in range(p.n):
        x, y = p.positions[i]
        out.append(
            f"{i + 1} {types[i]} {_fmt(2.0 * p.radii[i])} {_fmt(dens[i])} {_fmt(x)} {_fmt(y)} 0"
        )
    if p.velocities is not None or p.spins is not None:
        v = p.velocities if p.velocities is not None else np.zeros((p.n, 2))
        w = p.spins if p.spins is not None else np.zeros(p.n)
        out += ["", "Velocities", ""]
        for i in range(p.n):
            out.append(f"{i + 1} {_fmt(v[i, 0])} {_fmt(v[i, 1])} 0 0 0 {_fmt(w[i])}")
    return "\n".join(out) + "\n"


def write_lammps(path: str | os.PathLike[str], packing: Packing, density: float = 2650.0) -> Path:
    """Write a LAMMPS data file atomically (see :func:`format_lammps`)."""
    atomic_write_text(path, format_lammps(packing, density=density, title=Path(path).name))
    return Path(path)


# -- HDF5 --------------------------------------------------------------------------------------

_H5_FIELDS = Packing._fields


def write_packing_h5(
    path: str | os.PathLike[str],
    packing: Packing,
    scene_text: str = "",
    attrs: dict[str, Any] | None = None,
) -> Path:
    """Write ``granfab.packing/1`` atomically (reproducible bytes apart from ``created``)."""
    import granfab_dem

    p = validate_packing(packing, str(path))
    with atomic_h5(path) as f:
        f.attrs["schema"] = f"{PACKING_SCHEMA_FAMILY}/{PACKING_SCHEMA_VERSION}"
        f.attrs["granfab_version"] = granfab_dem.__version__
        f.attrs["created"] = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        f.attrs["scene"] = str(scene_text)
        for key, value in sorted((attrs or {}).items()):
            f.attrs[key] = value
        for name in sorted(_H5_FIELDS):
            value = getattr(p, name)
            if value is not None:
                create_dataset(f, name, value, extendable=False)
    return Path(path)


def read_packing_h5(path: str | os.PathLike[str]) -> tuple[Packing, dict[str, Any]]:
    """Read ``granfab.packing/1``; return the packing and the root attributes."""
    f = open_h5_checked(path, PACKING_SCHEMA_FAMILY, PACKING_SCHEMA_VERSION)
    with f:
        try:
            fields = {name: f[name][()] for name in _H5_FIELDS if name in f}
        except OSError as exc:
            raise _bad(str(path), f"corrupt packing file ({exc})") from exc
        attrs = {k: plain(v) for k, v in f.attrs.items()}
    for need in ("cell", "positions", "radii"):
        if need not in fields:
            raise _bad(str(path), f"dataset '{need}' missing")
    return validate_packing(Packing(**fields), str(path)), attrs


# -- dispatch ----------------------------------------------------------------------------------


def packing_format(path: str | os.PathLike[str], sniff: bool = True) -> str:
    """'h5', 'lammps' or 'text' from the file name (and with ``sniff`` the HDF5 signature)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in H5_SUFFIXES:
        return "h5"
    if sniff and path.is_file():
        with open(path, "rb") as fh:
            if fh.read(8) == b"\x89HDF\r\n\x1a\n":
                return "h5"
    if suffix in LAMMPS_SUFFIXES or path.name.startswith("data."):
        return "lammps"
    return "text"


def read_packing(path: str | os.PathLike[str], fmt: str | None = None) -> Packing:
    """Read a packing in any supported format (chosen by :func:`packing_format` or ``fmt``).

    Raises:
        InputError: the file is missing or malformed (naming the file and line).
    """
    path = Path(path)
    if not path.is_file():
        raise _bad(str(path), "packing file not found")
    fmt = fmt or packing_format(path)
    if fmt == "h5":
        return read_packing_h5(path)[0]
    if fmt == "lammps":
        return read_lammps(path)
    if fmt == "text":
        return read_text(path)
    raise InputError("unknown packing format", key="format", value=fmt,
                     allowed="h5, lammps, text")  # fmt: skip


def write_packing(
    path: str | os.PathLike[str], packing: Packing, fmt: str | None = None, **kwargs: Any
) -> Path:
    """Write a packing in the format given by ``fmt`` or the file name, atomically."""
    fmt = fmt or packing_format(path, sniff=False)
    if fmt == "h5":
        return write_packing_h5(path, packing, **kwargs)
    if fmt == "lammps":
        return write_lammps(path, packing, **kwargs)
    if fmt == "text":
        return write_text(path, packing)
    raise InputError("unknown packing format", key="format", value=fmt,
                     allowed="h5, lammps, text")  # fmt: skip
