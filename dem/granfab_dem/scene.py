"""Scene files (TOML) -> frozen, validated dataclasses.

A scene says what to simulate: the particles, the contact law, where the packing comes from and
how it is prepared, the loading program, the output schedule and engine settings. Every key is
declared once in :data:`SPEC` (type, default, unit, allowed range, one-line meaning); the same
table generates the key reference of ``docs/dem.md``. Unknown keys, wrong types, NaN/inf and
out-of-range values raise :class:`InputError` naming the file, the key, the value and what is
allowed.

Stiffness is given either as ``contact.kn`` [Pa = N/m per unit thickness] or as the stiffness
number ``contact.kappa = kn / p0`` with ``p0 = prepare.pressure`` (exactly one of the two).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from granfab_dem.contactlaw import LAW_NAMES
from granfab_dem.errors import InputError
from granfab_dem.textfiles import parse_toml, read_text_file


@dataclass(frozen=True)
class Key:
    """Declaration of one scene key."""

    kind: type | tuple  # float, int, str, bool, list (of float), or a tuple of allowed strings
    default: Any
    unit: str
    doc: str
    lo: float | None = None  # inclusive lower bound
    hi: float | None = None  # inclusive upper bound
    lo_open: bool = False  # lower bound exclusive


NONE = None
INF = math.inf

SPEC: dict[str, dict[str, Key]] = {
    "": {
        "seed": Key(int, 1, "-", "seed of numpy's PCG64 generator (placement, velocities)", 0),
        "name": Key(str, "", "-", "label of the scene"),
    },
    "particles": {
        "n": Key(int, 4000, "-", "number of disks", 2),
        "distribution": Key(("uniform", "bidisperse"), "uniform", "-",
                            "radius distribution: uniform in [r_min, r_max], or two sizes"),
        "r_min": Key(float, 0.5, "m", "smallest radius", 0.0, lo_open=True),
        "r_max": Key(float, 1.0, "m", "largest radius", 0.0, lo_open=True),
        "small_fraction": Key(float, 0.5, "-", "bidisperse: number fraction of r_min disks",
                              0.0, 1.0),
        "density": Key(float, 1.0, "kg/m^3", "2D density: mass = density * pi r^2 (unit thickness)",
                       0.0, lo_open=True),
    },
    "contact": {
        "law": Key(LAW_NAMES, "linear", "-", "contact law: linear spring-dashpot, or "
                   "Hertz-Mindlin (kn is then the effective modulus E*; docs/dem.md)"),
        "kn": Key(float, NONE, "Pa", "normal stiffness per unit thickness (or give kappa)",
                  0.0, lo_open=True),
        "kappa": Key(float, NONE, "-", "stiffness number kn / prepare.pressure (or give kn)",
                     0.0, lo_open=True),
        "kt_ratio": Key(float, 0.5, "-", "tangential stiffness kt / kn", 0.0),
        "mu": Key(float, 0.5, "-", "friction coefficient during loading", 0.0),
        "damping": Key(("critical_fraction", "mass_rate"), "critical_fraction", "-",
                       "normal dashpot: fraction of critical, or mass-scaled rate gamma_n"),
        "damping_value": Key(float, 0.1, "- or 1/s",
                             "zeta (critical_fraction, < 1) or gamma_n (mass_rate)", 0.0),
        "limit_damping": Key(bool, True, "-", "clip the total normal force at 0 (no attraction)"),
        "friction_cap": Key(("positive", "absolute"), "positive", "-",
                            "Coulomb bound on the tangential force: mu max(f_n, 0), or "
                            "mu abs(f_n) (as LAMMPS) with f_n the total normal force"),
        "relative_velocity": Key(("total", "peculiar"), "total", "-",
                                 "contact relative velocity: with the affine part L branch, or "
                                 "the particles' own velocities only (LAMMPS fix deform remap "
                                 "x); the energy balance closes only with total"),
    },
    "packing": {
        "file": Key(str, "", "-", "start from this packing (.h5 prepared, .txt, LAMMPS data); "
                    "relative to the scene file"),
        "solid_fraction": Key(float, 0.5, "-", "random placement: initial solid fraction",
                              0.05, 0.6),
        "prepared": Key(bool, False, "-", "the imported packing is already prepared: skip "
                        "[prepare]"),
    },
    "prepare": {
        "pressure": Key(float, 1.0e5, "Pa", "target isotropic pressure p0", 0.0, lo_open=True),
        "mu": Key(float, 0.0, "-", "friction during preparation (0: dense, mu: loose)", 0.0),
        "inertial_number": Key(float, 1e-2, "-", "cap on the compression rate, as an inertial "
                               "number", 0.0, 1.0, lo_open=True),
        "background_damping": Key(float, 0.005, "-", "drag on particle velocities during "
                                  "preparation, in units of sqrt(kn/m_min)", 0.0, 1.0),
        "pressure_tolerance": Key(float, 1e-3, "-", "relaxed when |p - p0| < tol * p0",
                                  0.0, 0.1, lo_open=True),
        "kinetic_ratio": Key(float, 1e-5, "-", "relaxed when kinetic / elastic energy < this",
                             0.0, 1.0, lo_open=True),
        "unbalanced_force": Key(float, 1e-3, "-", "relaxed when mean |net force| / mean contact "
                                "force < this", 0.0, 1.0, lo_open=True),
        "max_steps": Key(int, 3_000_000, "-", "give up preparation after this many steps", 1),
        "stagnation_steps": Key(int, 1_000_000, "-", "give up earlier when, with p within 50 % "
                                "of p0, neither the p error, kinetic/elastic nor the unbalanced "
                                "force has improved by 10 % for this many steps (0: never)", 0),
    },
    "loading": {
        "type": Key(("drained_biaxial", "isochoric_biaxial", "isotropic", "cyclic_axial",
                     "mixed", "none"), "drained_biaxial", "-", "loading program"),
        "axial_strain": Key(float, 1e-2, "-", "final axial (xx) strain, compression positive",
                            0.0, 1.0, lo_open=True),
        "strain_rate": Key(float, NONE, "1/s", "axial strain rate (default: from "
                           "inertial_number)", 0.0, lo_open=True),
        "inertial_number": Key(float, 1e-4, "-", "target I = rate * d_mean * sqrt(density / p0)",
                               0.0, 1.0, lo_open=True),
        "lateral_stress": Key(float, NONE, "Pa", "held lateral (yy) stress (default "
                              "prepare.pressure)", 0.0, lo_open=True),
        "amplitude": Key(float, 1e-3, "-", "cyclic_axial: strain amplitude", 0.0, 1.0,
                         lo_open=True),
        "cycles": Key(int, 2, "-", "cyclic_axial: number of cycles", 1),
        "relax": Key(bool, False, "-", "relax to a quasi-static state before loading (with the "
                     "loading friction)"),
        "path": Key(str, "", "-", "mixed: a load-path file (granfab.path/1), relative to the "
                    "scene file"),
    },
    "output": {
        "first": Key(float, 1e-6, "-", "first output strain after 0", 0.0, lo_open=True),
        "per_decade": Key(int, 10, "-", "log-spaced outputs per decade of strain", 1),
        "linear_above": Key(float, 1e-3, "-", "above this strain, outputs every linear_step",
                            0.0, lo_open=True),
        "linear_step": Key(float, 2.5e-4, "-", "output spacing above linear_above", 0.0,
                           lo_open=True),
        "steps_per_output": Key(int, 2000, "-", "output spacing (steps) of programs without a "
                                "strain-controlled component", 1),
        "snapshots": Key(list, [], "-", "output indices that get a snapshot ([-1]: all)"),
        "checkpoint_every": Key(int, 0, "steps", "checkpoint interval in steps (0: off)", 0),
        "checkpoint_seconds": Key(float, 600.0, "s", "checkpoint interval in wall-clock "
                                  "seconds (0: off)", 0.0),
    },
    "engine": {
        "dt": Key(float, NONE, "s", "explicit time step (default dt_safety * sqrt(m_min/kn))",
                  0.0, lo_open=True),
        "dt_safety": Key(float, 0.15, "-", "time step as a fraction of sqrt(m_min/kn)", 0.0,
                         1.0, lo_open=True),
        "skin": Key(float, 0.2, "-", "Verlet skin as a fraction of r_max", 0.0, 5.0,
                    lo_open=True),
        "overlap_limit": Key(float, 0.25, "-", "unstable when an overlap exceeds this fraction "
                             "of the smaller radius", 0.0, 1.0, lo_open=True),
        "servo_gain": Key(float, 0.1, "-", "proportional servo gain (fraction of the affine "
                          "stress error removed per step)", 0.0, 1.0, lo_open=True),
        "servo_integral": Key(float, 0.0025, "-", "integral servo gain per step", 0.0, 1.0),
        "servo_stiffness_every": Key(int, 500, "steps", "the servo's affine stiffness is "
                                     "re-estimated every this many steps (a schedule of the "
                                     "step count alone, not of where outputs fall)", 1),
        "rate_cap": Key(float, 10.0, "-", "stress-controlled rates are capped at rate_cap times "
                        "the loading rate", 1.0, 1e6),
    },
}


@dataclass(frozen=True)
class Particles:
    n: int
    distribution: str
    r_min: float
    r_max: float
    small_fraction: float
    density: float


@dataclass(frozen=True)
class Contact:
    law: str  # a name of granfab_dem.contactlaw.LAWS
    kn: float  # resolved (from kappa when given)
    kappa: float  # resolved kn / prepare.pressure
    kt_ratio: float
    mu: float
    damping: str
    damping_value: float
    limit_damping: bool
    friction_cap: str
    relative_velocity: str


@dataclass(frozen=True)
class Packing:
    file: str  # absolute path or ""
    solid_fraction: float
    prepared: bool


@dataclass(frozen=True)
class Prepare:
    pressure: float
    mu: float
    inertial_number: float
    background_damping: float
    pressure_tolerance: float
    kinetic_ratio: float
    unbalanced_force: float
    max_steps: int
    stagnation_steps: int


@dataclass(frozen=True)
class Loading:
    type: str
    axial_strain: float
    strain_rate: float | None
    inertial_number: float
    lateral_stress: float  # resolved
    amplitude: float
    cycles: int
    relax: bool
    path: str  # absolute path or ""


@dataclass(frozen=True)
class Output:
    first: float
    per_decade: int
    linear_above: float
    linear_step: float
    steps_per_output: int
    snapshots: tuple[int, ...]
    checkpoint_every: int
    checkpoint_seconds: float


@dataclass(frozen=True)
class Engine:
    dt: float | None
    dt_safety: float
    skin: float
    overlap_limit: float
    servo_gain: float
    servo_integral: float
    servo_stiffness_every: int
    rate_cap: float


@dataclass(frozen=True)
class Scene:
    """A validated scene. ``text`` is the TOML source (stored in run files)."""

    particles: Particles
    contact: Contact
    packing: Packing
    prepare: Prepare
    loading: Loading
    output: Output
    engine: Engine
    seed: int
    name: str
    text: str
    source: str

    @property
    def mean_diameter(self) -> float:
        p = self.particles
        if p.distribution == "uniform":
            return p.r_min + p.r_max
        return 2.0 * (p.small_fraction * p.r_min + (1.0 - p.small_fraction) * p.r_max)


def _check_value(table: str, name: str, key: Key, value: Any, source: str) -> Any:
    dotted = f"{table}.{name}" if table else name
    kind = key.kind
    if isinstance(kind, tuple):
        if not isinstance(value, str) or value not in kind:
            raise InputError("not one of the allowed values", key=dotted, value=value,
                             allowed=", ".join(kind), source=source)
        return value
    if kind is bool:
        if not isinstance(value, bool):
            raise InputError("wrong type", key=dotted, value=value, allowed="true or false",
                             source=source)
        return value
    if kind is str:
        if not isinstance(value, str):
            raise InputError("wrong type", key=dotted, value=value, allowed="a string",
                             source=source)
        return value
    if kind is list:
        if not isinstance(value, list) or not all(
            isinstance(x, int) and not isinstance(x, bool) for x in value
        ):
            raise InputError("wrong type", key=dotted, value=value,
                             allowed="a list of integers", source=source)
        return tuple(value)
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError("wrong type", key=dotted, value=value, allowed="an integer",
                             source=source)
    elif kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError("wrong type", key=dotted, value=value, allowed="a number",
                             source=source)
        try:
            value = float(value)
        except OverflowError:  # a TOML integer beyond the float range
            value = math.inf
        if not math.isfinite(value):
            raise InputError("not a finite number", key=dotted, value=value,
                             allowed="a finite number", source=source)
    lo, hi = key.lo, key.hi
    bad = (lo is not None and (value <= lo if key.lo_open else value < lo)) or (
        hi is not None and value > hi)
    if bad:
        left = "(" if key.lo_open else "["
        rng = f"{left}{lo if lo is not None else '-inf'}, {hi if hi is not None else 'inf'}]"
        raise InputError("out of range", key=dotted, value=value, allowed=rng, source=source)
    return value


def _read_tables(data: dict, source: str) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {t: {} for t in SPEC}
    for k, v in data.items():
        if isinstance(v, dict):
            if k not in SPEC or k == "":
                raise InputError("unknown table", key=f"[{k}]", value=None,
                                 allowed=", ".join(f"[{t}]" for t in SPEC if t), source=source)
            for kk, vv in v.items():
                if kk not in SPEC[k]:
                    raise InputError("unknown key", key=f"{k}.{kk}", value=vv,
                                     allowed=", ".join(SPEC[k]), source=source)
                out[k][kk] = _check_value(k, kk, SPEC[k][kk], vv, source)
        else:
            if k not in SPEC[""]:
                raise InputError("unknown key", key=k, value=v, allowed=", ".join(SPEC[""])
                                 + " or a table", source=source)
            out[""][k] = _check_value("", k, SPEC[""][k], v, source)
    for t, keys in SPEC.items():
        for k, key in keys.items():
            out[t].setdefault(k, key.default)
    return out


def _resolve_file(name: str, base: Path | None) -> str:
    if not name:
        return ""
    p = Path(name)
    if not p.is_absolute() and base is not None:
        p = base / p
    return str(p)


def parse_scene(text: str, source: str = "<string>", seed: int | None = None,
                base: Path | None = None) -> Scene:
    """Parse and validate scene TOML text. ``seed`` overrides the scene's seed."""
    t = _read_tables(parse_toml(text, source), source)
    part, con, pre, load = t["particles"], t["contact"], t["prepare"], t["loading"]
    if part["r_min"] > part["r_max"]:
        raise InputError("r_min larger than r_max", key="particles.r_min", value=part["r_min"],
                         allowed=f"<= particles.r_max = {part['r_max']}", source=source)
    if (con["kn"] is None) == (con["kappa"] is None):
        raise InputError("give exactly one of contact.kn and contact.kappa", key="contact.kn",
                         value=con["kn"], allowed="kn > 0 or kappa > 0, not both", source=source)
    p0 = pre["pressure"]
    kn = con["kn"] if con["kn"] is not None else con["kappa"] * p0
    if not (math.isfinite(kn) and kn > 0.0):  # kappa * p0 can overflow or underflow
        raise InputError("kappa * prepare.pressure is not a finite positive stiffness",
                         key="contact.kappa", value=con["kappa"],
                         allowed="1e-300 < kappa * pressure < 1e300", source=source)
    if con["damping"] == "critical_fraction" and con["damping_value"] >= 1.0:
        raise InputError("damping fraction must be below critical", key="contact.damping_value",
                         value=con["damping_value"], allowed="[0, 1)", source=source)
    if seed is not None:
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise InputError("bad seed", key="seed", value=seed, allowed="an integer >= 0",
                             source="--seed")
        t[""]["seed"] = seed
    lateral = load["lateral_stress"] if load["lateral_stress"] is not None else p0
    if load["type"] == "mixed" and not load["path"]:
        raise InputError("loading.type = 'mixed' needs loading.path", key="loading.path",
                         value="", allowed="a load-path file", source=source)
    pk = t["packing"]
    return Scene(
        particles=Particles(**part),
        contact=Contact(law=con["law"], kn=float(kn), kappa=float(kn / p0),
                        kt_ratio=con["kt_ratio"],
                        mu=con["mu"], damping=con["damping"], damping_value=con["damping_value"],
                        limit_damping=con["limit_damping"], friction_cap=con["friction_cap"],
                        relative_velocity=con["relative_velocity"]),
        packing=Packing(file=_resolve_file(pk["file"], base), solid_fraction=pk["solid_fraction"],
                        prepared=pk["prepared"]),
        prepare=Prepare(**pre),
        loading=Loading(type=load["type"], axial_strain=load["axial_strain"],
                        strain_rate=load["strain_rate"], inertial_number=load["inertial_number"],
                        lateral_stress=float(lateral), amplitude=load["amplitude"],
                        cycles=load["cycles"], relax=load["relax"],
                        path=_resolve_file(load["path"], base)),
        output=Output(**t["output"]),
        engine=Engine(**t["engine"]),
        seed=t[""]["seed"],
        name=t[""]["name"],
        text=text,
        source=source,
    )


