"""K DEM samples of one scene, and the ensemble file that holds their series side by side.

Sample ``k`` (k = 0 .. K-1) is the scene run with seed ``seed0 + k`` (``seed0`` the scene's seed
or the one given): its own random packing, preparation and loading, exactly what
``granfab dem run SCENE --seed seed0+k`` does, written to its own run file
``OUT.samples/sample_<seed>.h5``. Samples run one after the other in this process or, given the
address of a dask.distributed scheduler (the optional extra ``granfab[dask]``), as tasks on that
cluster; a task gets the scene's text, so the workers need only share the samples folder (and
any file the scene itself names).

The samples of one scene share their output strain points (docs/dem.md §4: outputs are placed on the
loading path, not in time), so their series are stacked row by row; a sample that ended early
(a stop event or a numerical failure, kept as its status) is padded with NaN. Why an ensemble:
a packing of a few hundred disks is one sample of a random material, and the loss and gain
statistics of one run carry its sampling noise; the spread over seeds says how much.

Ensemble file (``granfab.ensemble/1``, HDF5, written atomically)::

    /           attrs: schema, granfab_version, created, scene (text), source, seeds (K,),
                       statuses and messages (JSON lists), run_files (JSON list), n_samples
    /series/    <name> (K, N, ...) each float series every sample's run file has
    /mean/, /std/  <name> (N, ...) over the samples that reached the row (std with ddof = 1,
                NaN where fewer than two did)
    /count      (N,) how many samples reached each row
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from granfab_dem.atomic import atomic_h5, check_output_path
from granfab_dem.h5files import create_dataset, open_h5_checked

from granfab import __version__
from granfab.errors import InputError, UnstableError

SCHEMA_FAMILY = "granfab.ensemble"
SCHEMA_VERSION = 1
SCHEMA = f"{SCHEMA_FAMILY}/{SCHEMA_VERSION}"

__all__ = ["SCHEMA", "EnsembleFile", "complete_samples", "dem_band", "is_ensemble_file",
           "read_ensemble", "run_ensemble", "run_sample", "samples_folder", "spread_text"]


def samples_folder(out: str | Path) -> Path:
    """Where the samples' run files go: ``OUT.samples/`` beside the ensemble file."""
    out = Path(out)
    return out.with_name(out.stem + ".samples")


def run_sample(scene_text: str, source: str, base: str | None, seed: int,
               run_file: str, resume: bool = False) -> tuple[str, str]:
    """Run one sample to ``run_file``; returns (run status, message).

    A top-level function of plain arguments, so a dask worker can run it. A numerical failure
    ends this sample only: its run file stays valid with status "unstable". With ``resume`` a
    sample interrupted after a checkpoint continues from it. SIGINT / SIGTERM in this process
    write a checkpoint and raise :class:`granfab_dem.interrupts.Interrupted`.
    """
    from granfab_dem.interrupts import StopRequest
    from granfab_dem.runfile import checkpoint_path
    from granfab_dem.runner import run_or_resume
    from granfab_dem.scene import parse_scene

    scene = parse_scene(scene_text, source=source, seed=seed,
                        base=Path(base) if base else None)
    try:
        with StopRequest() as stop:
            run_or_resume(scene, run_file, resume=resume and checkpoint_path(run_file).exists(),
                          stop=stop)
    except UnstableError as exc:
        return "unstable", str(exc)
    return "complete", ""


def _finished(run_file: Path, scene_text: str, seed: int) -> bool:
    """True if ``run_file`` is a complete run of this scene text and seed (``--resume``)."""
    from granfab_dem.runfile import RunStatus, open_run

    if not run_file.exists():
        return False
    try:
        with open_run(run_file) as r:
            return (r.status is RunStatus.COMPLETE and r.scene_text == scene_text
                    and r.seed == seed)
    except InputError:  # unreadable or foreign: run it again
        return False


def _check_samples(samples: Any) -> int:
    if isinstance(samples, bool) or not isinstance(samples, int | np.integer) or samples < 1:
        raise InputError("bad number of samples", key="--samples", value=samples,
                         allowed="an integer >= 1")
    return int(samples)


def _dask(scheduler: str):
    """(Client, as_completed) of dask.distributed, or an InputError naming the option."""
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise InputError("a scheduler needs dask.distributed", key="--scheduler",
                         value=scheduler,
                         allowed="no --scheduler, or pip install 'granfab[dask]'") from None
    return Client, as_completed


