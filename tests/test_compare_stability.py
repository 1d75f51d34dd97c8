"""Stability maps: on a linear test law the boundary between success and failure along the step
axis sits at each method's real-axis stability bound; failures carry the driver's reason; the
command line writes PNG, PDF and JSON, and refuses bad input with exit 2 and no file.

The linear law is the driver tests' ``toy`` law with alpha = beta = 0 and linear elasticity
(n = 0): Z and a_c stay put and x obeys dx/dε_q = -k (x - a_c), so on the isochoric path
(ε_q imposed) y = x - a_c follows dy/dh = λ y with λ = -k per unit of ε_q.
"""

import json
from pathlib import Path

import pytest
from _driver_laws import ToyLaw
from granfab_dem.loadpath import loads_path

from granfab.cli.main import main
from granfab.compare.stability import stability_map
from granfab.driver import paths
from granfab.driver.card import bind

PATHS = Path(__file__).resolve().parents[1] / "models" / "paths"
K = 1.0e5  # |λ| per unit of ε_q
SHEAR = 2.0e-3  # ε_q imposed: |λ| ε_q = 200, so the exact y ends at 0.3 exp(-200) ~ 0
LINEAR = bind(ToyLaw(), {"alpha": 0.0, "beta": 0.0, "k": K, "n": 0.0},
              {"stress": [1.0e5, 1.0e5, 0.0], "Z": 4.0, "a_c": 0.2, "x": 0.5})
BOUNDS = {"forward_euler": 2.0, "heun": 2.0, "rk4": 2.785}  # h|λ| on the negative real axis
# each method's amplification factor per step, R(z) with z = hλ: y_n = R(z)^n y_0
AMPLIFICATION = {"forward_euler": lambda z: 1 + z, "heun": lambda z: 1 + z + z**2 / 2,
                 "rk4": lambda z: 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24}
BELOW, ABOVE = 0.95, 1.05
STEPS = sorted({f * b / K for b in set(BOUNDS.values()) for f in (BELOW, ABOVE)} | {20.0 / K})


@pytest.fixture(scope="module")
def linear_map():
    return stability_map(LINEAR, {"isochoric": paths.isochoric_biaxial(2 * SHEAR, 10)},
                         integrators=(*BOUNDS, "backward_euler", "adaptive"), steps=STEPS,
                         quantities=("x",))


@pytest.mark.parametrize("method", list(BOUNDS))
def test_the_boundary_sits_at_the_methods_stability_bound(linear_map, method):
    bound = BOUNDS[method]
    below = linear_map.cell(method, "isochoric", BELOW * bound / K)
    above = linear_map.cell(method, "isochoric", ABOVE * bound / K)
    # the steps actually taken (ceil(ε_q / h) per path) bracket the bound as well
    assert SHEAR / below["n_steps"] * K < bound < SHEAR / above["n_steps"] * K
    assert below["outcome"] == "success" and below["error"] < 1e-2, below
    assert above["outcome"] == "unstable", above
    assert "stability bound" in above["reason"] and above["error"] > 1.0
    # the end error is the amplification of the start's distance to the limit, |R(hλ)|^n
    for cell in (below, above):
        n = cell["n_steps"]
        assert cell["error"] == pytest.approx(abs(AMPLIFICATION[method](-K * SHEAR / n)) ** n,
                                              rel=1e-6)
    edge = next(b for b in linear_map.boundaries() if b["integrator"] == method)
    assert edge["last_success"] * K < bound < edge["first_failure"] * K
    assert edge["outcome"] == "unstable"


@pytest.mark.parametrize("method", ["backward_euler", "adaptive"])
def test_a_stable_and_error_controlled_schemes_pass_every_step(linear_map, method):
    cells = [c for c in linear_map.cells if c["integrator"] == method]
    assert len(cells) == len(STEPS)
    assert all(c["outcome"] == "success" for c in cells), cells
    assert max(c["step"] for c in cells) * K == pytest.approx(20.0)


