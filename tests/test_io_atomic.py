"""Atomic writes: the final name appears only with complete content; failures leave no trace."""

from __future__ import annotations

import os
import stat

import h5py
import numpy as np
import pytest
from granfab_dem.atomic import (
    atomic_h5,
    atomic_open,
    atomic_path,
    atomic_write_text,
    remove_stale_temporaries,
    save_figure,
    temporary_name,
)
from granfab_dem.errors import InputError


def test_success_renames_and_leaves_no_temporary(tmp_path):
    final = tmp_path / "card.toml"
    atomic_write_text(final, "a = 1\n")
    assert final.read_text() == "a = 1\n"
    assert [p.name for p in tmp_path.iterdir()] == ["card.toml"]


@pytest.mark.parametrize("exc", [RuntimeError("boom"), KeyboardInterrupt()])
def test_failure_keeps_old_file_and_removes_temporary(tmp_path, exc):
    final = tmp_path / "card.toml"
    final.write_text("old\n")
    with pytest.raises(type(exc)):
        with atomic_open(final, "w") as fh:
            fh.write("new, half written")
            raise exc
    assert final.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["card.toml"]


def test_failure_without_old_file_leaves_nothing(tmp_path):
    final = tmp_path / "fig.png"
    with pytest.raises(ValueError):
        with atomic_path(final) as tmp:
            tmp.write_bytes(b"\x89PNG partial")
            raise ValueError("plot failed")
    assert list(tmp_path.iterdir()) == []


def test_temporary_is_hidden_in_same_folder(tmp_path):
    final = tmp_path / "run.h5"
    with atomic_path(final) as tmp:
        assert tmp.parent == tmp_path
        assert tmp.name.startswith(".run.h5.") and tmp.name.endswith(".tmp")
        assert not final.exists()
        tmp.write_text("x")
    assert final.read_text() == "x"


def test_atomic_h5(tmp_path):
    final = tmp_path / "drive.h5"
    with atomic_h5(final) as f:
        f.create_dataset("x", data=np.arange(3), track_times=False)
        assert not final.exists()
    with h5py.File(final, "r") as f:
        np.testing.assert_array_equal(f["x"][()], [0, 1, 2])


def test_exclusive_mode_and_bad_folder(tmp_path):
    final = tmp_path / "a.txt"
    final.write_text("keep")
    with pytest.raises(FileExistsError):
        with atomic_open(final, "x") as fh:
            fh.write("no")
    assert final.read_text() == "keep"
    with pytest.raises(InputError, match="folder does not exist"):
        atomic_write_text(tmp_path / "missing" / "a.txt", "x")
    with pytest.raises(InputError, match="is a folder"):
        atomic_write_text(tmp_path, "x")
    with pytest.raises(ValueError, match="mode"):
        with atomic_open(final, "r"):
            pass


def test_remove_stale_temporaries_only_touches_own_names(tmp_path):
    final = tmp_path / "run.h5"
    stale = [temporary_name(final), temporary_name(final)]
    other = temporary_name(tmp_path / "other.h5")
    final.write_text("done")
    removed = remove_stale_temporaries(final)
    assert sorted(removed) == sorted(stale)
    assert other.exists() and final.exists()


def test_final_file_mode_follows_umask(tmp_path):
    umask = os.umask(0o022)
    os.umask(umask)
    final = tmp_path / "card.toml"
    atomic_write_text(final, "a = 1\n")
    assert stat.S_IMODE(final.stat().st_mode) == 0o666 & ~umask


def test_save_figure_checks_the_suffix_and_writes_atomically(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure()
    fig.add_subplot().plot([0, 1], [1, 0])
    out = save_figure(fig, tmp_path / "f.png", dpi=50)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(InputError, match=r"unsupported figure format.*\.png") as info:
        save_figure(fig, tmp_path / "f.xyz")
    assert info.value.key == "--out"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.png"]
