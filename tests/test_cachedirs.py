"""granfab_dem.cachedirs: one rule for where compiled modules and kept preparations go."""

from __future__ import annotations

from pathlib import Path


def test_the_variable_names_the_parent_or_the_driver_folder_itself(tmp_path, monkeypatch):
    from granfab_dem.cachedirs import cache_folder

    monkeypatch.setenv("GRANFAB_KERNEL_DIR", str(tmp_path / "k"))
    assert cache_folder("dem") == tmp_path / "k" / "dem"
    assert cache_folder("driver", env_is_folder=True) == tmp_path / "k"
    assert (tmp_path / "k" / "dem").is_dir()


def test_without_the_variable_the_xdg_cache_is_used(tmp_path, monkeypatch):
    from granfab_dem.cachedirs import cache_folder

    monkeypatch.delenv("GRANFAB_KERNEL_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert cache_folder("prepared") == tmp_path / "granfab" / "prepared"


def test_a_folder_that_cannot_be_made_falls_back_to_the_temporary_one(tmp_path, monkeypatch):
    import tempfile

    from granfab_dem.cachedirs import cache_folder

    blocked = tmp_path / "a_file"
    blocked.write_text("in the way")
    monkeypatch.setenv("GRANFAB_KERNEL_DIR", str(blocked))
    folder = cache_folder("dem")
    assert folder.parent == Path(tempfile.gettempdir()) and folder.name.startswith("granfab-dem-")
    assert folder.is_dir()