def test_bound_and_controllability_failures_carry_the_drivers_reason():
    toy = ToyLaw()
    start = {"stress": [1.2e5, 1.0e5, 0.0], "Z": 4.0, "a_c": 0.0, "x": 0.5}
    # a loss step alpha * h = 5: forward Euler takes Z below zero in its first step
    losing = bind(toy, {"alpha": 5000.0, "beta": 60.0, "k": 100.0}, start)
    smap = stability_map(losing, {"drained": paths.drained_biaxial(1e-2, 10)},
                         integrators=("forward_euler",), steps=(1e-3,))
    cell = smap.cell("forward_euler", "drained", 1e-3)
    assert cell["outcome"] == "bound" and "Z = -" in cell["reason"], cell
    assert cell["error"] is None
    # stiffness ~ (1 - eps_xx / eps_peak): the held lateral stress is lost at eps_xx = 2e-3
    softening = bind(toy, {"eps_peak": 2e-3, "alpha": 0.0, "beta": 0.0, "k": 0.0}, start)
    smap = stability_map(softening, {"drained": paths.drained_biaxial(3e-3, 10),
                                     "isochoric": paths.isochoric_biaxial(3e-3, 10)},
                         integrators=("rk4",), steps=(1e-4,))
    lost = smap.cell("rk4", "drained", 1e-4)
    assert lost["outcome"] == "uncontrollable" and "controllability" in lost["reason"], lost
    assert smap.references["drained"]["method"] is None  # no reference passes the peak either
    assert smap.cell("rk4", "isochoric", 1e-4)["outcome"] == "success"


CARD = """
law = "frozen"
[parameters]
K = 2.0e7
G = 1.0e7
[initial]
stress = [1.0e5, 1.0e5, 0.0]
Z = 4.0
"""


def test_the_command_line_writes_png_pdf_and_every_cell(tmp_path, capsys):
    card = tmp_path / "frozen.toml"
    card.write_text(CARD)
    out = tmp_path / "map.png"
    rc = main(["chart", "stability", str(card), "--paths", str(PATHS / "drained_biaxial.toml"),
               str(PATHS / "simple_shear.toml"), "--integrators", "forward_euler,rk4",
               "--steps", "1e-4", "5e-4", "-o", str(out), "--json"])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    summary = json.loads(captured.out.strip().splitlines()[-1])
    assert out.stat().st_size > 10_000 and (tmp_path / "map.pdf").stat().st_size > 5_000
    cells = summary["cells"]
    assert len(cells) == 2 * 2 * 2
    assert {(c["integrator"], c["path"], c["step"]) for c in cells} == {
        (m, p, h) for m in ("forward_euler", "rk4") for p in ("drained_biaxial", "simple_shear")
        for h in (1e-4, 5e-4)}
    for c in cells:  # the frozen law is linear: every method is exact at every step
        assert set(c) >= {"integrator", "path", "step", "outcome", "reason", "error"}
        assert c["outcome"] == "success" and c["error"] < 1e-9, c
    # 2e-3 of axial strain and 1e-3 of shear strain in steps of at most 5e-4
    assert {c["path"]: c["n_steps"] for c in cells if c["step"] == 5e-4} == {
        "drained_biaxial": 4, "simple_shear": 2}


@pytest.mark.parametrize("args, named", [
    (["--integrators", "rk4,leapfrog"], "'leapfrog'"),
    (["--steps", "1e-4,0"], "= 0.0"),
    (["--steps=-1e-5"], "= -1e-05"),
    (["--steps", "1e-4,abc"], "'abc'"),
    (["--paths", str(PATHS / "no_such.toml")], "no_such.toml"),
    (["-o", "map.svg"], "'map.svg'"),
    (["--quantities", "Z,phi"], "--quantities = 'phi'"),
])
def test_bad_input_exits_2_naming_the_value_and_writes_nothing(tmp_path, capsys, monkeypatch,
                                                               args, named):
    monkeypatch.chdir(tmp_path)  # a relative -o lands here
    card = tmp_path / "frozen.toml"
    card.write_text(CARD)
    out = tmp_path / "map.png"
    argv = ["chart", "stability", str(card), "--paths", str(PATHS / "drained_biaxial.toml"),
            "-o", str(out), *args]
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and named in lines[0] and "allowed" in lines[0], err
    assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["frozen.toml"]


def test_a_path_without_a_strain_row_is_refused():
    stress_only = loads_path("""
        [[segment]]
        xx = { stress = 1.2e5 }
        yy = "hold"
        xy = "hold"
        steps = 10
    """)
    from granfab.errors import InputError

    with pytest.raises(InputError, match="no strain-controlled segment"):
        paths.with_strain_step(stress_only, 1e-4)