def _map(tasks: list[tuple], scheduler: str | None,
         done: Callable[[int, tuple[str, str]], None]) -> list[tuple[str, str]]:
    """Run :func:`run_sample` on every task, here or on the dask scheduler at ``scheduler``."""
    if scheduler is None:
        results = []
        for k, task in enumerate(tasks):
            results.append(run_sample(*task))
            done(k, results[-1])
        return results
    Client, as_completed = _dask(scheduler)
    with Client(scheduler) as client:
        futures = [client.submit(run_sample, *task, pure=False) for task in tasks]
        index = {f.key: k for k, f in enumerate(futures)}
        results: list[Any] = [None] * len(tasks)
        for fut in as_completed(futures):
            k = index[fut.key]
            results[k] = fut.result()
            done(k, results[k])
    return results


def _stack(run_files: list[Path]) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """(name -> (K, N, ...) series padded with NaN, (N,) count of samples per row).

    A sample without a run file (it failed in preparation, before loading began) has no rows.
    """
    from granfab_dem.runfile import open_run

    per_sample: list[dict[str, np.ndarray]] = []
    for f in run_files:
        if not f.exists():
            per_sample.append({})
            continue
        with open_run(f) as r:
            per_sample.append({n: np.asarray(r.series(n)) for n in r.series_names})
    present = [s for s in per_sample if s]
    names = sorted(set.intersection(*(set(s) for s in present))) if present else []
    names = [n for n in names if all(np.issubdtype(s[n].dtype, np.floating) for s in present)]
    rows = [len(next(iter(s.values()))) if s else 0 for s in per_sample]
    N = max(rows)
    stacked = {}
    for n in names:
        tail = present[0][n].shape[1:]
        a = np.full((len(per_sample), N) + tail, np.nan)
        for k, s in enumerate(per_sample):
            if s:
                a[k, :len(s[n])] = s[n]
        stacked[n] = a
    count = np.array([sum(r > i for r in rows) for i in range(N)], dtype=np.int64)
    return stacked, count


