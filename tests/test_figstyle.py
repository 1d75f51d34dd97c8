"""The project's figure style: PNG and PDF side by side, a title, one legend outside the data,
axis labels that define their quantity; and the fixes of compare.png and work_precision.png."""

import numpy as np
import pytest
from granfab_dem.figstyle import figure_legend, finish, panels, pyplot, twin_path

from granfab.compare.figstyle import axis_label
from granfab.compare.plots import plot_model_vs_dem
from granfab.errors import InputError


def _overlaps(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def _two_panel_figure():
    fig, axes = panels(2)
    x = np.linspace(0, 1, 20)
    for ax in axes:
        ax.plot(x, x, label="rising")
        ax.plot(x, 1 - x, label="falling")
    axes[1].plot(x, 0.5 + 0 * x, label="only right")
    return fig, axes


def test_finish_writes_png_and_pdf_with_the_title(tmp_path, monkeypatch):
    fig, axes = _two_panel_figure()
    seen = {}
    plt = pyplot()
    monkeypatch.setattr(plt, "close", lambda f: seen.setdefault("title", f._suptitle.get_text()))
    out = finish(fig, tmp_path / "fig.png", title="run.h5: a scene")
    assert out == tmp_path / "fig.png"
    assert (tmp_path / "fig.png").read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "fig.pdf").read_bytes()[:4] == b"%PDF"
    assert seen["title"] == "run.h5: a scene"
    assert not list(tmp_path.glob(".*.tmp"))
    assert twin_path(tmp_path / "f.pdf") == tmp_path / "f.png"
    assert twin_path(tmp_path / "f.svg") is None


def test_a_bad_suffix_is_an_input_error_and_writes_nothing(tmp_path):
    fig, _ = _two_panel_figure()
    with pytest.raises(InputError, match="--out"):
        finish(fig, tmp_path / "fig.xyz")
    assert list(tmp_path.iterdir()) == []


def test_one_figure_legend_serves_every_panel_and_covers_no_axes():
    fig, axes = _two_panel_figure()
    legend = figure_legend(fig, axes)
    assert [t.get_text() for t in legend.get_texts()] == ["rising", "falling", "only right"]
    assert all(ax.get_legend() is None for ax in axes)
    fig.canvas.draw()
    box = legend.get_window_extent()
    for ax in axes:
        assert not _overlaps(box, ax.get_window_extent())
    pyplot().close(fig)


def test_axis_labels_name_the_quantity_and_define_it():
    label = axis_label("Z")
    assert label.startswith("$Z$") and "coordination number" in label
    assert "[Pa]" in axis_label("p") and "mean stress" in axis_label("p")


def _series(eps, eta, Z, a_c, p=1e5):
    q = eta * p
    stress = np.stack([p + q, p - q, 0 * eps], axis=1)
    return {"strain": np.stack([eps, -0.3 * eps, 0 * eps], axis=1), "stress": stress,
            "Z": Z, "a_c": a_c}


@pytest.fixture
def compare_figure(tmp_path, monkeypatch):
    """plot_model_vs_dem with a DEM, a measured-stress drive (eta imposed), a far-off frozen
    baseline and a drive that stopped early; the figure is kept open for inspection."""
    kept = []
    monkeypatch.setattr(pyplot(), "close", kept.append)
    eps = np.linspace(0, 1e-3, 30)
    dem = _series(eps, 0.3 * eps / 1e-3, 4.0 - 0.2 * eps / 1e-3, 0.1 * eps / 1e-3)
    measured = _series(eps, 0.3 * eps / 1e-3, 4.0 - 0.25 * eps / 1e-3, 0.12 * eps / 1e-3)
    frozen = _series(eps, 40.0 * eps / 1e-3, 4.0 + 0 * eps, 0 * eps)
    short = _series(eps[:10], 0.3 * eps[:10] / 1e-3, 4.0 - 0.3 * eps[:10] / 1e-3, 0 * eps[:10])
    models = {"measured": measured, "frozen": frozen, "short": short}
    errors = {"measured": {"Z": {"0.0005": 0.25, "0.001": 0.25}, "eta": {"0.001": 0.0}}}
    plot_model_vs_dem(dem, models, tmp_path / "compare.png", title="run.h5: model against DEM",
                      imposed={"measured": ("eta",)}, errors=errors,
                      stopped={"short": "the law's limit"})
    assert (tmp_path / "compare.pdf").is_file()
    return kept[0], dem


def test_compare_y_range_follows_the_dem_not_a_far_off_baseline(compare_figure):
    fig, dem = compare_figure
    eta_ax = fig.axes[0]
    lo, hi = eta_ax.get_ylim()
    assert lo < 0.0 and 0.3 < hi < 1.0  # the DEM's 0 .. 0.3 with a margin; frozen reaches 40


