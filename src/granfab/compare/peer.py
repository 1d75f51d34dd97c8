"""A run held against another code's curve: column mapping, axis swap, strain measure.

A peer curve is a CSV file (a header line of column names, then numbers) with one row per
output of the other code. :func:`read_peer_curve` maps its columns onto the quantities of
:data:`QUANTITIES` (``--columns strain=eps_axial,Z=Z,q_over_p=q_over_p``), swapping x and y
when the other code loads along y (``swap_axes``: its ``sigma_xx`` is the run's ``sigma_yy``);
:func:`run_curve` reads the same quantities from a run file in the strain measure of the peer
(``engineering``: ``1 - L/L0``; ``log``: ``-ln(L/L0)``, compression positive);
:func:`compare_curves` interpolates the run at the peer's strains (linear, rows within the
run's strain range only) and gives the row-wise differences, their largest magnitude and rms,
also split at a strain (``split``: two codes follow one trajectory only for a while, so judge
row by row below it and by the rms above it).

Quantities: ``strain`` (axial, the run's xx), ``Z`` (all contacts), ``q_over_p``
(``(sigma_a - sigma_l) / (sigma_a + sigma_l)``, axial minus lateral, signed), ``sigma_xx``,
``sigma_yy`` (compression positive), ``eps_lateral``, ``eps_vol`` (area strain). A peer without
a ``q_over_p`` column but with both stresses gets it from them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from granfab.errors import InputError

QUANTITIES = ("strain", "Z", "q_over_p", "sigma_xx", "sigma_yy", "eps_lateral", "eps_vol")
COMPARED = ("Z", "q_over_p", "sigma_xx", "sigma_yy", "eps_lateral", "eps_vol")
DEFAULT_COLUMNS = {"strain": "eps_axial", "Z": "Z", "q_over_p": "q_over_p"}
STRAIN_MEASURES = ("engineering", "log")
SWAPPED = {"sigma_xx": "sigma_yy", "sigma_yy": "sigma_xx"}


def parse_columns(text: str | None) -> dict[str, str]:
    """``"strain=eps_axial,Z=Z"`` -> the mapping of quantities to peer columns it gives."""
    out: dict[str, str] = {}
    if not text:
        return out
    for item in text.split(","):
        name, sep, column = (part.strip() for part in item.partition("="))
        if not sep or not name or not column:
            raise InputError("expected QUANTITY=COLUMN pairs separated by commas",
                             key="--columns", value=item,
                             allowed="e.g. strain=eps_axial,Z=Z,q_over_p=q_over_p")
        if name not in QUANTITIES:
            raise InputError("unknown quantity", key="--columns", value=name,
                             allowed=", ".join(QUANTITIES))
        out[name] = column
    return out


def read_peer_curve(path: str | Path, columns: Mapping[str, str] | None = None,
                    swap_axes: bool = False) -> dict[str, np.ndarray]:
    """The peer's rows as quantities (module docstring); InputError for an unreadable file or
    an unknown column.

    ``columns`` maps quantities to column names; on top of :data:`DEFAULT_COLUMNS`, which are
    used where the file has them. A column named in ``columns`` must exist.
    """
    path = Path(path)
    explicit = dict(columns or {})
    try:
        with path.open(encoding="utf-8") as fh:
            header = [h.strip() for h in fh.readline().strip().split(",")]
            data = np.loadtxt(fh, delimiter=",", ndmin=2)
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise InputError(f"cannot read the peer curve ({type(exc).__name__}: "
                         f"{str(exc).splitlines()[0] if str(exc) else 'no detail'})",
                         key="PEER", value=str(path),
                         allowed="a CSV file: a header of column names, then rows of numbers"
                         ) from None
    if data.size == 0 or data.shape[1] != len(header):
        raise InputError("the rows do not match the header", key="PEER", value=str(path),
                         allowed=f"{len(header)} numbers a row ({', '.join(header)})")
    curve: dict[str, np.ndarray] = {}
    for name, column in {**DEFAULT_COLUMNS, **explicit}.items():
        if column not in header:
            if name not in explicit:
                continue  # a default the file does not have
            raise InputError("unknown column of the peer curve", key=f"--columns {name}",
                             value=column, allowed=", ".join(header), source=str(path))
        values = data[:, header.index(column)].astype(float)
        if not np.all(np.isfinite(values)):
            row = int(np.argmin(np.isfinite(values))) + 2  # line in the file (header = 1)
            raise InputError(f"not a finite number at line {row}", key=f"--columns {name}",
                             value=column, allowed="finite numbers", source=str(path))
        target = SWAPPED.get(name, name) if swap_axes else name
        curve[target] = values
    if "q_over_p" not in curve and "sigma_xx" in curve and "sigma_yy" in curve:
        sa, sl = curve["sigma_xx"], curve["sigma_yy"]
        curve["q_over_p"] = (sa - sl) / (sa + sl)
    if "strain" not in curve:
        raise InputError("the peer curve needs a strain column", key="--columns strain",
                         value=None, allowed=", ".join(header), source=str(path))
    return curve


def run_curve(path: str | Path, strain: str = "engineering") -> dict[str, np.ndarray]:
    """The quantities of a run file, strains in the measure ``strain`` (module docstring).

    A run file without the ``strain_engineering`` series (written before it existed) gets it
    from the logarithmic strain, ``1 - exp(-eps)``, exact for a rectangular cell.
    """
    from granfab_dem.runreader import open_run

    if strain not in STRAIN_MEASURES:
        raise InputError("unknown strain measure", key="--strain", value=strain,
                         allowed=", ".join(STRAIN_MEASURES))
    with open_run(path) as r:
        names = set(r.series_names)
        missing = {"strain", "Z", "stress"} - names
        if missing:
            raise InputError("the run file lacks series the comparison needs",
                             key="RUN", value=str(path), allowed=", ".join(sorted(missing)))
        log = np.asarray(r.series("strain"), dtype=float)
        stress = np.asarray(r.series("stress"), dtype=float)
        Z = np.asarray(r.series("Z"), dtype=float)
        if "strain_engineering" in names:
            eng = np.asarray(r.series("strain_engineering"), dtype=float)
            eng_vol = np.asarray(r.series("area_strain_engineering"), dtype=float)
        else:
            eng = -np.expm1(-log)
            eng_vol = -np.expm1(-(log[:, 0] + log[:, 1]))
    eps = eng if strain == "engineering" else log
    vol = eng_vol if strain == "engineering" else log[:, 0] + log[:, 1]
    sa, sl = stress[:, 0], stress[:, 1]
    return {"strain": eps[:, 0], "eps_lateral": eps[:, 1], "eps_vol": vol, "Z": Z,
            "sigma_xx": sa, "sigma_yy": sl, "q_over_p": (sa - sl) / (sa + sl)}


@dataclass(frozen=True)
class PeerComparison:
    """Row-wise differences run - peer at the peer's strains (``strain``), per quantity."""

    strain: np.ndarray
    run: dict[str, np.ndarray]
    peer: dict[str, np.ndarray]
    split: float | None

    @property
    def quantities(self) -> tuple[str, ...]:
        return tuple(self.run)

    def difference(self, name: str) -> np.ndarray:
        return self.run[name] - self.peer[name]

    def summary(self) -> dict:
        """Largest |difference| and rms per quantity: over every row, and below/above
        ``split`` when given (JSON-ready)."""
        def stats(mask):
            out = {}
            for name in self.quantities:
                d = self.difference(name)[mask]
                out[name] = ({"max_abs": float(np.max(np.abs(d))),
                              "rms": float(np.sqrt(np.mean(d**2))), "rows": int(d.size)}
                             if d.size else {"max_abs": None, "rms": None, "rows": 0})
            return out

        every = np.ones(self.strain.size, dtype=bool)
        result = {"rows": int(self.strain.size), "strain_max": float(self.strain.max()),
                  "all": stats(every)}
        if self.split is not None:
            result["split"] = self.split
            result["below"] = stats(self.strain <= self.split)
            result["above"] = stats(self.strain > self.split)
        return result

    def rows(self) -> list[dict]:
        """One dict a compared row: the strain, and run, peer and difference per quantity."""
        out = []
        for k, e in enumerate(self.strain):
            row = {"strain": float(e)}
            for name in self.quantities:
                row[name] = {"run": float(self.run[name][k]), "peer": float(self.peer[name][k]),
                             "diff": float(self.run[name][k] - self.peer[name][k])}
            out.append(row)
        return out


