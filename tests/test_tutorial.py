"""docs/tutorial.md runs as written: every ```console and ```sh block, in order, in an empty folder.

* an ``sh`` block is a shell script (bash, ``set -e``);
* in a ``console`` block a line ``$ COMMAND`` is a command and the lines after it, up to the next
  command, are what it prints. A ``granfab …`` command runs in this process through
  :func:`granfab.cli.main.main` (the kernels stay loaded from one command to the next, which
  keeps the test cheap); anything else runs in bash. A command must exit with status 0, or with
  the status its trailing comment names (``# … exit status 3``);
* every line shown as output (but ``...``, which stands for lines left out, and warnings, whose
  appearance depends on how close a number falls to a threshold) is printed by the command, up
  to the numbers in it (numbers are compared as ``#``, table rules whatever their width: the
  words, not the last digits, must match);
* the pictures the page shows (``docs/tutorial/NAME.png``) are files its commands write;
* the physics the page states: Z falls and a_c rises, the plastic law misses less of the drop of
  Z than the stress-driven one, the drive along the run's own control stops early.

The plain ``` block of the install step is not run (the suite runs from an installed tree).
"""

from __future__ import annotations

import contextlib
import io
import re
import shlex
import subprocess
from pathlib import Path

import numpy as np

from granfab.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
TUTORIAL = ROOT / "docs" / "tutorial.md"
BLOCK = re.compile(r"^```(console|sh)\n(.*?)^```$", re.M | re.S)
NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")
EXPECTED_STATUS = re.compile(r"#.*exit status (\d+)\s*$")


def _blocks(text: str):
    """(kind, [(command, expected status, shown output lines)]) of every block to run."""
    for m in BLOCK.finditer(text):
        kind, body = m.group(1), m.group(2)
        if kind == "sh":
            yield kind, [(body, 0, [])]
            continue
        steps = []
        for line in body.splitlines():
            if line.startswith("$ "):
                status = EXPECTED_STATUS.search(line)
                steps.append((line[2:], int(status.group(1)) if status else 0, []))
            else:
                assert steps, f"output before any command in a console block: {line!r}"
                steps[-1][2].append(line)
        yield kind, steps


def _masked(line: str) -> str:
    """The line with every number as ``#``, runs of blanks as one and table rules (``-----``,
    as wide as their column's widest number) as ``--``."""
    return " ".join(re.sub(r"-{2,}", "--", NUMBER.sub("#", line)).split())


def _run(command: str, folder: Path) -> tuple[int, str]:
    words = shlex.split(command, comments=True)
    if words and words[0] == "granfab" and not set(command) & set("|&;<>$`"):
        out, err = io.StringIO(), io.StringIO()
        with contextlib.chdir(folder), contextlib.redirect_stdout(out), \
                contextlib.redirect_stderr(err):
            status = main(words[1:])
        return status, out.getvalue() + err.getvalue()
    proc = subprocess.run(["bash", "-e", "-c", command], cwd=folder, capture_output=True,
                          text=True, timeout=300)
    return proc.returncode, proc.stdout + proc.stderr


def _change_error(output: str, label: str, quantity: str, eps_a: str) -> float:
    """The relative error of ``granfab compare``'s table for one drive, quantity and strain."""
    for line in output.splitlines():
        if line.startswith(label + " "):
            cells = line[len(label):].split()
            if cells[0] == quantity and float(cells[1]) == float(eps_a):
                return float(cells[2])
    raise AssertionError(f"no row {label} {quantity} {eps_a} in the compare table")


def test_every_command_block_of_the_tutorial_runs_and_prints_what_it_shows(tmp_path):
    text = TUTORIAL.read_text()
    blocks = list(_blocks(text))
    assert {kind for kind, _ in blocks} == {"console", "sh"} and len(blocks) >= 6
    outputs = {}
    for _, steps in blocks:
        for command, expected, shown in steps:
            status, output = _run(command, tmp_path)
            assert status == expected, (f"`{command}` exited {status}, the tutorial says "
                                        f"{expected}:\n{output[-2000:]}")
            printed = {_masked(line) for line in output.splitlines()}
            for line in shown:
                if line.strip() == "..." or "warning:" in line:
                    continue
                assert _masked(line) in printed, (f"`{command}` did not print\n  {line}\n"
                                                  f"it printed:\n{output[-3000:]}")
            outputs[command.split("#")[0].strip()] = output

    for name in re.findall(r"\]\(tutorial/([\w.-]+\.png)\)", text):
        assert (tmp_path / name).is_file(), f"the tutorial shows {name}; its commands wrote none"
        assert (ROOT / "docs" / "tutorial" / name).is_file(), f"docs/tutorial/{name} missing"

    from granfab_dem.runfile import open_run

    with open_run(tmp_path / "run.h5") as run:
        eps = np.asarray(run.series("strain"))[:, 0]
        Z, a_c = np.asarray(run.series("Z")), np.asarray(run.series("a_c"))
    k = int(np.argmin(np.abs(eps - eps[0] - 1e-3)))
    assert Z[k] < Z[0] - 0.3 and a_c[k] > a_c[0] + 0.1  # "Z fell ..., a_c rose ..."
    compare = next(out for cmd, out in outputs.items() if cmd.startswith("granfab compare"))
    plastic = _change_error(compare, "loss_gain_plastic_2nd (drive_plastic)", "Z", "1e-3")
    stress = _change_error(compare, "loss_gain_2nd (drive_measured)", "Z", "1e-3")
    assert abs(plastic) < 0.2 < abs(stress)
    assert "loss_gain_2nd (drive_run): stopped early" in compare


def test_the_block_reader_sees_commands_outputs_and_statuses():
    text = ("```console\n$ granfab laws\nfrozen: ...\n$ granfab drive a b -o c  # exit status 3\n"
            "```\n```\nnot run\n```\n```sh\necho hi\n```\n")
    (k1, steps1), (k2, steps2) = _blocks(text)
    assert (k1, k2) == ("console", "sh")
    assert steps1 == [("granfab laws", 0, ["frozen: ..."]),
                      ("granfab drive a b -o c  # exit status 3", 3, [])]
    assert steps2 == [("echo hi\n", 0, [])]
    assert _masked("Z = 3.920, a_c  0.263 (34 outputs)") == "Z = #, a_c # (# outputs)"
    assert _masked("------  ---  -1.5e-3") == _masked("----  -----  2")
