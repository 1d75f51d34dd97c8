"""Pictures of a run: force chains, contacts lost and gained between two strains, polar roses.

:func:`show_run` draws, from the snapshots of a run file nearest two axial strains ``A`` and
``B`` (``strain[:, 0]``, compression positive):

* left: the packing at ``B`` as disks in the periodic cell, force chains as centre-to-centre
  segments with width proportional to ``f_n / <f_n>``, contacts lost between the two snapshots
  (present at A, absent at B, drawn at B's positions) and contacts gained (absent at A, present
  at B) in two colours;
* right: polar histograms (mirrored to a full rose, they are pi-periodic) of the contacts at B
  and of the net losses (normal at A) and gains (normal at B) between the two snapshots, the
  ones drawn on the left; an outline adds the path counts, summed from the per-interval
  ``/hist/lost_dir`` and ``gained_dir`` rows (breaks and re-formations seen at output points).

Drawn in the project's figure style (:mod:`granfab_dem.figstyle`: a title naming the run, the
roses explained in words, PNG and PDF written side by side, each atomically). When a
snapshot lies far from the strain asked for (more than a tenth of ``|B - A|``) the returned
``warnings`` say so and name the strains of the snapshots the run has. The command line
(``granfab dem show``) is :mod:`granfab.cli.show`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from granfab_dem.errors import InputError

LOST_COLOUR = "#d62728"
GAINED_COLOUR = "#1f77b4"
CHAIN_COLOUR = "#222222"
#: what the roses show, in words (under them)
ROSE_NOTE = ("Roses: contacts per direction of the branch vector (mirrored: a direction\n"
             "and its opposite are one), x = axial (compressed), y = lateral.\n"
             "Losses and gains: the share of each bin (the bins sum to 1).\n"
             "net (bars): contacts at A missing at B, or at B missing at A;\n"
             "path (outline): every break or formation seen at the outputs\n"
             "between A and B, including ones undone later.")


def nearest_outputs(strain_axial, candidates, a: float, b: float) -> tuple[int, int]:
    """Output indices among ``candidates`` whose axial strain is nearest ``a`` and ``b``."""
    cand = np.asarray(sorted(candidates), dtype=np.int64)
    if cand.size < 2:
        raise InputError("the run file needs at least two snapshots to show changes",
                         key="snapshots", value=cand.tolist(),
                         allowed="a scene that keeps snapshots at two or more output points")
    e = np.asarray(strain_axial)[cand]
    ka = int(cand[np.argmin(np.abs(e - a))])
    kb = int(cand[np.argmin(np.abs(e - b))])
    if ka == kb:
        raise InputError("strains A and B select the same snapshot", key="--from/--to",
                         value=(a, b), allowed="strains nearer two different snapshots: "
                         + ", ".join(f"{x:.3g}" for x in e))
    return (ka, kb) if ka < kb else (kb, ka)


#: a snapshot farther than this fraction of |B - A| from the strain asked for is "distant"
SNAP_TOLERANCE = 0.1


def snap_warnings(asked: tuple[float, float], got: tuple[float, float], available) -> list[str]:
    """A warning per end (``--from``, ``--to``) whose snapshot's axial strain is distant from
    the one asked for (:data:`SNAP_TOLERANCE`), naming the strains of the snapshots there are."""
    span = abs(asked[1] - asked[0])
    listed = ", ".join(f"{x:.3g}" for x in available)
    out = []
    for flag, a, g in (("--from", asked[0], got[0]), ("--to", asked[1], got[1])):
        if abs(g - a) > SNAP_TOLERANCE * span:
            out.append(f"{flag} {a:g}: the nearest snapshot is at axial strain {g:.3g} "
                       f"(snapshots at {listed})")
    return out


def _keys(snap) -> np.ndarray:
    if "contact_keys" in snap:
        return np.asarray(snap["contact_keys"], dtype=np.int64)
    c = np.asarray(snap["contacts"], dtype=np.int64)
    n = int(np.asarray(snap["positions"]).shape[0])
    return c[:, 0] * n + c[:, 1]


def _segments(snap, pairs):
    """(M, 2, 2) centre-to-centre segments (minimum image from i) for wrapped drawing."""
    x = np.asarray(snap["positions"], dtype=float)
    H = np.asarray(snap["cell"], dtype=float)
    frac = x @ np.linalg.inv(H).T
    frac -= np.floor(frac)
    xw = frac @ H.T
    if len(pairs) == 0:
        return np.zeros((0, 2, 2)), xw
    i, j = pairs[:, 0], pairs[:, 1]
    s = frac[j] - frac[i]
    s -= np.round(s)
    start = xw[i]
    return np.stack([start, start + s @ H.T], axis=1), xw


def snapshot_changes(snap_a, snap_b):
    """Rows of A's contacts lost by B and rows of B's contacts gained since A (key diff)."""
    ka, kb = _keys(snap_a), _keys(snap_b)
    lost = np.flatnonzero(~np.isin(ka, kb))
    gained = np.flatnonzero(~np.isin(kb, ka))
    return lost, gained


def _rose(ax, edges, counts, colour, title):
    centres = 0.5 * (edges[:-1] + edges[1:])
    width = np.diff(edges)
    theta = np.concatenate([centres, centres + np.pi])
    c = np.concatenate([counts, counts])
    ax.bar(theta, c, width=np.concatenate([width, width]), color=colour, alpha=0.8,
           edgecolor="white", linewidth=0.5)
    ax.set_title(title, fontsize=9, pad=12)
    ax.set_xticks(np.deg2rad([0, 45, 90, 135, 180, 225, 270, 315]))
    ax.set_xticklabels(["x = axial", "", "y = lateral", "", "", "", "", ""], fontsize=7)
    from matplotlib.ticker import MaxNLocator

    ax.yaxis.set_major_locator(MaxNLocator(3))
    ax.set_rlabel_position(112.5)
    ax.tick_params(axis="y", labelsize=6, colors="0.2")


def _outline(ax, edges, counts, colour):
    """Step outline of a pi-periodic histogram on a polar axes (mirrored)."""
    th = np.concatenate([edges, edges[1:] + np.pi])
    c = np.concatenate([counts, counts])
    ax.step(th, np.concatenate([c, c[:1]]), where="post", color=colour, lw=0.8, alpha=0.7)


def chain_width(xi, max_width: float = 3.0):
    """Line width [pt] of a force chain carrying ``xi = f_n / <f_n>`` (clipped to 0..4)."""
    return np.clip(xi, 0.0, 4.0) * (max_width / 4.0) + 0.15


def widest_chain(n_disks: int) -> float:
    """Width [pt] of the strongest chains: 3 up to about 1700 disks, thinner beyond (down to
    1.5) so that many chains do not hide the disks."""
    return 3.0 * float(np.clip(1.3 * np.sqrt(1000.0 / max(n_disks, 1)), 0.5, 1.0))


def draw_packing(ax, snap, lost_pairs, gained_pairs, *, max_width: float | None = None):
    """Disks, force chains (width ~ f_n/<f_n>, :func:`chain_width`; ``max_width`` default
    :func:`widest_chain`), lost and gained contacts on one axes."""
    from matplotlib.collections import EllipseCollection, LineCollection, PolyCollection
    from matplotlib.patches import Polygon

    H = np.asarray(snap["cell"], dtype=float)
    r = np.asarray(snap["radii"], dtype=float)
    pairs = np.asarray(snap.get("contacts", np.zeros((0, 2))), dtype=np.int64).reshape(-1, 2)
    seg, xw = _segments(snap, pairs)
    max_width = widest_chain(len(r)) if max_width is None else max_width
    corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1]]) @ H.T
    ax.add_collection(PolyCollection([corners], facecolor="none", edgecolor="0.4", lw=0.8))
    frame = Polygon(corners, closed=True, transform=ax.transData)  # bonds end at the cell
    disks = EllipseCollection(2 * r, 2 * r, np.zeros_like(r), offsets=xw,
                              offset_transform=ax.transData, units="xy",
                              facecolor="#e8e4d8", edgecolor="#9a9484", linewidth=0.2)
    ax.add_collection(disks)
    if "contact_forces" in snap and len(pairs):
        fn = np.asarray(snap["contact_forces"], dtype=float)[:, 0]
        mean = fn[fn > 0].mean() if np.any(fn > 0) else 1.0
        xi = np.clip(fn / mean, 0.0, 4.0)
        grey = np.clip(0.75 - 0.25 * xi, 0.0, 0.75)  # strong chains dark, weak ones light
        chains = LineCollection(seg, linewidths=chain_width(xi, max_width),
                                colors=np.stack([grey] * 3, axis=1), capstyle="round", zorder=2)
        ax.add_collection(chains)
        chains.set_clip_path(frame)
    # event lines thinner and translucent in large systems so that the disks stay visible
    dilute = float(np.sqrt(1000.0 / max(len(r), 1)))
    lw_event = float(np.clip(2.2 * dilute, 0.4, 2.2))
    alpha = float(np.clip(dilute, 0.45, 1.0))
    for p, colour in ((lost_pairs, LOST_COLOUR), (gained_pairs, GAINED_COLOUR)):
        if len(p):
            s, _ = _segments(snap, np.asarray(p, dtype=np.int64).reshape(-1, 2))
            events = LineCollection(s, linewidths=lw_event, colors=colour, alpha=alpha,
                                    zorder=3)
            ax.add_collection(events)
            events.set_clip_path(frame)
            if len(r) <= 2000:  # the end dots only where they stay apart
                ends = s.reshape(-1, 2)
                (dots,) = ax.plot(ends[:, 0], ends[:, 1], "o", ms=lw_event, color=colour,
                                  alpha=alpha, zorder=3)
                dots.set_clip_path(frame)
    pad = 0.03 * float(np.max(np.abs(corners)))
    ax.set_xlim(corners[:, 0].min() - pad, corners[:, 0].max() + pad)
    ax.set_ylim(corners[:, 1].min() - pad, corners[:, 1].max() + pad)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    for spine in ax.spines.values():
        spine.set_visible(False)


def show_run(run_path, a: float, b: float, out, *, dpi: int = 150) -> dict:
    """Draw the figure described in the module docstring; return what was drawn (for tests)."""
    from granfab_dem.figstyle import pyplot, save_side_by_side
    from granfab_dem.runreader import open_run

    plt = pyplot()
    with open_run(run_path) as run:
        strain = np.asarray(run.series("strain"))
        ka, kb = nearest_outputs(strain[:, 0], run.snapshot_indices, a, b)
        snapped = snap_warnings((a, b), (strain[ka, 0], strain[kb, 0]) if a <= b
                                else (strain[kb, 0], strain[ka, 0]),
                                strain[sorted(run.snapshot_indices), 0])
        snap_a, snap_b = run.snapshot(ka), run.snapshot(kb)
        edges = np.asarray(run.hist("theta_edges"))
        has_events = {"lost_dir", "gained_dir"} <= set(run.hist_names)
        lost_path = (np.asarray(run.hist("lost_dir"))[ka + 1: kb + 1].sum(axis=0)
                     if has_events else None)
        gained_path = (np.asarray(run.hist("gained_dir"))[ka + 1: kb + 1].sum(axis=0)
                       if has_events else None)
        contacts_dir = np.asarray(run.hist("contacts_dir"))[kb]
        Z = np.asarray(run.series("Z")) if "Z" in run.series_names else None
    lost, gained = snapshot_changes(snap_a, snap_b)
    lost_pairs = np.asarray(snap_a["contacts"])[lost]
    gained_pairs = np.asarray(snap_b["contacts"])[gained]

    from granfab_dem.directional import direction_counts
    from granfab_dem.micro import fold_angle

    def _dirs(snap, pairs):
        seg, _ = _segments(snap, pairs)
        d = seg[:, 1] - seg[:, 0]
        return direction_counts(fold_angle(d / np.hypot(d[:, 0], d[:, 1])[:, None]),
                                len(edges) - 1)

    # net A -> B, as drawn: losses by their normal at A, gains by their normal at B
    lost_dir = _dirs(snap_a, lost_pairs)
    gained_dir = _dirs(snap_b, gained_pairs)

    fig = plt.figure(figsize=(11.5, 8.0))
    grid = fig.add_gridspec(3, 2, width_ratios=[3.0, 1.0], hspace=0.5, wspace=0.02)
    ax = fig.add_subplot(grid[:, 0])
    draw_packing(ax, snap_b, lost_pairs, gained_pairs)
    ea, eb = strain[ka, 0], strain[kb, 0]
    title = f"outputs {ka} -> {kb}: axial strain {ea:.3g} -> {eb:.3g}"
    if Z is not None:
        title += f", Z {Z[ka]:.3f} -> {Z[kb]:.3f}"
    ax.set_title(title, fontsize=10)
    from matplotlib.lines import Line2D

    events = ax.legend(handles=[
        Line2D([], [], color=LOST_COLOUR, lw=2,
               label=f"lost from A to B ({len(lost)}): in contact at A, not at B"),
        Line2D([], [], color=GAINED_COLOUR, lw=2,
               label=f"gained from A to B ({len(gained)}): in contact at B, not at A"),
    ], loc="upper left", bbox_to_anchor=(0.0, -0.005), fontsize=8, frameon=False)
    ax.add_artist(events)
    widest = widest_chain(len(np.asarray(snap_b["radii"])))
    ax.legend(handles=[Line2D([], [], color=CHAIN_COLOUR, lw=float(chain_width(xi, widest)),
                              label=f"{xi:g} <f_n>") for xi in (0.5, 1, 2, 4)],
              loc="upper right", bbox_to_anchor=(1.0, -0.005), ncol=2, fontsize=8,
              frameon=False, title="force chains at B, width ~ normal force f_n:",
              title_fontsize=8)
    _rose(fig.add_subplot(grid[0, 1], projection="polar"), edges, contacts_dir, "0.45",
          f"contacts at B ({int(contacts_dir.sum())}), per bin")
    def _share(h):
        return h / h.sum() if h.sum() > 0 else h

    for row, net, path, colour, what in ((1, lost_dir, lost_path, LOST_COLOUR, "losses"),
                                         (2, gained_dir, gained_path, GAINED_COLOUR, "gains")):
        rax = fig.add_subplot(grid[row, 1], projection="polar")
        title = f"{what} from A to B: net {int(net.sum())}"
        if path is not None:
            title += f", path {int(path.sum())}"
            _outline(rax, edges, _share(path), colour)
        _rose(rax, edges, _share(net), colour, title)
    fig.text(0.74, 0.06, ROSE_NOTE, fontsize=7, va="top", ha="left", wrap=False)
    fig.suptitle(f"{Path(run_path).name}: contacts lost and gained from A (axial strain "
                 f"{ea:.3g}) to B ({eb:.3g})", fontsize=11)
    fig.canvas.draw()  # tick labels exist now: give the rose's radial ones a backing
    for rose in fig.axes[1:]:
        for t in rose.get_yticklabels():
            t.set_bbox({"facecolor": "white", "alpha": 0.75, "lw": 0, "pad": 0.6})
    try:
        save_side_by_side(fig, out, dpi=dpi)  # PNG and PDF; InputError for a bad suffix
    finally:
        plt.close(fig)
    return {"from": ka, "to": kb, "n_lost": int(len(lost)), "n_gained": int(len(gained)),
            "lost_dir": lost_dir, "gained_dir": gained_dir, "lost_path": lost_path,
            "gained_path": gained_path, "warnings": snapped}
