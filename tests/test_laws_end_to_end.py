"""End to end: `granfab drive` on the benchmark card and path gives the analytic values."""

import json

from _laws_helpers import benchmark_exponential

from granfab.cli.main import main


def test_granfab_drive_reproduces_the_exponential_benchmark(tmp_path, capsys):
    out = tmp_path / "bench.h5"
    status = main(["drive", "models/cards/benchmark_exponential_w08.toml",
                   "models/paths/benchmark_drained_eta045.toml", "-o", str(out), "--json"])
    text = capsys.readouterr().out
    assert status == 0, text
    result = json.loads(text.strip().splitlines()[-1])
    final = result["final"]
    assert abs(final["eta"] - 0.45) < 1e-6
    z_ref, a_ref = benchmark_exponential(0.45, 0.8)
    assert f"{final['Z'] / 4.0:.4f}" == f"{z_ref:.4f}" == "0.9080"
    assert f"{final['a_c']:.4f}" == f"{a_ref:.4f}" == "0.1871"
    assert abs(final["Z"] / 4.0 / z_ref - 1.0) < 1e-4
    assert abs(final["a_c"] / a_ref - 1.0) < 1e-4
    assert out.exists()