def _statistics(a: np.ndarray, count: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard deviation (ddof 1) over the samples that reached each row."""
    shape = (len(count),) + (1,) * (a.ndim - 2)
    c = count.reshape(shape).astype(float)
    reached = ~np.isnan(a)
    total = np.where(reached, a, 0.0).sum(axis=0)
    mean = np.where(c > 0, total / np.maximum(c, 1.0), np.nan)
    dev = np.where(reached, a - mean, 0.0)
    var = np.where(c > 1, (dev * dev).sum(axis=0) / np.maximum(c - 1.0, 1.0), np.nan)
    return mean, np.sqrt(var)


@dataclass(frozen=True)
class EnsembleFile:
    """An ensemble file read back: attributes, the stacked series and their statistics."""

    path: Path
    attrs: dict[str, Any]
    series: dict[str, np.ndarray]
    mean: dict[str, np.ndarray]
    std: dict[str, np.ndarray]
    count: np.ndarray

    @property
    def seeds(self) -> list[int]:
        return [int(s) for s in self.attrs["seeds"]]

    @property
    def statuses(self) -> list[str]:
        return json.loads(self.attrs["statuses"])


def run_ensemble(scene_path: str | Path, samples: int, out: str | Path, *,
                 seed: int | None = None, scheduler: str | None = None, resume: bool = False,
                 progress: Callable[[str], None] | None = None) -> EnsembleFile:
    """Run ``samples`` seeds of the scene at ``scene_path`` and write the ensemble file ``out``.

    Bad input (the scene, the number of samples, the output name) is an InputError before
    anything runs. With ``resume``, a sample whose run file is already a complete run of the
    same scene text and seed is kept, not run again, and one interrupted after a checkpoint
    continues from it (an interrupted ensemble continues).
    ``progress`` gets one line per finished sample.
    """
    from granfab_dem.scene import load_scene

    K = _check_samples(samples)
    out = Path(out)
    check_output_path(out)
    scene_path = Path(scene_path)
    scene = load_scene(scene_path, seed=seed)  # validates the scene and the seed
    if scheduler is not None:
        _dask(scheduler)  # before anything is written
    seeds = [scene.seed + k for k in range(K)]
    folder = samples_folder(out)
    folder.mkdir(parents=True, exist_ok=True)
    run_files = [folder / f"sample_{s}.h5" for s in seeds]
    kept = [resume and _finished(f, scene.text, s) for s, f in zip(seeds, run_files, strict=True)]
    todo = [k for k in range(K) if not kept[k]]
    tasks = [(scene.text, str(scene_path), str(scene_path.parent), seeds[k], str(run_files[k]),
              resume) for k in todo]

    def done(j: int, result: tuple[str, str]) -> None:
        k = todo[j]
        if progress is not None:
            progress(f"sample {k + 1}/{K} (seed {seeds[k]}): {result[0]}"
                     + (f": {result[1]}" if result[1] else ""))

    if progress is not None and K > len(todo):
        progress(f"{K - len(todo)} of {K} samples already complete, kept")
    results: list[tuple[str, str]] = [("complete", "")] * K
    for j, result in enumerate(_map(tasks, scheduler, done)):
        results[todo[j]] = result
    stacked, count = _stack(run_files)
    statuses = [r[0] for r in results]
    root = {
        "schema": SCHEMA, "granfab_version": __version__,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "scene": scene.text, "source": str(scene_path), "n_samples": K,
        "seeds": np.asarray(seeds, np.int64), "statuses": json.dumps(statuses),
        "messages": json.dumps([r[1] for r in results]),
        "run_files": json.dumps([str(f) for f in run_files]),
    }
    with atomic_h5(out) as f:
        for key in sorted(root):
            f.attrs[key] = root[key]
        groups = {g: f.create_group(g) for g in ("series", "mean", "std")}
        for name, a in stacked.items():
            mean, std = _statistics(a, count)
            create_dataset(groups["series"], name, a, extendable=False)
            create_dataset(groups["mean"], name, mean, extendable=False)
            create_dataset(groups["std"], name, std, extendable=False)
        create_dataset(f, "count", count, extendable=False)
    return read_ensemble(out)


def read_ensemble(path: str | Path) -> EnsembleFile:
    """Read an ensemble file (FileFormatError if it is foreign, truncated or newer)."""
    path = Path(path)
    with open_h5_checked(path, SCHEMA_FAMILY, SCHEMA_VERSION) as f:
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
        groups = {g: {n: np.asarray(d) for n, d in f[g].items()}
                  for g in ("series", "mean", "std")}
        count = np.asarray(f["count"])
    return EnsembleFile(path, attrs, groups["series"], groups["mean"], groups["std"], count)


def is_ensemble_file(path: str | Path) -> bool:
    """Whether ``path`` is an HDF5 file whose schema is an ensemble's."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            schema = f.attrs.get("schema", "")
    except OSError:
        return False
    schema = schema.decode() if isinstance(schema, bytes) else str(schema)
    return schema.startswith(SCHEMA_FAMILY + "/")


def complete_samples(path: str | Path) -> list[Path]:
    """The run files of an ensemble's complete samples (``OUT.samples/sample_<seed>.h5``
    beside the ensemble file, so the pair can be moved together). InputError if none is."""
    ens = read_ensemble(path)
    folder = samples_folder(path)
    files = [folder / f"sample_{seed}.h5" for seed, status in zip(ens.seeds, ens.statuses,
                                                                   strict=True)
             if status == "complete"]
    files = [f for f in files if f.is_file()]
    if not files:
        raise InputError("the ensemble has no complete sample on disk", key="ensemble",
                         value=str(path), allowed=f"complete run files in {folder}")
    return files


def dem_band(ens: EnsembleFile) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """(the mean series, their standard errors std / sqrt(count)) at the rows every sample
    reached, strains measured from the first row: a DEM curve and its band for a figure."""
    rows = np.flatnonzero(ens.count == len(ens.seeds))
    mean = {k: np.asarray(v)[rows] for k, v in ens.mean.items()}
    se = {k: np.asarray(v)[rows] / np.sqrt(len(ens.seeds)) for k, v in ens.std.items()}
    if "strain" in mean:
        mean["strain"] = mean["strain"] - mean["strain"][0]
    return mean, se


def spread_text(mean: float, std: float, n: int, digits: int = 4) -> str:
    """``"2.951 (sd 0.025, se 0.011; 6 samples)"``: the mean, the samples' standard deviation
    (ddof = 1) and the standard error of the mean, both named."""
    if n < 2 or not np.isfinite(std):
        return f"{mean:.{digits}g} (1 sample: no spread)"
    return (f"{mean:.{digits}g} (sd {std:.2g}, se {std / np.sqrt(n):.2g}; {n} samples)")