def load_scene(path: str | Path, seed: int | None = None) -> Scene:
    """Read and validate a scene file (InputError if missing or invalid)."""
    path = Path(path)
    text = read_text_file(path, "scene file")
    return parse_scene(text, source=str(path), seed=seed, base=path.parent)


def spec_markdown() -> str:
    """Markdown tables of every scene key (for docs/dem.md)."""
    lines = []
    for table, keys in SPEC.items():
        lines.append(f"### `[{table}]`" if table else "### top level")
        lines.append("")
        lines.append("| key | type | default | unit | allowed | meaning |")
        lines.append("|---|---|---|---|---|---|")
        for name, k in keys.items():
            if isinstance(k.kind, tuple):
                typ, allowed = "string", " / ".join(f"`{c}`" for c in k.kind)
            else:
                typ = {float: "number", int: "integer", str: "string", bool: "bool",
                       list: "list of int"}[k.kind]
                if k.lo is None and k.hi is None:
                    allowed = "any"
                else:
                    left = "(" if k.lo_open else "["
                    allowed = f"{left}{k.lo if k.lo is not None else '-∞'}, " \
                              f"{k.hi if k.hi is not None else '∞'}]"
            default = "—" if k.default is None else f"`{k.default!r}`".replace("'", '"')
            lines.append(f"| `{name}` | {typ} | {default} | {k.unit} | {allowed} | {k.doc} |")
        lines.append("")
    return "\n".join(lines)

