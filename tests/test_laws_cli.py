"""`granfab laws` lists the laws with their parameters; broken plugins warn and are skipped."""

import json
import sys
import warnings

import pytest

from granfab.cli.main import main
from granfab.laws import available_laws, get_law, refresh_laws

BUILT_IN = ("frozen", "loss_gain", "loss_gain_2nd", "loss_only", "gain_only")


def test_granfab_laws_lists_every_law_with_its_parameters(capsys):
    assert main(["laws"]) == 0
    text = capsys.readouterr().out
    for name in BUILT_IN:
        assert f"{name}: " in text
    assert "omega_n" in text and "rho_g" in text and "option bins" in text
    assert main(["laws", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(BUILT_IN) <= set(payload)
    assert payload["loss_gain"]["parameters"]["omega_n"]["default"] == 0.8
    assert payload["frozen"]["parameters"]["K"]["upper"] == "inf"


def _fake_distribution(tmp_path, name, entry_points):
    info = tmp_path / f"{name}-0.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.0\n")
    (info / "entry_points.txt").write_text("[granfab.laws]\n" + entry_points)


def test_a_broken_plugin_warns_and_is_skipped(tmp_path, monkeypatch):
    _fake_distribution(tmp_path, "broken_plugin",
                       "broken = no_such_module_anywhere:Law\nnotalaw = json:dumps\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    refresh_laws()
    try:
        with pytest.warns(RuntimeWarning) as record:
            laws = available_laws()
        messages = " ".join(str(w.message) for w in record)
        assert "broken" in messages and "notalaw" in messages
        assert "broken" not in laws and "notalaw" not in laws
        assert set(BUILT_IN) <= set(laws)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with pytest.raises(Exception, match="failed to load"):
                get_law("broken")
    finally:
        monkeypatch.undo()
        sys.modules.pop("no_such_module_anywhere", None)
        refresh_laws()
