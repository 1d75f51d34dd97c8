"""Python side shared by the loss/gain laws: options, parameter packing, initial state, outputs.

Options (card ``[options]``, constructor keywords): ``pdf`` (exponential | linear | power_exp |
gamma | delta), ``closure`` (omega_n | kappa | best_fit), ``stiffness`` (direct | hs). Parameters
a chosen option does not use must not be given (an InputError says which option uses them),
so nothing in a card is silently ignored.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from granfab.errors import InputError
from granfab.laws import EvolutionLaw, LawStatus, Variable
from granfab.laws.calibration import CalibrationPlan
from granfab_models import _lossgain_core as core
from granfab_models._lossgain_calibration import family_plan
from granfab_models._lossgain_core import (
    Closure,
    Flag,
    LossGainStatus,
    Pdf,
    Stiffness,
    parse_choice,
)

INITIAL_KEYS = ("strain", "stress", "Z", "a_c", "theta_c")
# the scalar initial-state entries: (name, default, lower, upper, open lower, open upper)
INITIAL_SCALARS = (("Z", 4.0, 0.0, math.inf, True, False),
                   ("a_c", 0.0, 0.0, 1.0, False, True),
                   ("theta_c", 0.0, -math.inf, math.inf, False, False))


class LossGainFamily(EvolutionLaw):
    """Base of the loss/gain laws: subclasses provide the state layout, kernels and fabric()."""

    parameters = core.PARAMETERS
    mechanisms: ClassVar[tuple[str, ...]] = ("losses", "gains")
    outputs = (
        Variable("p", "Pa", "mean stress (sxx + syy)/2"),
        Variable("q", "Pa", "deviator radius"),
        Variable("eta", "-", "q/p"),
        Variable("Z", "-", "coordination number"),
        Variable("a_c", "-", "fabric anisotropy"),
        Variable("theta_c", "rad", "major fabric direction, in [0, pi)"),
        Variable("omega_n", "-", "normal share of the deviator from the closure"),
        Variable("a_n", "-", "normal-force anisotropy (SFF inversion, coaxial)"),
        Variable("a_t", "-", "tangential-force anisotropy (SFF inversion, coaxial)"),
        Variable("f0", "N/m", "direction-averaged normal force (needs the geometry)"),
    )
    output_kernel_names = ("Z", "a_c", "theta_c", "p", "q", "eta")  # of every law's output_kernel
    status_codes = (LossGainStatus,)
    initial_keys: ClassVar[tuple[str, ...]] = INITIAL_KEYS
    option_doc: ClassVar[dict[str, str]] = {
        "pdf": "force PDF: exponential (default) | linear | power_exp | gamma | delta",
        "closure": "tangential closure: omega_n (default) | kappa | best_fit",
        "stiffness": "stress rate from strain: direct (K, G; default) | hs (beta x isotropic HS "
                     "moduli) | hs_fabric (reduced HS tangent of the current fabric)",
    }

    def __init__(self, pdf: str | None = None, closure: str | None = None,
                 stiffness: str = "direct", **options: Any) -> None:
        super().__init__(**options)
        if "losses" not in self.mechanisms:
            for key, val in (("pdf", pdf), ("closure", closure)):
                if val is not None:
                    raise InputError(f"law {self.name!r} has no losses", key=f"options.{key}",
                                     value=val, allowed="omit it")
        self.pdf = parse_choice(Pdf, "options.pdf", pdf or "exponential", None)
        self.closure = parse_choice(Closure, "options.closure", closure or "omega_n", None)
        self.stiffness = parse_choice(Stiffness, "options.stiffness", stiffness, None)
        self.options = {"stiffness": self.stiffness.name.lower()}
        if "losses" in self.mechanisms:
            self.options.update(pdf=self.pdf.name.lower(), closure=self.closure.name.lower())

    # -- options and parameters ---------------------------------------------------------------
    reservoir = False
    project_second_order = False
    bins = 0

    def _flags(self) -> int:
        f = 0
        if "losses" in self.mechanisms:
            f |= Flag.LOSSES
        if "gains" in self.mechanisms:
            f |= Flag.GAINS
        if self.reservoir:
            f |= Flag.RESERVOIR
        if self.project_second_order:
            f |= Flag.PROJECT
        if getattr(self, "closed_form", False):
            f |= Flag.CLOSED_FORM
        return int(f)

    @classmethod
    def calibration_plan(cls, **settings: Any) -> CalibrationPlan | None:
        """The core's fit of P0 and chi_g on DEM runs (:mod:`granfab_models.
        _lossgain_calibration`); None for an ablation, which lacks a mechanism it fits."""
        if set(cls.mechanisms) != {"losses", "gains"}:
            return None
        return family_plan(cls.name, "bins" in cls.option_doc, settings)

    def used_parameters(self) -> tuple[str, ...]:
        """Names of the parameters this law uses with its options (in layout order)."""
        used = set(core.GEOMETRY_PARAMETERS) | set(core.STIFFNESS_PARAMETERS[self.stiffness])
        if "losses" in self.mechanisms:
            used |= set(core.LOSS_PARAMETERS) | set(core.PDF_PARAMETERS[self.pdf])
            used |= set(core.CLOSURE_PARAMETERS[self.closure])
        if "gains" in self.mechanisms or self.reservoir:
            used |= set(core.GAIN_PARAMETERS)
        if self.reservoir:
            used.add("reservoir_gap")
        if getattr(self, "closed_form", False):  # no scatter, no P(0|theta) in the closed forms
            used -= {"s_f", "s_g", "P0_slope"}
        return tuple(p.name for p in core.PARAMETERS if p.name in used)

    def pack_parameters(self, values: Mapping[str, Any] | None = None,
                        source: str | None = None) -> np.ndarray:
        """Declared parameters in order, then the option codes (bins, pdf, closure, ...)."""
        values = dict(values or {})
        used = set(self.used_parameters())
        for key in values:
            if key in core.INDEX and key not in used:
                raise InputError(
                    f"not used by law {self.name!r} with options {self.options}", key=key,
                    value=values[key], allowed=", ".join(self.used_parameters()), source=source)
        head = super().pack_parameters(values, source=source)
        tail = np.array([self.bins, int(self.pdf), int(self.closure), int(self.stiffness),
                         self.flags], dtype=float)
        return np.concatenate([head, tail])

    def check_parameters(self, params: np.ndarray, source: str | None = None) -> None:
        if self.stiffness is Stiffness.DIRECT and params[core.I_K] <= 0 and params[core.I_G] <= 0:
            raise InputError("K and G cannot both be zero", key="K", value=float(params[core.I_K]),
                             allowed="K > 0 or G > 0", source=source)
        if self.stiffness is not Stiffness.DIRECT and params[core.I_KN] <= 0:
            raise InputError("HS moduli need a positive normal stiffness", key="k_n",
                             value=float(params[core.I_KN]), allowed="k_n > 0", source=source)

    # -- initial state ------------------------------------------------------------------------
    def check_initial(self, initial: Mapping[str, Any], extra: tuple[str, ...] = (),
                      source: str | None = None) -> dict[str, Any]:
        """Validated ``[initial]`` table: strain, stress (3 numbers), Z > 0, 0 <= a_c < 1."""
        allowed = INITIAL_KEYS + extra
        for key in initial:
            if key not in allowed:
                raise InputError("unknown initial-state key", key=f"initial.{key}",
                                 value=initial[key], allowed=", ".join(allowed), source=source)
        out: dict[str, Any] = {}
        for key in ("strain", "stress"):
            default = (0.0, 0.0, 0.0) if key == "strain" else None
            v = initial.get(key, default)
            if v is None:
                raise InputError("the initial stress is required", key="initial.stress",
                                 value=None, allowed="[sxx, syy, sxy] with sxx + syy > 0",
                                 source=source)
            if (not isinstance(v, list | tuple | np.ndarray) or len(v) != 3
                    or not all(_is_number(x) for x in v)):
                raise InputError("must be three finite numbers [xx, yy, xy]",
                                 key=f"initial.{key}", value=v, allowed="[xx, yy, xy]",
                                 source=source)
            out[key] = np.array(v, dtype=float)
        if out["stress"][0] + out["stress"][1] <= 0.0:
            raise InputError("the mean stress must be positive (compression positive)",
                             key="initial.stress", value=list(initial["stress"]),
                             allowed="sxx + syy > 0", source=source)
        for name, default, lo, hi, open_lower, open_upper in INITIAL_SCALARS:
            out[name] = _number(initial, name, default, lo, hi, source, open_lower, open_upper)
        return out

    def check_fraction(self, key: str, value: Any) -> float:
        if not _is_number(value) or not 0.0 <= float(value) <= 10.0:
            raise InputError("must be a number", key=key, value=value,
                             allowed="a fraction of Z in [0, 10]")
        return float(value)

    # -- outputs ------------------------------------------------------------------------------
    def fabric(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError

    def derived(self, params: np.ndarray, y: np.ndarray) -> dict[str, np.ndarray]:
        y = np.asarray(y, dtype=float)
        pr = self.unpack_parameters(np.asarray(params))
        sxx, syy, sxy = y[..., 3], y[..., 4], y[..., 5]
        p = 0.5 * (sxx + syy)
        d = 0.5 * (sxx - syy)
        q = np.hypot(d, sxy)
        eta = q / p
        Z, a_c, theta_c = self.fabric(y)
        with np.errstate(invalid="ignore", divide="ignore"):
            two_ts = np.arctan2(sxy, d)
            a_par = np.where(q > 0, a_c * np.cos(2.0 * theta_c - two_ts), a_c)
            if self.closure is Closure.OMEGA_N:
                w = np.full_like(p, pr["omega_n"])
                r = w * eta
                a_n = (2.0 * r - a_par) / (1.0 - r * a_par)
                a_t = (1.0 - w) * eta * (2.0 + a_par * a_n)
            else:
                kap = pr["kappa"] if self.closure is Closure.KAPPA else 1.0
                a_n = (2.0 * eta - a_par) / ((1.0 + kap) - eta * a_par)
                a_t = kap * a_n
                w = np.where(eta > 0, (a_par + a_n) / (a_par + a_n + a_t), 1.0 / (1.0 + kap))
            m_v = Z * pr["phi"] / (2.0 * np.pi * pr["R2_mean"])
            f0 = 4.0 * p / (m_v * pr["lbar"] * (2.0 + a_par * a_n))
        return {"p": p, "q": q, "eta": eta, "Z": Z, "a_c": a_c, "theta_c": theta_c,
                "omega_n": w, "a_n": a_n, "a_t": a_t, "f0": f0}

    def range_limit(self, params: np.ndarray, y: np.ndarray, near: float = 0.05) -> str:
        """The law's range, T(theta) = p + 2 n.s^n.n > 0 in every direction with contacts (the
        normal forces carry the minor stress), when the state ``y`` is at its end (the smallest
        T(theta)/p below ``near``), else "". Past it the contacts of the minor direction would
        carry tension: a card meets it where its stiffness lets eta grow beyond what it
        supports (a linear ``direct`` stiffness never softens)."""
        y = np.asarray(y, dtype=float)
        params = np.asarray(params, dtype=float)
        _, a_c, theta_c = self.fabric(y)
        p = 0.5 * (y[3] + y[4])
        d = 0.5 * (y[3] - y[4])
        eta = math.hypot(d, y[5]) / p if p > 0 else math.nan
        dn, sxyn, _ = core.normal_deviator(params, p, d, y[5], float(a_c * np.cos(2 * theta_c)),
                                           float(a_c * np.sin(2 * theta_c)))
        t_min = 1.0 - 2.0 * math.hypot(dn, sxyn) / p if p > 0 else math.nan
        if not t_min < near:
            return ""
        bound = (f"eta < 1/(2 omega_n) = {0.5 / params[core.I_OMEGA]:.4g}"
                 if self.closure is Closure.OMEGA_N else "T(theta) > 0 in every direction")
        return (f"the path reached the law's limit {bound} (the minor direction's normal force "
                f"vanishes): eta = {eta:.4g}, min T(theta)/p = {t_min:.3g} where the drive "
                f"stopped; the rest of the path lies outside this card's range")

    def explain(self, status: int, params: np.ndarray, y: np.ndarray, deps: np.ndarray) -> str:
        """Name the law, the quantity and its value for a non-zero status."""
        base = super().explain(status, params, y, deps)
        y = np.asarray(y, dtype=float)
        if not np.all(np.isfinite(y)):
            return f"{base}: the state holds {np.count_nonzero(~np.isfinite(y))} non-finite values"
        Z, a_c, _ = self.fabric(y)
        pr = self.unpack_parameters(np.asarray(params))
        p = 0.5 * (y[3] + y[4])
        eta = math.hypot(0.5 * (y[3] - y[4]), y[5]) / p if p > 0 else math.nan
        if status == LossGainStatus.NORMAL_FORCE_NOT_POSITIVE:
            limit = self.range_limit(params, y)
            closure = (f"omega_n = {pr['omega_n']:.4g}" if self.closure is Closure.OMEGA_N else
                       f"closure {self.closure.name.lower()}, omega_n = "
                       f"{float(self.derived(params, y)['omega_n']):.4g}")
            return (f"{base}: T(theta) ~ p + 2 n.s^n.n <= 0 in a direction that still has "
                    f"contacts at eta = {eta:.6g} ({closure}; the normal forces can no "
                    f"longer carry the minor stress: sliding must take over)"
                    + (f"; {limit}" if limit else ""))
        if status == LossGainStatus.NEGATIVE_CONTACT_DENSITY:
            limit = self.range_limit(params, y)
            return (f"{base}: a direction's contact count went below zero inside the step"
                    + (f"; its loss rate z P0 <-d ln T(theta)>_+ is singular as T(theta) -> 0 "
                       f"(the exact count reaches zero with T), so a stage overshot: {limit}"
                       if limit else ""))
        if status == LossGainStatus.NEGATIVE_COORDINATION:
            return f"{base}: Z = {float(Z):.6g}"
        if status == LossGainStatus.ANISOTROPY_OUT_OF_RANGE:
            a_n = float(np.abs(self.derived(params, y)["a_n"]))
            return (f"{base}: a_c = {float(a_c):.6g}, a_n = {a_n:.6g}: the path reached the "
                    f"law's limit (the second-order forms need |a_c| < 1 and |a_n| < 1)")
        if status == LawStatus.INVALID_STATE:
            return f"{base}: mean stress p = {p:.6g} (must be > 0)"
        if status == LossGainStatus.INCREMENT_BEYOND_PDF_VALIDITY:
            return (f"{base}: the step's largest relative drop of directional normal force "
                    f"exceeds x_max = {pr['x_max']:.4g}; take smaller steps (max_step_kernel)")
        if status == LawStatus.FIXED_POINT_NOT_CONVERGED:
            return (f"{base}: closure {self.closure.name.lower()} at eta = {eta:.6g}, "
                    f"a_c = {float(a_c):.6g}")
        if status == LossGainStatus.LOSS_FRACTION_ABOVE_ONE:
            return f"{base}: lambda > 1 in some direction (P0 x > 1); take smaller steps"
        return base


def _is_number(v: Any) -> bool:
    return (not isinstance(v, bool) and isinstance(v, int | float | np.floating | np.integer)
            and math.isfinite(float(v)))


def in_bounds(x, lo: float, hi: float, open_lower: bool, open_upper: bool):
    """x (a float or an array) finite and in the interval; elementwise for arrays."""
    above = (x > lo) if open_lower else (x >= lo)
    below = (x < hi) if open_upper else (x <= hi)
    return np.isfinite(x) & above & below


def bounds_text(lo: float, hi: float, open_lower: bool, open_upper: bool) -> str:
    """The interval as an error message gives it: 'a finite number in (0, inf]'."""
    return (f"a finite number in {'(' if open_lower else '['}{lo:g}, "
            f"{hi:g}{')' if open_upper else ']'}")


def _number(initial: Mapping[str, Any], key: str, default: float, lo: float, hi: float,
            source: str | None, open_lower: bool = False, open_upper: bool = False) -> float:
    v = initial.get(key, default)
    if not (_is_number(v) and in_bounds(float(v), lo, hi, open_lower, open_upper)):
        raise InputError("out of range", key=f"initial.{key}", value=v,
                         allowed=bounds_text(lo, hi, open_lower, open_upper), source=source)
    return float(v)
