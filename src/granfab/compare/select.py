"""Model no more than a scene needs: the cheapest validated law, then the cheapest integrator.

The evidence is a leave-one-scene-out validation (``benchmarks/model_validation.py``): for each
scene of a reference family (density, friction mu, stiffness number kappa = k_n/p0), each law's
error against the DEM mean of the scene's seeds at a few axial strains, the seed-to-seed
standard error beside it, and what a drive of each law cost. :func:`select_model` takes the
family scene nearest the asked one (same density; nearest mu, then nearest log10 kappa), and
walks the laws from the cheapest: the first whose error is within the tolerance for every
asked quantity, at every validated strain up to the asked one and the next validated strain
above it (the errors between two validation strains are not measured, so the bracket's larger
end is taken), is the answer. The errors are out of sample: the law was calibrated without that
scene. :func:`cheapest_integrator` then drives the chosen card along a run and returns the
cheapest integrator setting whose error against a tight reference stays below a tenth of the
tolerance (negligible beside the model error).

Quantities (all dimensionless, absolute errors): ``dZ`` (change of the coordination number),
``da_c`` (change of the contact-normal anisotropy), ``eta`` (q/p), ``eps_v`` (volumetric strain,
compression positive).
"""

from __future__ import annotations

import json
import math
import statistics
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from granfab.errors import InputError, UnstableError

QUANTITIES = ("dZ", "da_c", "eta", "eps_v")
ALIASES = {"Z": "dZ", "dZ": "dZ", "a_c": "da_c", "da_c": "da_c", "eta": "eta",
           "eps_v": "eps_v"}
#: share of the tolerance an integrator may spend on its own error
INTEGRATION_SHARE = 0.1
#: the integrator settings tried, cheapest first (method, keyword, value)
INTEGRATOR_SETTINGS = (("rk4", "steps", 1), ("rk4", "steps", 2), ("rk4", "steps", 4),
                       ("adaptive", "rtol", 1e-3), ("adaptive", "rtol", 1e-5),
                       ("rk4", "steps", 16))


@dataclass(frozen=True)
class SceneKey:
    """What places a scene in the family: ``dense`` (prepared without friction) or ``loose``,
    the loading friction and the stiffness number."""

    density: str
    mu: float
    kappa: float

    @property
    def text(self) -> str:
        return f"{self.density}, mu = {self.mu:g}, kappa = {self.kappa:.3g}"


def quantities_from(text: str | Sequence[str]) -> tuple[str, ...]:
    """``"Z,a_c"`` -> ``("dZ", "da_c")``; an unknown name is an InputError."""
    names = [n.strip() for n in (text.split(",") if isinstance(text, str) else text)]
    out = []
    for n in names:
        if n not in ALIASES:
            raise InputError("unknown quantity", key="--quantities", value=n,
                             allowed="Z, a_c, eta, eps_v (or dZ, da_c)")
        out.append(ALIASES[n])
    if not out:
        raise InputError("name at least one quantity", key="--quantities", value=text,
                         allowed="Z, a_c, eta, eps_v")
    return tuple(dict.fromkeys(out))