def compare_curves(run: Mapping[str, np.ndarray], peer: Mapping[str, np.ndarray],
                   quantities: Sequence[str] | None = None,
                   split: float | None = None) -> PeerComparison:
    """The run interpolated at the peer's strains within the run's range (module docstring).

    ``quantities``: those to compare (default: every one both curves have, of
    :data:`COMPARED`). InputError when none is common or no peer row lies in the run's range.
    """
    names = [q for q in (quantities or COMPARED) if q in peer and q in run]
    if quantities is not None:
        absent = [q for q in quantities if q not in names]
        if absent:
            raise InputError("quantity missing from the run or the peer curve",
                             key="--compare", value=",".join(absent),
                             allowed=", ".join(q for q in COMPARED if q in peer and q in run))
    if not names:
        raise InputError("the run and the peer curve share no compared quantity",
                         key="--columns", value=",".join(sorted(peer)),
                         allowed=", ".join(COMPARED))
    e_run = np.asarray(run["strain"], dtype=float)
    order = np.argsort(e_run, kind="stable")
    e_sorted = e_run[order]
    e_peer = np.asarray(peer["strain"], dtype=float)
    tol = 1e-9 * max(1.0, float(np.max(np.abs(e_sorted))))
    keep = (e_peer >= e_sorted[0] - tol) & (e_peer <= e_sorted[-1] + tol)
    if not np.any(keep):
        raise InputError("no peer row lies in the run's strain range", key="strain",
                         value=f"peer {e_peer.min():.4g}..{e_peer.max():.4g}",
                         allowed=f"the run's {e_sorted[0]:.4g}..{e_sorted[-1]:.4g} "
                         "(is --strain or --columns strain right?)")
    e = e_peer[keep]
    run_rows = {q: np.interp(e, e_sorted, np.asarray(run[q], dtype=float)[order]) for q in names}
    peer_rows = {q: np.asarray(peer[q], dtype=float)[keep] for q in names}
    if split is not None and not math.isfinite(split):
        raise InputError("not a finite strain", key="--split", value=split,
                         allowed="a finite number")
    return PeerComparison(e, run_rows, peer_rows, split)


