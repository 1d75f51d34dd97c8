"""The drained-biaxial benchmark (docs/theory.md) end to end: ``granfab drive`` on the benchmark
card and path ends at Z/Z0 = 0.9080 and a_c = 0.1871 (4 significant figures), with the stop
located on eta = 0.45."""

import json
from pathlib import Path

import pytest

from granfab.cli.main import main
from granfab.io import read_drive

ROOT = Path(__file__).resolve().parents[1]
CARD = ROOT / "models" / "cards" / "benchmark_exponential_w08.toml"
PATH = ROOT / "models" / "paths" / "benchmark_drained_eta045.toml"


def test_benchmark_end_to_end(tmp_path, capsys):
    out = tmp_path / "bench.h5"
    rc = main(["drive", str(CARD), str(PATH), "-o", str(out), "--json"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    d = read_drive(out)
    Z, a_c, eta = d.series["Z"], d.series["a_c"], d.series["eta"]
    assert eta[-1] == pytest.approx(0.45, abs=1e-12)
    assert eta[-2] < 0.45  # the stop is inside the last step, not the first step past it
    assert f"{Z[-1] / Z[0]:.4f}" == "0.9080"
    assert f"{a_c[-1]:.4f}" == "0.1871"
    assert summary["final"]["a_c"] == pytest.approx(a_c[-1])
    # the closed form (granfab.theory's kernel) to better than 4 figures
    from granfab.theory.second_order import benchmark_drained_biaxial

    z_exact, a_exact = benchmark_drained_biaxial(0.45, 0.8)
    assert abs(Z[-1] / Z[0] - z_exact) < 2e-5 and abs(a_c[-1] - a_exact) < 5e-5
