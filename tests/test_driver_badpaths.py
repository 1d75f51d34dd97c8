"""Bad paths give InputError naming the segment and the key."""

import pytest
from _driver_laws import StrainOnlyToy
from granfab_dem.loadpath import loads_path

from granfab.driver import drive, paths
from granfab.errors import InputError

GOOD = """
[[segment]]
name = "shear"
xx = { strain_increment = 1e-3 }
yy = "hold"
xy = "fix"
"""


@pytest.mark.parametrize(("text", "pattern"), [
    (GOOD.replace('yy = "hold"', 'yy = { strian = 1 }'), r"segment\[1\] \(shear\)\.yy\.strian"),
    (GOOD.replace('yy = "hold"', 'yy = "keep"'), r"segment\[1\] \(shear\)\.yy = 'keep'"),
    (GOOD.replace('yy = "hold"', ''), r"segment\[1\] \(shear\).*missing target for yy"),
    (GOOD.replace('xx = { strain_increment = 1e-3 }', 'xx = { strain_increment = "a" }'),
     r"xx\.strain_increment = 'a'"),
    (GOOD + 'stop = { eta_beyond = 0.4 }\n', r"stop\.eta_beyond"),
    (GOOD + 'colour = 3\n', r"segment\[1\]\.colour"),
    ("[[segment]]\nxx = 'fix'\nev = 'fix'\neq = { strain = 1e-3 }\n", r"not independent"),
    (GOOD.replace('xy = "fix"', 'xy = { stress = 1e5 }\nev = { strain = 0 }'),
     r"exactly three controls"),
    ("[[segment]]\nq = { strain = 1 }\nxx = 'fix'\nxy = 'fix'\n", r"q\.strain.*stress variable"),
])
def test_bad_path_text_names_segment_and_key(text, pattern):
    with pytest.raises(InputError, match=pattern):
        loads_path(text)


def test_stress_target_in_a_strain_only_law_names_segment_and_key():
    with pytest.raises(InputError, match=r"segment\[1\] \(shear\)\.yy.*stress control"):
        drive(StrainOnlyToy(), paths.drained_biaxial(1e-3, 5))
    # the same law follows a strain-only path
    assert drive(StrainOnlyToy(), paths.isochoric_biaxial(1e-3, 5)).success


def test_unknown_stop_quantity_for_the_law_names_segment_and_key():
    path = loads_path(GOOD + "stop = { omega_above = 0.3 }\n")
    with pytest.raises(InputError, match=r"segment\[1\] \(shear\)\.stop\.omega_above"):
        drive("frozen", path)


def test_bad_csv_and_missing_files(tmp_path):
    from granfab_dem.loadpath import load_path
    bad = tmp_path / "p.csv"
    bad.write_text("strain_xx,stress_zz\n0,1\n")
    with pytest.raises(InputError, match="stress_zz"):
        load_path(bad)
    bad.write_text("strain_xx,stress_yy\n0,1e5\n1e-3\n")
    with pytest.raises(InputError, match="line 3"):
        load_path(bad)
    with pytest.raises(InputError, match="no such load path"):
        drive("frozen", str(tmp_path / "nope.toml"))
    with pytest.raises(InputError, match="unknown integrator"):
        drive("frozen", paths.isotropic(1e5), "rk5")
