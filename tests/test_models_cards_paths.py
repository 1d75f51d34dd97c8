"""Every bundled card on every bundled path: followed to its end, or stopped at the law's limit
with a message naming it (the pairs outside a card's range are listed in
models/paths/README.md). Fixed-step RK4 with 20 steps a segment keeps it fast; each law's
kernels compile once."""

from pathlib import Path

import pytest

from granfab.cli.main import main
from granfab.driver import drive

ROOT = Path(__file__).resolve().parents[1] / "models"
CARDS = sorted(p.name for p in (ROOT / "cards").glob("*.toml"))
PATHS = sorted(p.name for p in (ROOT / "paths").glob("*.toml")) + ["measured_example.csv"]
SHEAR = {"constant_p_biaxial.toml", "cyclic_axial_1e-3.toml", "drained_biaxial.toml",
         "isochoric_biaxial.toml", "simple_shear.toml", "measured_example.csv"}
# the pairs whose path leaves the card's range (eta past 1/(2 omega_n), or a_c -> 1)
OUTSIDE = {
    "benchmark_exponential_w08.toml": set(PATHS) - {"benchmark_drained_eta045.toml",
                                                    "isotropic_compression.toml"},
    "dem_like_2nd.toml": SHEAR,
    "peer_plastic_2nd.toml": SHEAR | {"cyclic_axial_1e-4.toml", "cyclic_axial_growing.toml"},
    "section55_kappa04.toml": {"cyclic_axial_1e-3.toml"},
    # loss_gain_cs: a stress path past its strength
    "disks_family.toml": {"benchmark_drained_eta045.toml"},
}


def test_the_table_covers_the_bundled_files():
    assert set(OUTSIDE) == set(CARDS) and len(PATHS) == 12


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("card", CARDS)
def test_a_card_follows_a_path_or_names_the_limit_it_reached(card, path):
    res = drive(ROOT / "cards" / card, ROOT / "paths" / path, "rk4", steps=20, check=False)
    if path in OUTSIDE[card]:
        assert not res.success
        assert "the path reached the law's limit" in res.message, res.message
    else:
        assert res.success, res.message
        assert len(res.y) > 2


def test_the_command_line_exits_3_naming_the_limit(tmp_path, capsys):
    out = tmp_path / "d.h5"
    rc = main(["drive", str(ROOT / "cards" / "dem_like_2nd.toml"),
               str(ROOT / "paths" / "drained_biaxial.toml"), "-o", str(out)])
    err = capsys.readouterr().err
    assert rc == 3, err
    assert "eta < 1/(2 omega_n) = 0.5556" in err and out.exists()
