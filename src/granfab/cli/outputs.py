"""One check for every file a command writes: never lose an input or a file of another kind.

Each command calls :func:`claim_outputs` before it starts working, with the files it will write
(each with its *kind*) and the files it reads. An output is refused (InputError, exit 2, one
line) when

* it is one of the inputs (the same file, whatever the spelling of the path);
* its name does not fit its kind (a drive file is HDF5: ``.h5``; a card is ``.toml`` ...);
* a file is already there that is not of the same kind: another granfab HDF5 schema (a run, a
  packing, a drive, an ensemble -- read from the root ``schema`` attribute), a TOML file that is
  not a model card (a scene, a load path), or anything this module cannot name.

A file of the same kind is replaced, and the command says so on standard error. Recognising a
kind reads only the HDF5 root attributes, a TOML file's top-level keys or a text packing.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from granfab_dem.atomic import check_output_path

from granfab.errors import InputError

H5 = (".h5", ".hdf5")
FIGURE = (".png", ".pdf", ".svg", ".svgz", ".eps", ".ps", ".jpg", ".jpeg", ".tif", ".tiff",
          ".webp", ".pgf")
TEXT_PACKING = (".txt", ".dat", ".xy")
LAMMPS = (".data", ".lmp", ".lammps")


@dataclass(frozen=True)
class Kind:
    """A kind of result file: what it is called, the suffixes it may have, its HDF5 schema."""

    name: str
    suffixes: tuple[str, ...]
    schema: str | None = None


KINDS = {
    "run": Kind("run file", H5, "granfab.run"),
    "packing": Kind("packing", H5 + TEXT_PACKING + LAMMPS, "granfab.packing"),
    "drive": Kind("drive file", H5, "granfab.drive"),
    "ensemble": Kind("ensemble file", H5, "granfab.ensemble"),
    "card": Kind("model card", (".toml",)),
    "figure": Kind("figure", FIGURE),
}
SCHEMA_KINDS = {k.schema: key for key, k in KINDS.items() if k.schema}


def kind_of(path: Path) -> tuple[str | None, str]:
    """(kind key or None, description) of the existing file ``path``."""
    with open(path, "rb") as fh:
        head = fh.read(8)
    if head == b"\x89HDF\r\n\x1a\n":
        return _hdf5_kind(path)
    suffix = path.suffix.lower()
    if suffix == ".toml":
        return _toml_kind(path)
    if suffix in FIGURE:
        return "figure", "a figure"
    if suffix in TEXT_PACKING + LAMMPS or path.name.startswith("data."):
        return _text_packing_kind(path)
    if suffix == ".csv":
        return None, "a CSV table (a load path?)"
    if suffix == ".json":
        return None, "a JSON file"
    return None, "a file granfab does not write"


def _hdf5_kind(path: Path) -> tuple[str | None, str]:
    import h5py

    try:
        with h5py.File(path, "r") as f:
            schema = f.attrs.get("schema")
    except OSError:
        return None, "a corrupt HDF5 file"
    schema = schema.decode() if isinstance(schema, bytes) else schema
    if not isinstance(schema, str):
        return None, "an HDF5 file that granfab did not write"
    key = SCHEMA_KINDS.get(schema.partition("/")[0])
    return key, f"a {KINDS[key].name} ({schema})" if key else f"an HDF5 file of schema {schema}"


def _toml_kind(path: Path) -> tuple[str | None, str]:
    import tomllib

    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return None, "a TOML file that does not parse"
    if "law" in data:
        return "card", "a model card"
    if "segment" in data or "schema" in data:
        return None, "a load path (TOML)"
    return None, "a TOML file that is not a model card (a scene?)"


def _text_packing_kind(path: Path) -> tuple[str | None, str]:
    from granfab_dem.packings import read_packing

    try:
        read_packing(path)
    except (InputError, ValueError, OSError):
        return None, "a text file that is not a packing"
    return "packing", "a packing"


def _same_file(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return a.samefile(b)
    except OSError:
        pass
    return a.resolve() == b.resolve()


def check_output(path: str | Path, kind: str, inputs: Iterable[str | Path | None] = (),
                 key: str = "--out") -> bool:
    """Refuse ``path`` as an output of ``kind`` (module docstring); True if it replaces one.

    Raises:
        InputError: the path is an input, has the wrong suffix, or holds a file of another kind
            (also: its folder does not exist, it is a folder).
    """
    out = Path(path)
    want = KINDS[kind]
    check_output_path(out)
    for given in inputs:
        if given is not None and _same_file(out, Path(given)):
            raise InputError("is also an input of this command; refusing to overwrite it",
                             key=key, value=str(out), allowed=f"a new path for the {want.name}")
    suffix = out.suffix.lower()
    packing_name = kind == "packing" and out.name.startswith("data.")
    if suffix not in want.suffixes and not packing_name:
        raise InputError(f"not a name for a {want.name}", key=key, value=str(out),
                         allowed=", ".join(want.suffixes))
    if not out.exists():
        return False
    found, what = kind_of(out)
    if found != kind:
        raise InputError(f"is {what}; refusing to replace it with a {want.name}", key=key,
                         value=str(out), allowed=f"a new path, or an existing {want.name}")
    return True


def claim_outputs(outputs: Sequence[tuple[str | Path, str]],
                  inputs: Iterable[str | Path | None] = (), key: str = "--out") -> list[Path]:
    """Check every ``(path, kind)`` of ``outputs``; say on stderr which existing ones are
    replaced (one line); return those paths."""
    inputs = list(inputs)
    replaced = [Path(p) for p, kind in outputs if check_output(p, kind, inputs, key)]
    if replaced:
        names = ", ".join(str(p) for p in replaced)
        print(f"granfab: replacing the existing {_what(outputs, replaced)} {names}",
              file=sys.stderr, flush=True)
    return replaced


def claim_output(path: str | Path, kind: str, inputs: Iterable[str | Path | None] = (),
                 key: str = "--out") -> bool:
    """:func:`claim_outputs` for one file; True if an existing result is replaced."""
    return bool(claim_outputs([(path, kind)], inputs, key))


def _what(outputs, replaced) -> str:
    kinds = {kind for p, kind in outputs if Path(p) in replaced}
    return KINDS[kinds.pop()].name if len(kinds) == 1 else "results"