def test_compare_draws_imposed_eta_grey_and_dashed_and_says_so(compare_figure):
    fig, _ = compare_figure
    eta_lines = {ln.get_label(): ln for ln in fig.axes[0].get_lines()}
    imposed = [ln for label, ln in eta_lines.items() if "imposed" in label]
    assert len(imposed) == 1 and imposed[0].get_linestyle() == "--"
    assert "measured" not in eta_lines  # no eta "prediction" drawn for the measured drive
    z_labels = [ln.get_label() for ln in fig.axes[1].get_lines()]
    assert "measured" in z_labels  # Z of that drive is a prediction


def test_compare_has_one_legend_the_errors_and_the_stopped_note(compare_figure):
    fig, _ = compare_figure
    assert len(fig.legends) == 1 and all(ax.get_legend() is None for ax in fig.axes)
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "short, stopped early (x)" in labels and "DEM" in labels
    notes = "\n".join(t.get_text() for t in fig.texts)
    assert "+25%" in notes and "eta imposed" in notes and "short: stopped" in notes
    assert fig._suptitle.get_text() == "run.h5: model against DEM"


def _synthetic_wp():
    from granfab.compare.work_precision import WorkPrecision

    wp = WorkPrecision(reference={"adaptive_difference": 1e-11})
    for n, e in ((2, 1e-2), (4, 1e-3), (8, 1e-4), (16, 1e-5)):
        wp.points.append({"method": "heun", "steps": n, "seconds": 1e-3 * n,
                          "seconds_min": 0.9e-3 * n, "seconds_max": 1.2e-3 * n,
                          "n_rhs": 2 * n, "n_rejected": 0, "error": e, "stiff": False})
    for r, e in ((1e-3, 3e-4), (1e-6, 2e-7)):
        wp.points.append({"method": "adaptive", "rtol": r, "seconds": 5e-3, "n_rhs": 40,
                          "seconds_min": 4e-3, "seconds_max": 6e-3, "n_rejected": 1,
                          "error": e, "stiff": False})
    return wp


def test_work_precision_points_are_labelled_and_the_cheapest_is_marked(tmp_path, monkeypatch):
    from granfab.compare.work_precision import cheapest, plot_work_precision

    kept = []
    monkeypatch.setattr(pyplot(), "close", kept.append)
    wp = _synthetic_wp()
    plot_work_precision(wp, tmp_path / "wp.png", title="t", tolerance=2e-4)
    fig = kept[0]
    assert (tmp_path / "wp.pdf").is_file()
    texts = {t.get_text() for t in fig.axes[0].texts}
    assert {"2", "4", "8", "16", "0.001", "1e-06"} <= texts  # steps and rtol by the points
    pick = cheapest(wp, 2e-4)
    assert (pick["method"], pick["rtol"]) == ("adaptive", 1e-6)  # 5 ms; heun needs 8 ms
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any(lb.startswith("cheapest within the tolerance: ") for lb in labels)
    assert "tolerance 0.0002" in labels
    assert "max over Z, a_c, η" in fig.axes[0].get_ylabel()
    ring = [ln for ln in fig.axes[0].get_lines() if ln.get_label().startswith("cheapest")]
    assert ring and ring[0].get_xdata()[0] == pick["seconds"]
    assert all(ax.get_legend() is None for ax in fig.axes)


def test_a_measured_stress_path_imposes_the_stress_and_the_run_control_does_not():
    from granfab_dem.loadpath import from_series

    from granfab.io import imposed_quantities

    strain = np.array([[0, 0, 0], [1e-4, -3e-5, 0], [2e-4, -6e-5, 0]])
    stress = np.array([[1e5, 1e5, 0], [1.1e5, 1e5, 0], [1.2e5, 1e5, 0]])
    assert "eta" in imposed_quantities(from_series(strain, stress, "measured"))
    assert imposed_quantities(from_series(strain, stress)) == ()


def test_a_narrow_log_axis_gets_a_few_plain_ticks_instead_of_crowded_minor_labels():
    from granfab_dem.figstyle import readable_log_ticks

    fig, (ax,) = panels(1)
    ax.loglog([3.0e-3, 3.7e-3], [1.0, 100.0])
    readable_log_ticks(ax)
    fig.canvas.draw()
    lo, hi = ax.get_xlim()
    shown = [t.get_text() for t in ax.get_xticklabels()
             if t.get_text() and lo <= t.get_position()[0] <= hi]
    assert 2 <= len(shown) <= 5 and all("10^" not in s for s in shown)
    assert not [t for t in ax.xaxis.get_minorticklabels() if t.get_text()]
    assert ax.yaxis.get_minor_locator().__class__.__name__ != "NullLocator"  # two decades: kept
    pyplot().close(fig)
