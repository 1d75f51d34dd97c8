"""Bad command-line input exits 2 with a one-line message naming what is wrong — never 1 (an
unexpected exception) and never a silent success. Every case runs ``granfab.cli.main.main``
in-process and fails fast, before any simulation work."""

from __future__ import annotations

from pathlib import Path

import pytest
from _tiny_scene import tiny_scene

from granfab.cli.main import main

MODELS = Path(__file__).resolve().parents[1] / "models"
CARD = MODELS / "cards" / "benchmark_exponential_w08.toml"
PATH = MODELS / "paths" / "benchmark_drained_eta045.toml"
SCENE = tiny_scene("""\
[loading]
axial_strain = 0.001
[output]
first = 1e-4
per_decade = 2
linear_above = 1e-3
linear_step = 5e-4
snapshots = [-1]
""")


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    root = tmp_path_factory.mktemp("cli")
    scene = root / "tiny.toml"
    scene.write_text(SCENE)
    run = root / "run.h5"
    drive = root / "drive.h5"
    assert main(["dem", "run", str(scene), "-o", str(run), "--no-progress"]) == 0
    assert main(["drive", str(CARD), str(PATH), "-o", str(drive)]) == 0
    return {"root": root, "scene": scene, "run": run, "drive": drive}


CASES = [
    ("dem run {root}/missing.toml -o {root}/x.h5", "missing.toml"),
    ("dem run {scene} -o {root}/no/x.h5", "folder does not exist"),
    ("dem run {scene} -o {root}", "is a folder"),
    ("dem run {scene} -o {root}/x.h5 --seed -1", "seed"),
    ("dem run {scene} -o {root}/x.h5 --packing {root}/none.txt", "none.txt"),
    ("dem run {scene} -o {root}/x.h5 --path {root}/none.toml", "none.toml"),
    ("dem run {scene} -o {root}/x.h5 --resume", "nothing to resume"),
    ("dem prepare {root}/missing.toml -o {root}/p.h5", "missing.toml"),
    ("dem bench --n 500 --steps 0", "steps"),
    ("dem show {root}/none.h5 --from 0 --to 1 -o {root}/f.png", "none.h5"),
    ("dem show {scene} --from 0 --to 1 -o {root}/f.png", "not an HDF5 file"),
    ("dem show {run} --from 0 --to 1 -o {root}/f.xyz", "--out"),
    ("drive {card} {path} -o {root}/d.h5 --rtol -1", "rtol"),
    ("drive {card} {path} -o {root}/d.h5 --rtol nan", "rtol"),
    ("drive {card} {path} -o {root}/d.h5 --steps 0", "steps"),
    ("drive {card} {path} -o {root}/d.h5 --steps -3", "steps"),
    ("drive {card} {path} -o {root}/d.h5 --integrator nope", "integrator"),
    ("drive {scene} {path} -o {root}/d.h5", "unknown key in a model card"),
    ("drive {card} {scene} -o {root}/d.h5", "unknown key"),
    ("calibrate {scene} -o {root}/c.toml", "not an HDF5 file"),
    ("calibrate {drive} -o {root}/c.toml", "granfab.drive file, not a granfab.run file"),
    ("compare {run} {drive} -o {root}/f.xyz", "--out"),
    ("compare {drive} {run} -o {root}/f.png", "granfab.drive file"),
]


@pytest.mark.parametrize(("command", "expect"), CASES, ids=[c for c, _ in CASES])
def test_bad_command_line_input_exits_2(files, capsys, command, expect):
    argv = command.format(card=CARD, path=PATH, **files).split()
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    lines = [ln for ln in err.strip().splitlines() if ln.startswith("granfab")]
    assert lines and expect in lines[-1], err
    leftovers = {p.name for p in files["root"].iterdir()} - {"tiny.toml", "run.h5", "drive.h5"}
    assert not leftovers, leftovers
