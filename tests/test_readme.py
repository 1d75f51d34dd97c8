"""README's command list and docs table against the real command line and the real docs/.

* every command ``granfab … --help`` lists, and every option its help lists, is in the
  command list of README's "Commands" section; nothing in that list is a command or an option
  that does not exist;
* an option the parser requires is shown without brackets, an optional one inside ``[...]``
  (except the two that pick one of ``drive``'s two forms);
* every page of docs/ is in README's documentation table, and every page there exists.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

from granfab.cli.main import build_parser

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
#: options argparse leaves optional because they pick one of a command's forms: ``granfab drive
#: CARD PATH -o DRIVE.h5`` or ``granfab drive --replay CASE``; ``granfab select … --dem`` (the
#: command itself checks them)
FORM_OPTIONS = {("drive", "-o"), ("drive", "--replay"), ("select", "--dem")}
DESCRIPTION_COLUMN = 40  # a continuation line indented this far is a description
OPTION = re.compile(r"(?<![\w-])(--?[A-Za-z][\w-]*)")


def _commands(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()):
    """(path, parser) of every command with its own options: the top level and every leaf."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not path or not subs:
        yield path, parser
    for action in subs:
        for name, child in action.choices.items():
            yield from _commands(child, (*path, name))


def _listed_options(parser: argparse.ArgumentParser) -> dict[str, argparse.Action]:
    """Every spelling of every option ``--help`` shows, to its action (not -h/--help)."""
    return {flag: action for action in parser._actions
            if action.option_strings and action.help != argparse.SUPPRESS
            and not isinstance(action, argparse._HelpAction)
            for flag in action.option_strings}


COMMANDS = dict(_commands(build_parser()))
PREFIXES = {p[:k] for p in COMMANDS for k in range(len(p) + 1)}


def _command_block(text: str) -> str:
    section = text.split("\n## Commands\n", 1)[1].split("\n## ", 1)[0]
    return section.split("```\n", 2)[1]


def _entries(block: str):
    """(command path, [(option, bracketed)], first line) for each entry: a line ``granfab …``
    and the indented lines after it, descriptions (after two spaces, or a line of its own
    indented to the description column) left out."""
    entries, current = [], None
    for line in block.splitlines():
        indent = len(line) - len(line.lstrip())
        usage = re.split(r" {2,}", line.strip())[0]  # the description follows two spaces
        if line.startswith("granfab"):
            current = [usage]
            entries.append(current)
        elif line.strip():
            assert current is not None and indent, f"stray line {line!r}"
            if indent < DESCRIPTION_COLUMN:
                current.append(usage)
    for lines in entries:
        text = " ".join(lines)
        words = text.split()[1:]
        path: tuple[str, ...] = ()
        while words and (*path, words[0]) in PREFIXES:
            path = (*path, words.pop(0))
        found = []
        for m in OPTION.finditer(text):
            depth = text[:m.start()].count("[") - text[:m.start()].count("]")
            found.append((m.group(1), depth > 0))
        yield path, found, lines[0]


ENTRIES = list(_entries(_command_block(README)))


def test_the_parser_has_commands_to_check():
    assert ("demo",) in COMMANDS and ("chart", "work-precision") in COMMANDS
    assert len(ENTRIES) >= len(COMMANDS)


@pytest.mark.parametrize("path", sorted(COMMANDS), ids=lambda p: " ".join(p) or "granfab")
def test_every_command_and_option_of_help_is_in_readme(path):
    entries = [e for e in ENTRIES if e[0] == path]
    name = " ".join(("granfab", *path))
    assert entries, f"README's command list has no line for `{name}`"
    shown = {flag for _, found, _ in entries for flag, _ in found}
    for flag, action in _listed_options(COMMANDS[path]).items():
        if not set(action.option_strings) & shown:
            pytest.fail(f"`{name} --help` lists {flag}; README's command list does not")


@pytest.mark.parametrize("entry", ENTRIES, ids=[e[2][:60] for e in ENTRIES])
def test_every_option_in_readme_exists_and_is_bracketed_right(entry):
    path, found, first = entry
    assert path in COMMANDS, f"README lists `{first}`: no such command"
    options = _listed_options(COMMANDS[path])
    name = " ".join(("granfab", *path))
    for flag, bracketed in found:
        if flag in ("-h", "--help"):
            continue
        assert flag in options, f"README lists {flag} for `{name}`: `{name} --help` has no {flag}"
        if options[flag].required:
            assert not bracketed, f"`{name}`: {flag} is required, README shows it in [...]"
        elif (" ".join(path), flag) not in FORM_OPTIONS:
            assert bracketed, f"`{name}`: {flag} is optional, README shows it as required"


def test_the_checker_sees_a_wrong_list():
    """A made-up option, a missing one and a wrongly bracketed one are all seen."""
    block = "granfab laws --json --colour\n"
    (path, found, _), = _entries(block)
    assert path == ("laws",) and found == [("--json", False), ("--colour", False)]
    assert "--colour" not in _listed_options(COMMANDS[path])
    assert not _listed_options(COMMANDS[path])["--json"].required  # so unbracketed is wrong
    (path, found, _), = _entries("granfab chart dem-resolution SCENE -o F [--n N]\n")
    assert path == ("chart", "dem-resolution") and ("--n", True) in found
    assert "--safety" in _listed_options(COMMANDS[path])  # missing from this line


def _docs_table(text: str) -> set[str]:
    section = text.split("\n## Documentation\n", 1)[1].split("\n## ", 1)[0]
    return set(re.findall(r"^\| \[docs/([\w.-]+\.md)\]\(docs/\1\) \|", section, re.M))


def test_every_docs_page_is_in_the_readme_table_and_every_row_exists():
    listed = _docs_table(README)
    pages = {p.name for p in (ROOT / "docs").glob("*.md")}
    assert pages, "no docs pages found"
    assert not pages - listed, f"docs pages missing from README's table: {sorted(pages - listed)}"
    assert not listed - pages, f"README's table lists missing pages: {sorted(listed - pages)}"
