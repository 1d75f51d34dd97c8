"""No project file refers to a document that does not ship with the project.

The design, theory and numerics notes the project started from are not part of the repository;
everything a reader needs from them is said in docs/. This test reads every tracked text file
(``git ls-files``; binary files, recognised by a NUL byte, are skipped: their text is data) and
fails on a mention of those notes by name or of the folder beside the repository. The names are
built from pieces so that this file does not match itself.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_NOTES = ("THE" + "ORY", "DES" + "IGN", "NUMER" + "ICS", "STY" + "LE")
_NAMES = "|".join(_NOTES)
# "X.md", "X §3.2" or "X 5.6" for a note X, or the folder beside the repository
FORBIDDEN = re.compile(rf"\b(?:{_NAMES})(?:\.md\b|'s\b|\s*§|\s+\d)|\.\./" + "sha" + "red")


def offending_lines(text: str) -> list[str]:
    """The lines of ``text`` that name one of the notes or the outside folder."""
    return [line.strip() for line in text.splitlines() if FORBIDDEN.search(line)]


def tracked_text_files() -> list[Path]:
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True)
    files = []
    for name in out.stdout.decode().split("\0"):
        path = ROOT / name
        if name and path.is_file() and b"\0" not in path.read_bytes():
            files.append(path)
    return files


def test_the_pattern_catches_each_note_and_the_outside_folder():
    for note in _NOTES:
        assert offending_lines(f"see {note}.md §3.2 for why")
        assert offending_lines(f"as in {note} §8.1") and offending_lines(f"{note} 5.6: held")
    assert offending_lines("read ../" + "shared/x.toml")
    assert not offending_lines("see docs/theory.md and docs/dem.md §4")
    assert not offending_lines(_NOTES[0] + "_TABLE = 3  # an identifier is not a citation")


def test_no_tracked_file_cites_a_document_outside_the_repository():
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    files = tracked_text_files()
    assert len(files) > 100  # the listing worked
    bad = {str(p.relative_to(ROOT)): lines for p in files
           if (lines := offending_lines(p.read_text(encoding="utf-8", errors="replace")))}
    assert not bad, f"files citing documents outside the repository: {bad}"