def key_of_scene_text(text: str, source: str) -> SceneKey:
    """The :class:`SceneKey` of a scene's TOML text (kappa from ``contact.kappa`` or
    ``contact.kn / prepare.pressure``)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not a scene: {exc}", key="scene", value=source,
                         allowed="a scene TOML or a run file") from None
    contact, prepare = data.get("contact", {}), data.get("prepare", {})
    p0 = float(prepare.get("pressure", 1.0e5))
    if "kappa" in contact:
        kappa = float(contact["kappa"])
    elif "kn" in contact:
        kappa = float(contact["kn"]) / p0
    else:
        raise InputError("the scene gives neither contact.kappa nor contact.kn", key="scene",
                         value=source, allowed="a scene with a contact stiffness")
    density = "dense" if float(prepare.get("mu", 0.0)) == 0.0 else "loose"
    return SceneKey(density, float(contact.get("mu", 0.5)), kappa)


def scene_text(path: str | Path) -> str:
    """The scene TOML text of a scene file, or the one a DEM run file stores (InputError if
    the file is missing or is an HDF5 file that is not a run)."""
    from granfab_dem.runfile import open_run

    from granfab.driver.paths import is_hdf5

    p = Path(path)
    if not p.is_file():
        raise InputError("no such file", key="scene", value=str(path),
                         allowed="a scene TOML or a run file")
    if is_hdf5(p):
        with open_run(p) as run:
            return run.scene_text
    return p.read_text()


def key_of(path: str | Path) -> SceneKey:
    """The :class:`SceneKey` of a scene TOML or of a run file (its stored scene text)."""
    return key_of_scene_text(scene_text(path), str(path))


def load_evidence(path: str | Path) -> dict[str, Any]:
    """A model-validation JSON line (``benchmarks/model_validation.py``), checked."""
    try:
        lines = [ln for ln in Path(path).read_text().splitlines() if ln.strip()]
        data = json.loads(lines[-1])
    except (OSError, IndexError, json.JSONDecodeError) as exc:
        raise InputError(f"cannot read the evidence: {exc}", key="--evidence", value=str(path),
                         allowed="the JSON line of benchmarks/model_validation.py") from None
    if data.get("benchmark") != "model_validation" or not data.get("scenes"):
        raise InputError("not a model-validation result", key="--evidence", value=str(path),
                         allowed="the JSON line of benchmarks/model_validation.py")
    return data


def _scene_key(scene: dict[str, Any]) -> SceneKey:
    density, mu, k = scene["name"].split("_")
    return SceneKey(density, float(mu[2:]), 10.0 ** float(k[3:]))


def nearest_scene(evidence: dict[str, Any], key: SceneKey) -> dict[str, Any]:
    """The validated scene nearest ``key``: same density, nearest mu, then nearest log10 kappa.
    A friction or stiffness outside the validated range is an InputError."""
    scenes = [s for s in evidence["scenes"] if not s["name"].startswith("outside:")
              and _scene_key(s).density == key.density]
    if not scenes:
        raise InputError("no validated scene of this density", key="density", value=key.density,
                         allowed="dense, loose")
    mus = [_scene_key(s).mu for s in scenes]
    kappas = [_scene_key(s).kappa for s in scenes]
    if not min(mus) - 1e-9 <= key.mu <= max(mus) + 1e-9:
        raise InputError("friction outside the validated range", key="mu", value=key.mu,
                         allowed=f"[{min(mus):g}, {max(mus):g}]")
    if not min(kappas) * (1 - 1e-9) <= key.kappa <= max(kappas) * (1 + 1e-9):
        raise InputError("stiffness number outside the validated range", key="kappa",
                         value=key.kappa, allowed=f"[{min(kappas):.3g}, {max(kappas):.3g}]")
    return min(scenes, key=lambda s: (abs(_scene_key(s).mu - key.mu),
                                      abs(math.log10(_scene_key(s).kappa / key.kappa))))


def strain_columns(strains: Sequence[float], strain: float) -> list[int]:
    """Columns of the validation strains that bound the errors up to ``strain``: every one
    below it and the first at or above it. A strain beyond the last is an InputError."""
    if not (math.isfinite(strain) and strain > 0):
        raise InputError("must be a positive axial strain", key="--strain", value=strain,
                         allowed=f"(0, {max(strains):g}]")
    if strain > max(strains) * (1 + 1e-9):
        raise InputError("beyond every validated strain", key="--strain", value=strain,
                         allowed=f"(0, {max(strains):g}]")
    top = min(k for k, s in enumerate(strains) if s >= strain * (1 - 1e-9))
    return list(range(top + 1))


def law_costs(evidence: dict[str, Any]) -> dict[str, float]:
    """Median drive time [s] per law over the validated scenes (a drive of one seed's run)."""
    seconds: dict[str, list[float]] = {}
    for s in evidence["scenes"]:
        for law, t in s.get("drive_seconds", {}).items():
            seconds.setdefault(law, []).append(float(t))
    return {law: statistics.median(v) for law, v in seconds.items()}


def select_model(evidence: dict[str, Any], key: SceneKey, strain: float, tolerance: float,
                 quantities: Sequence[str] = QUANTITIES) -> dict[str, Any]:
    """The cheapest validated law within ``tolerance`` to ``strain`` (module docstring), with
    every candidate's evidence. ``choice`` is None when no law meets the tolerance."""
    if not (math.isfinite(tolerance) and tolerance > 0):
        raise InputError("must be a positive number", key="--tolerance", value=tolerance,
                         allowed="> 0 (an absolute error of each quantity)")
    scene = nearest_scene(evidence, key)
    cols = strain_columns(evidence["strains"], strain)
    costs = law_costs(evidence)
    candidates = []
    for law in sorted(scene["errors"], key=lambda name: costs.get(name, math.inf)):
        per_q, ok = {}, True
        for q in quantities:
            errs = [scene["errors"][law][q][k] for k in cols]
            noise = [scene["dem_se"][q][k] for k in cols]
            finite = [abs(e) for e in errs if e is not None and math.isfinite(e)]
            worst = max(finite) if len(finite) == len(errs) else math.inf
            floor = max((n for n in noise if n is not None and math.isfinite(n)), default=None)
            per_q[q] = {"error": worst, "noise": floor, "within": worst <= tolerance}
            ok = ok and worst <= tolerance
        candidates.append({"law": law, "seconds": costs.get(law), "ok": ok, "quantities": per_q})
    choice = next((c for c in candidates if c["ok"]), None)
    noise = {q: max((c["quantities"][q]["noise"] or 0.0) for c in candidates)
             for q in quantities}
    below_noise = sorted(q for q in quantities if tolerance < 2.0 * noise[q])
    return {"scene": key.text, "evidence_scene": scene["name"],
            "strain": strain, "checked_strains": [evidence["strains"][k] for k in cols],
            "tolerance": tolerance, "quantities": list(quantities),
            "choice": None if choice is None else choice["law"],
            "candidates": candidates, "below_noise": below_noise,
            "out_of_sample": True}


def _changes(result) -> dict[str, float]:
    """dZ, da_c, eta and eps_v of a drive at its last row (the path ends at the asked strain)."""
    from granfab.compare.model_precision import changes_from_start

    return {q: float(v[-1]) for q, v in changes_from_start(result.series()).items() if q != "ea"}


def cheapest_integrator(card: Any, run_file: str | Path, strain: float, tolerance: float,
                        quantities: Sequence[str] = QUANTITIES,
                        settings: Sequence[tuple[str, str, float]] = INTEGRATOR_SETTINGS,
                        repeats: int = 3,
                        reference: tuple[str, str, float] = ("rk4", "steps", 64)
                        ) -> dict[str, Any]:
    """The cheapest of ``settings`` whose end values at ``strain`` along ``run_file``'s control
    are within ``INTEGRATION_SHARE * tolerance`` of a ``reference`` setting (RK4 with 64 steps
    per segment: four orders finer than one step), for every quantity; every tried setting with
    its error and median time."""
    from granfab.compare.work_precision import _timed
    from granfab.driver import drive
    from granfab.driver.card import for_run
    from granfab.driver.paths import resolve_path, until_axial_strain

    bound = INTEGRATION_SHARE * tolerance
    card = for_run(card, run_file)
    path = until_axial_strain(resolve_path(run_file), strain)
    method, knob, value = reference
    ref = _changes(drive(card, path, integrator=method, **{knob: value}))
    tried = []
    for method, knob, value in settings:
        try:
            result, seconds = _timed(
                lambda m=method, k=knob, v=value: drive(card, path, integrator=m, **{k: v}),
                repeats)
        except UnstableError as exc:
            tried.append({"method": method, knob: value, "ok": False, "reason": str(exc)})
            continue
        end = _changes(result)
        errors = {q: abs(end[q] - ref[q]) for q in quantities if q in ref}
        ok = all(e <= bound for e in errors.values())
        tried.append({"method": method, knob: value, "seconds": seconds,
                      "n_rhs": int(np.sum(result.counters.get("n_rhs", 0))), "errors": errors,
                      "ok": ok})
    good = [t for t in tried if t["ok"]]
    pick = min(good, key=lambda t: t["seconds"]) if good else None
    return {"bound": bound, "choice": pick, "tried": tried,
            "reference": {"method": method, knob: value}}


DEM_QUANTITIES = ("dZ", "da_c", "eta", "eps_v")


def _dem_changes(row: dict[str, Any]) -> dict[str, float]:
    return {"dZ": row["Z"] - row["Z0"], "da_c": row["a_c"] - row["a_c0"], "eta": row["eta"],
            "eps_v": row["eps_v"]}


def select_dem(scene: Any, strain: float, tolerance: float,
               quantities: Sequence[str] = DEM_QUANTITIES,
               safeties: Sequence[float] = (0.4, 0.3, 0.2, 0.1),
               inertials: Sequence[float] = (1e-3, 3e-4, 1e-4), sizes: Sequence[int] = (),
               progress=None) -> dict[str, Any]:
    """The cheapest DEM setting (time-step safety, inertial number, particle count; cost in
    particle-steps) whose changes to ``strain`` are within ``tolerance`` of the finest setting.

    The finest setting (smallest safety and inertial number, the scene's N) is run on the
    scene's seed and on the next seed: half their difference's size times sqrt(2) estimates one
    run's seed-to-seed scatter (the noise floor; a tolerance below twice it is flagged, since
    then no setting can be judged). Each knob is coarsened alone from the finest (same packing,
    so its error is resolution only; another N is another packing, so its error includes that
    scatter), the coarsest passing value of each knob is combined and the combination checked.
    The loading of every run ends at ``strain``.
    """
    from granfab_dem.resolution import resolution_sweep
    from granfab_dem.runner import initial_simulation
    from granfab_dem.scene import parse_scene

    if not (math.isfinite(tolerance) and tolerance > 0):
        raise InputError("must be a positive number", key="--tolerance", value=tolerance,
                         allowed="> 0 (an absolute error of each quantity)")
    if not (math.isfinite(strain) and 0 < strain <= scene.loading.axial_strain):
        raise InputError("must lie on the scene's loading", key="--strain", value=strain,
                         allowed=f"(0, {scene.loading.axial_strain:g}]")
    for name, values in (("--safety", safeties), ("--inertial", inertials)):
        if not values or any(not (0 < v < 1) for v in values):
            raise InputError("values must lie in (0, 1)", key=name, value=list(values),
                             allowed="e.g. 0.4,0.2,0.1")
    finest = {"engine.dt_safety": min(safeties), "loading.inertial_number": min(inertials),
              "loading.axial_strain": strain}
    tried: list[dict[str, Any]] = []

    shared = {scene.seed: initial_simulation(scene)[0].packing()}  # one preparation a seed

    def run(sc, setting):
        pk = shared.get(sc.seed) if sc.seed == scene.seed else None
        row = resolution_sweep(sc, [setting], check_strain=strain, packing=pk)[0]
        if progress is not None:
            progress(len(tried) + 1, None, "DEM selection")
        return row

    ref = run(scene, finest)
    other = run(parse_scene(scene.text, source=scene.source, seed=scene.seed + 1), finest)
    ref_c, other_c = _dem_changes(ref), _dem_changes(other)
    noise = {q: abs(ref_c[q] - other_c[q]) / math.sqrt(2.0) for q in quantities}

    def judge(setting, row) -> dict[str, Any]:
        errors = {q: abs(_dem_changes(row)[q] - ref_c[q]) for q in quantities}
        entry = {"setting": {k: v for k, v in setting.items() if k != "loading.axial_strain"},
                 "seconds": row["seconds"], "particle_steps": row["particle_steps"],
                 "errors": errors, "ok": all(e <= tolerance for e in errors.values()),
                 "same_packing": row["shared_packing"]}
        tried.append(entry)
        return entry

    coarsest = {}
    for key, values in (("engine.dt_safety", safeties), ("loading.inertial_number", inertials)):
        best = finest[key]
        for v in sorted(values, reverse=True):  # coarsest first: the first pass is the answer
            if v == finest[key]:
                break
            if judge({**finest, key: v}, run(scene, {**finest, key: v}))["ok"]:
                best = v
                break
        coarsest[key] = best
    for n in sorted(sizes):
        judge({**finest, "particles.n": int(n)}, run(scene, {**finest, "particles.n": int(n)}))
    combined = {**finest, **coarsest}
    passing_n = [t["setting"]["particles.n"] for t in tried
                 if t["ok"] and "particles.n" in t["setting"]]
    if passing_n:
        combined["particles.n"] = min(passing_n)
    choice = None
    shown = {k: v for k, v in combined.items() if k != "loading.axial_strain"}
    if combined != finest and not any(t["setting"] == shown for t in tried):
        entry = judge(combined, run(scene, combined))
        choice = entry if entry["ok"] else None
    if choice is None:  # the cost is the particle-steps (wall times of short runs are noisy)
        good = [t for t in tried if t["ok"]]
        choice = min(good, key=lambda t: t["particle_steps"]) if good else None
    return {"strain": strain, "tolerance": tolerance, "quantities": list(quantities),
            "finest": {"setting": {k: v for k, v in finest.items()
                                   if k != "loading.axial_strain"},
                       "seconds": ref["seconds"], "particle_steps": ref["particle_steps"],
                       "changes": ref_c},
            "noise": noise, "below_noise": sorted(q for q in quantities
                                                  if tolerance < 2.0 * noise[q]),
            "choice": choice, "tried": tried}
