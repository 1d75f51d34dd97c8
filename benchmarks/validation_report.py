"""The table and figures of docs/validation.md from a model_validation run.

    python benchmarks/model_validation.py --curves /tmp/v.npz > /tmp/v.json
    python benchmarks/validation_report.py /tmp/v.json /tmp/v.npz --figures docs

prints the markdown table (per held-out scene, the error of each law at each strain beside the
bound and the DEM's seed-to-seed standard error) and draws ``validation-<quantity>.png``: for
every held-out scene the DEM mean with its standard-error band and the model lines.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

LABELS = {"dZ": "ΔZ (change of the coordination number)",
          "da_c": "Δa_c (change of the fabric anisotropy)",
          "eta": "η = q/p (stress ratio)", "eps_v": "ε_v (volumetric strain, compression +)"}
STYLE = {"loss_gain_cs": ("-", "loss_gain_cs"), "loss_gain_2nd": ("--", "loss_gain_2nd"),
         "frozen": (":", "frozen")}


def _fmt(x: float) -> str:
    if x is None or not math.isfinite(x):
        return "—"
    return f"{x:+.3f}" if abs(x) >= 1e-3 else f"{x:+.1e}"


def table(line: dict) -> str:
    strains = line["strains"]
    head = ("| scene | quantity | " + " | ".join(f"ε_a = {e:g}" for e in strains)
            + " |\n|---|---|" + "---|" * len(strains))
    rows = [head]
    for sc in line["scenes"]:
        for q in line["quantities"]:
            cells = []
            for k in range(len(strains)):
                e = sc["errors"]["loss_gain_cs"][q][k]
                b = sc["bounds"][q][k]
                se = sc["dem_se"][q][k]
                mark = "✓" if (e is not None and math.isfinite(e) and abs(e) <= b) else "✗"
                others = " / ".join(_fmt(sc["errors"][law][q][k]) for law in
                                    ("loss_gain_2nd", "frozen") if law in sc["errors"])
                cells.append(f"{_fmt(e)} {mark} (±{b:.2g}; se {_fmt(se)}"
                             + (f"; {others}" if others else "") + ")")
            rows.append(f"| {sc['name']} | {q} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def figures(line: dict, curves: dict, out: Path) -> list[Path]:
    from granfab.compare.figstyle import figure_legend, finish, pyplot

    plt = pyplot()
    grid = curves["grid"]
    names = [sc["name"] for sc in line["scenes"]]
    ncol = 4
    nrow = max(1, math.ceil(len(names) / ncol))
    written = []
    for q in line["quantities"]:
        fig, axes = plt.subplots(nrow, ncol, figsize=(3.2 * ncol, 2.4 * nrow), squeeze=False,
                                 sharex=True, layout="constrained")
        for ax, name in zip(axes.flat, names):
            dem = curves.get(f"{name}/dem_{q}")
            if dem is None:
                continue
            mean = np.nanmean(dem, axis=0)
            se = (np.nanstd(dem, axis=0, ddof=1) / math.sqrt(dem.shape[0])
                  if dem.shape[0] > 1 else np.zeros_like(mean))
            ax.fill_between(grid, mean - se, mean + se, color="0.75", lw=0)
            ax.plot(grid, mean, "o", ms=2, color="k")
            for law, (ls, _) in STYLE.items():
                m = curves.get(f"{name}/{law}_{q}")
                if m is not None:
                    ax.plot(grid, np.nanmean(m, axis=0), ls, lw=1.2)
            ax.set_xscale("log")
            ax.set_title(name, fontsize=8)
            ax.tick_params(labelsize=7)
        for ax in axes.flat[len(names):]:
            ax.set_visible(False)
        handles = [plt.Line2D([], [], color="k", marker="o", ls="", ms=3,
                              label="DEM mean of the seeds (band: ± standard error)")]
        handles += [plt.Line2D([], [], color=f"C{k}", ls=ls, label=lab)
                    for k, (ls, lab) in enumerate(STYLE.values())]
        figure_legend(fig, [], ncol=4, fontsize=8,
                      extra=[(h, h.get_label()) for h in handles])
        path = out / f"validation-{q}.png"
        finish(fig, path, f"{LABELS[q]} against axial strain ε_a: each scene predicted by a "
               "card calibrated without it", dpi=90)
        written.append(path)
    return written


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("json", help="the JSON line of benchmarks/model_validation.py")
    ap.add_argument("curves", nargs="?", help="its --curves .npz file")
    ap.add_argument("--figures", default=None, help="folder for validation-<quantity>.png")
    args = ap.parse_args()
    line = json.loads(Path(args.json).read_text().strip().splitlines()[-1])
    print(table(line))
    if args.curves and args.figures:
        with np.load(args.curves) as npz:
            curves = {k: npz[k] for k in npz.files}
        for p in figures(line, curves, Path(args.figures)):
            print(f"wrote {p}")


if __name__ == "__main__":
    main()
