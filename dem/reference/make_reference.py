"""Make the bundled reference runs and the figure of docs/dem-reference.md.

Exact procedure (run from the repository root, on an otherwise idle core; minutes of CPU each)::

    NUMBA_NUM_THREADS=1 nice python dem/reference/make_reference.py            # both runs + figure
    NUMBA_NUM_THREADS=1 nice python dem/reference/make_reference.py --figure   # figure only

For each scene ``dem/reference/<name>.toml`` it runs ``granfab dem run <scene> -o <raw>.h5
--no-progress`` (the engine prepares the packing itself: random placement, isotropic compression
to p0 at the preparation friction, relaxation), prints the axial strains of the snapshots
(outputs 0 and 121: strain 0 and about 1.1e-3; output 166 lies beyond the last of the 165 output
points, which is why there are two), and repacks the file into ``dem/reference/<name>.h5`` with gzip
compression (level 9, shuffle filter) -- datasets and attributes unchanged except that the
final ``/checkpoint`` (restart state, 1.5 MB) is left out -- so ``granfab_dem.runreader.open_run``
reads it as the original. Then it draws
``docs/dem-reference.png`` (:func:`plot`) and ``docs/dem-reference-show.png`` (``granfab dem
show dem/reference/biaxial_dense.h5 --from 0 --to 1e-3``).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
NAMES = ("biaxial_dense", "biaxial_loose")
FIGURE = ROOT / "docs" / "dem-reference.png"
SHOW_FIGURE = ROOT / "docs" / "dem-reference-show.png"


def _copy_compressed(src: h5py.Group, dst: h5py.Group) -> None:
    for k, v in src.attrs.items():
        dst.attrs[k] = v
    for name, obj in src.items():
        if src.name == "/" and name == "checkpoint":
            continue  # 1.5 MB of restart state: not needed for reference data
        if isinstance(obj, h5py.Group):
            _copy_compressed(obj, dst.create_group(name))
            continue
        data = obj[()]
        kw = {}
        if obj.shape and obj.size > 16:
            kw = dict(compression="gzip", compression_opts=9, shuffle=True, chunks=True)
            if obj.maxshape and obj.maxshape[0] is None:
                kw["maxshape"] = obj.maxshape
        ds = dst.create_dataset(name, data=data, track_times=False, **kw)
        for k, v in obj.attrs.items():
            ds.attrs[k] = v


def repack(raw: Path, out: Path) -> None:
    """Copy a run file with gzip compression (same datasets and attributes)."""
    tmp = out.with_suffix(".h5.tmp")
    with h5py.File(raw, "r") as src, h5py.File(tmp, "w", libver=("earliest", "v110")) as dst:
        _copy_compressed(src, dst)
    tmp.replace(out)


def check_snapshots(path: Path) -> None:
    from granfab_dem.runreader import open_run

    with open_run(path, require_complete=True) as r:
        eps = r.series("strain")[:, 0]
        got = [float(eps[k]) for k in r.snapshot_indices]
    print(f"{path.name}: snapshots at axial strains " + ", ".join(f"{e:.4g}" for e in got))


def make_run(name: str) -> None:
    scene = HERE / f"{name}.toml"
    raw = Path(tempfile.gettempdir()) / f"granfab_reference_{name}.h5"  # kept on failure
    t0 = time.time()
    cmd = [sys.executable, "-m", "granfab.cli.main", "dem", "run", str(scene), "-o", str(raw),
           "--no-progress"]
    print("$", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True)
    print(f"{name}: {time.time() - t0:.0f} s", flush=True)
    finish(raw, name)


def finish(raw: Path, name: str) -> None:
    """Report the snapshots, repack into dem/reference/<name>.h5, remove the raw file."""
    check_snapshots(raw)
    repack(raw, HERE / f"{name}.h5")
    raw.unlink()


def plot(out: Path = FIGURE) -> None:
    """Main curves of the reference runs against axial strain (log axis)."""
    from granfab_dem.figstyle import figure_legend, finish, pyplot
    from granfab_dem.runreader import open_run

    fig, axes = pyplot().subplots(2, 3, figsize=(13, 7), layout="constrained")
    style = {"biaxial_dense": ("#1f77b4", "dense (prepared at mu = 0)"),
             "biaxial_loose": ("#d62728", "loose (prepared at mu = 0.5)")}
    for name in NAMES:
        path = HERE / f"{name}.h5"
        if not path.exists():
            continue
        colour, label = style[name]
        with open_run(path) as r:
            s = {k: r.series(k) for k in r.series_names}
        e = s["strain"][:, 0]
        m = e > 0
        ev = s["strain"][:, 0] + s["strain"][:, 1]
        panels = [
            (axes[0, 0], s["q"] / s["p"], "eta = q / p"),
            (axes[0, 1], -ev, "volumetric strain -eps_v (dilation +)"),
            (axes[0, 2], s["Z"], "Z (solid) and Z_m (dashed)"),
            (axes[1, 0], s["a_c"], "a_c (solid), a_n (dashed), a_t (dotted)"),
            (axes[1, 1], s["n_lost"], "net losses (solid), gains (dashed) since 0;\n"
             "path losses (dotted)"),
            (axes[1, 2], s["sliding_fraction"], "sliding fraction (solid), P(0) (dashed)"),
        ]
        for ax, y, title in panels:
            ax.plot(e[m], y[m], color=colour, label=label)
            ax.set_title(title, fontsize=10)
        axes[0, 2].plot(e[m], s["Z_m"][m], "--", color=colour)
        axes[1, 0].plot(e[m], s["a_n"][m], "--", color=colour)
        axes[1, 0].plot(e[m], s["a_t"][m], ":", color=colour)
        axes[1, 1].plot(e[m], s["n_gained"][m], "--", color=colour)
        axes[1, 1].plot(e[m], s["n_lost_path"][m], ":", color=colour, lw=0.8)
        axes[1, 2].plot(e[m], s["force_p0"][m], "--", color=colour, lw=0.8)
    for ax in axes.flat:
        ax.set_xscale("log")
        ax.set_xlabel("axial strain eps_xx")
        ax.grid(alpha=0.3)
    figure_legend(fig, list(axes.flat), fontsize=9)
    out.parent.mkdir(parents=True, exist_ok=True)
    finish(fig, out, "the two bundled reference runs (N = 4000, drained biaxial, mu = 0.5)",
           dpi=110)
    print(f"wrote {out}")
    dense = HERE / "biaxial_dense.h5"
    if dense.exists():
        from granfab_dem.show import show_run

        show_run(dense, 0.0, 1e-3, SHOW_FIGURE, dpi=85)
        print(f"wrote {SHOW_FIGURE}")


def table(strains=(0.0, 1e-4, 2e-4, 1e-3, 2e-3, 1e-2)) -> str:
    """Markdown table of the main quantities of both runs at a few axial strains."""
    from granfab_dem.runreader import open_run

    rows = ["| run | eps_xx | eta | eps_v | Z | Z_m | a_c | a_n | a_t | omega_n | P(0) [95 %] "
            "| net lost / gained | path lost / gained | sliding |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name in NAMES:
        path = HERE / f"{name}.h5"
        if not path.exists():
            continue
        with open_run(path) as r:
            s = {k: r.series(k) for k in r.series_names}
        e = s["strain"][:, 0]
        for want in strains:
            k = int(np.argmin(np.abs(e - want)))
            rows.append(
                f"| {name.split('_')[1]} | {e[k]:.2g} | {s['q'][k] / s['p'][k]:.3f} "
                f"| {s['strain'][k, 0] + s['strain'][k, 1]:.2e} | {s['Z'][k]:.3f} "
                f"| {s['Z_m'][k]:.3f} | {s['a_c'][k]:.3f} | {s['a_n'][k]:.3f} "
                f"| {s['a_t'][k]:.3f} | {s['omega_n'][k]:.2f} | {s['force_p0'][k]:.2f} "
                f"[{s['force_p0_lo'][k]:.2f}, {s['force_p0_hi'][k]:.2f}] "
                f"| {s['n_lost'][k]} / {s['n_gained'][k]} "
                f"| {s['n_lost_path'][k]} / {s['n_gained_path'][k]} "
                f"| {s['sliding_fraction'][k]:.3f} |")
    return "\n".join(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description="make the bundled reference runs")
    ap.add_argument("--figure", action="store_true", help="only redraw the figure")
    ap.add_argument("--table", action="store_true", help="only print the table of docs")
    ap.add_argument("--only", choices=NAMES, help="make only this run")
    ap.add_argument("--finish", metavar="RAW.h5", help="only repack this finished raw run "
                    "(with --only NAME)")
    args = ap.parse_args()
    if args.table:
        print(table())
        return
    if args.finish:
        finish(Path(args.finish), args.only)
    elif not args.figure:
        for name in NAMES if args.only is None else (args.only,):
            make_run(name)
    plot()
    for name in NAMES:
        p = HERE / f"{name}.h5"
        if p.exists():
            print(f"{p.relative_to(ROOT)}: {p.stat().st_size / 1e6:.2f} MB")


if __name__ == "__main__":
    main()