def plot_peer(runs: Sequence[tuple[str, Mapping[str, np.ndarray]]],
              peer: Mapping[str, np.ndarray], quantities: Sequence[str], out: str | Path,
              peer_label: str = "peer", strain_label: str = "axial strain",
              title: str | None = None, log_strain: bool = False) -> Path:
    """One panel a quantity against the axial strain: each run as a line, the peer as
    markers; written atomically. ``log_strain``: a logarithmic strain axis (the rows at zero
    strain are left out of the picture), which shows the first 1e-3 as wide as the rest."""
    from granfab.compare.figstyle import axis_label, figure_legend, finish, panels
    from granfab.glossary import GLOSSARY

    fig, axes = panels(len(quantities), width=4.6, height=3.8)
    for ax, q in zip(axes, quantities, strict=True):
        shown = (lambda e: e > 0) if log_strain else (lambda e: np.isfinite(e))
        m = shown(np.asarray(peer["strain"]))
        ax.plot(peer["strain"][m], peer[q][m], "o", ms=3.5, mfc="none", color="k",
                label=peer_label)
        for label, curve in runs:
            m = shown(np.asarray(curve["strain"]))
            ax.plot(curve["strain"][m], curve[q][m], "-", lw=1.3, label=label)
        if log_strain:
            ax.set_xscale("log")
        ax.set_xlabel(strain_label)
        ax.set_ylabel(axis_label(q, width=36) if q in GLOSSARY
                      else q.replace("q_over_p", "q/p: stress ratio (deviator / mean stress)"))
        ax.grid(alpha=0.3)
    figure_legend(fig, axes)
    return finish(fig, out, title)
