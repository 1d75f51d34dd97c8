"""MicroRecorder through a run file: identities read back, histogram layout, `dem show`."""

from __future__ import annotations

import argparse

import numpy as np
import pytest
from _micro_synthetic import write_synthetic_run
from granfab_dem.errors import InputError
from granfab_dem.recorder import HIST_NAMES, SERIES_NAMES
from granfab_dem.runreader import open_run


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    return write_synthetic_run(tmp_path_factory.mktemp("micro") / "syn.h5", n=500, steps=9)


def test_run_file_identities(run_file):
    with open_run(run_file) as r:
        assert set(SERIES_NAMES) <= set(r.series_names)
        assert set(HIST_NAMES) <= set(r.hist_names)
        Z, F = r.series("Z"), r.series("fabric")
        n_p = 500
        phi = (Z[:, None] / 2) * F
        parts = sum(r.series(k) for k in ("fabric_e", "fabric_p", "fabric_d_gain",
                                          "fabric_d_loss"))
        assert np.max(np.abs(parts - (phi - phi[0]))) < 1e-12
        nc = r.series("n_contacts")
        assert np.array_equal(nc - nc[0], r.series("n_gained") - r.series("n_lost"))
        assert np.allclose(Z, 2.0 * nc / n_p)
        B = len(r.hist("theta_edges")) - 1
        for k in ("contacts_dir", "gained_dir", "lost_dir", "neighbours_dir", "dfn_mean_dir"):
            assert r.hist(k).shape == (9, B)
        assert np.array_equal(r.hist("contacts_dir").sum(axis=1), nc)
        lost = r.hist("lost_dir")
        assert lost[0].sum() == 0 and lost[1:].sum() > 0
        # every path loss is in the histogram of its interval (taken-back ones included)
        assert lost.sum() == r.series("n_lost_path")[-1] + r.series("n_chatter")[-1]
        assert np.array_equal(r.hist("lost_dir_net").sum(axis=1), r.series("n_lost"))
        for sfx in ("", "_path"):
            parts = sum(r.series(f"fabric_{m}{sfx}") for m in ("e", "p", "d_gain", "d_loss"))
            assert np.max(np.abs(parts - (phi - phi[0]))) < 1e-12
        assert r.hist("force_pdf").shape[1] == len(r.hist("force_edges")) - 1
        assert np.all(np.isfinite(r.series("force_p0")))


def test_show_cli_writes_a_picture(run_file, tmp_path):
    from granfab.cli.show import register_show

    parser = argparse.ArgumentParser()
    dem_sub = parser.add_subparsers()
    register_show(dem_sub)
    out = tmp_path / "fig.png"
    args = parser.parse_args(["show", str(run_file), "--from", "0", "--to", "0.016", "-o",
                              str(out)])
    assert args.func(args) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    from granfab_dem.show import show_run

    info = show_run(run_file, 0.0, 0.016, tmp_path / "b.png")
    assert (info["from"], info["to"]) == (0, 8)
    with open_run(run_file) as r:
        assert np.array_equal(info["lost_path"], r.hist("lost_dir")[1:9].sum(axis=0))
        # net A -> B with A = output 0 is what the recorder's net rose says at B
        assert np.array_equal(info["lost_dir"], r.hist("lost_dir_net")[8])
        assert np.array_equal(info["gained_dir"], r.hist("gained_dir_net")[8])
    with pytest.raises(InputError):
        show_run(run_file, 0.0, 0.0001, tmp_path / "c.png")


def test_show_labels_the_axial_direction_scales_the_forces_and_clips_bonds(run_file, tmp_path,
                                                                           monkeypatch):
    """dem show: the roses say which direction is axial, the legend gives a force scale, the
    bonds are clipped to the cell, and a PDF is written beside the PNG."""
    from granfab_dem.figstyle import pyplot
    from granfab_dem.show import ROSE_NOTE, show_run
    from matplotlib.collections import LineCollection

    kept = []
    monkeypatch.setattr(pyplot(), "close", kept.append)
    show_run(run_file, 0.0, 0.016, tmp_path / "s.png")
    assert (tmp_path / "s.pdf").read_bytes()[:4] == b"%PDF"
    fig = kept[0]
    packing, *roses = fig.axes
    assert len(roses) == 3
    for rose in roses:
        assert "x = axial" in [t.get_text() for t in rose.get_xticklabels()]
        assert all(t.get_bbox_patch() is not None for t in rose.get_yticklabels())
    bonds = [c for c in packing.collections if isinstance(c, LineCollection)]
    assert bonds and all(c.get_clip_path() is not None for c in bonds)
    scale = packing.get_legend()
    assert "normal force" in scale.get_title().get_text()
    widths = [h.get_linewidth() for h in scale.legend_handles]
    assert widths == sorted(widths) and widths[0] < widths[-1]
    assert ROSE_NOTE in [t.get_text() for t in fig.texts]
    assert fig._suptitle.get_text().startswith("syn.h5: contacts lost and gained")


def test_recorder_options_set_the_measurement_and_a_wrong_record_is_named():
    from _micro_synthetic import geometric_contact_set, random_packing
    from granfab_dem.recorder import MicroRecorder, RecorderOptions

    rng = np.random.Generator(np.random.PCG64(5))
    x, r, H = random_packing(rng, 200)
    cs = geometric_contact_set(x, r, H)
    default = MicroRecorder(r.size, r)
    custom = MicroRecorder(r.size, r, options=RecorderOptions(n_bins=12, g_max=0.3,
                                                              gap_edges=np.linspace(0, 0.2, 11)))
    _, hist = default.record(cs, x, H)
    _, hist12 = custom.record(cs, x, H)
    assert hist["contacts_dir"].shape == (18,) and hist12["contacts_dir"].shape == (12,)
    assert hist12["contacts_dir"].sum() == hist["contacts_dir"].sum() == cs.i.size
    assert custom.g_max == 0.3 and hist12["gap_pdf"].shape == (10,)
    with pytest.raises(InputError, match="options"):
        MicroRecorder(r.size, r, options={"n_bins": 12})
    with pytest.raises(AttributeError):  # frozen: a recorder's settings cannot drift
        RecorderOptions().n_bins = 4
