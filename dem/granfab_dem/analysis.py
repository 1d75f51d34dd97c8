"""Compute-then-read analysis objects over the pure microstatistics kernels (STYLE pattern 13).

Each class wraps functions of :mod:`granfab_dem.micro`, :mod:`granfab_dem.distributions` or
:mod:`granfab_dem.events` that the engine also calls at output points::

    fab = Fabric().compute(snapshot)      # returns self
    fab.anisotropy, fab.direction         # read after compute; before it: NotComputedError
    fab.plot(ax=None)                     # a rose of contact directions

Input is duck-typed (:func:`as_system`): a :class:`~granfab_dem.contactset.ContactSet` (with
``n_particles``/``area`` keywords where needed), a run-file snapshot dict (``positions``,
``radii``, ``cell``, ``contacts``, ``contact_forces`` and optionally ``contact_keys``, as
:meth:`granfab_dem.runreader.RunFile.snapshot` returns it), or a tuple ``(H, x, r, contacts)``
/ ``(H, x, r, contacts, forces)``. From a snapshot the normal force stands in for its elastic
part (snapshots store one normal force).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from granfab_dem import directional as dirn
from granfab_dem import distributions as dist
from granfab_dem import events, micro
from granfab_dem.contactset import ContactSet, contact_key
from granfab_dem.errors import InputError


class NotComputedError(AttributeError):
    """A result was read before :meth:`compute` was called."""


class System(NamedTuple):
    """What the analysis objects need: contacts plus (optionally) particles and cell."""

    contacts: ContactSet
    n_particles: int | None
    area: float | None
    positions: np.ndarray | None
    radii: np.ndarray | None
    cell: np.ndarray | None


def contact_set_from_pairs(H, x, r, pairs, forces=None, keys=None) -> ContactSet:
    """A ContactSet rebuilt from particle pairs by the minimum image (sorted by key)."""
    H = np.asarray(H, dtype=float)
    x = np.asarray(x, dtype=float)
    r = np.asarray(r, dtype=float)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    # (f_n, f_t) are unchanged by the swap (n, f) -> (-n, -f), so ordering i < j needs no sign
    i, j = np.minimum(pairs[:, 0], pairs[:, 1]), np.maximum(pairs[:, 0], pairs[:, 1])
    s = (x[j] - x[i]) @ np.linalg.inv(H).T
    image = -np.round(s).astype(np.int64)
    branch = (s + image) @ H.T
    d = np.hypot(branch[:, 0], branch[:, 1])
    normal = branch / np.where(d > 0, d, 1.0)[:, None]
    m = pairs.shape[0]
    f = np.zeros((m, 2)) if forces is None else np.asarray(forces, dtype=float).reshape(m, 2)
    fn, ft = f[:, 0].copy(), f[:, 1].copy()
    key = (np.asarray(keys, dtype=np.int64) if keys is not None
           else contact_key(i, j, image, x.shape[0]))
    order = np.argsort(key, kind="stable")
    return ContactSet(
        key=key[order], i=i[order], j=j[order], image=image[order], branch=branch[order],
        normal=normal[order], overlap=(r[i] + r[j] - d)[order], fn=fn[order],
        fn_elastic=fn[order], ft=ft[order], sliding=np.zeros(m, dtype=bool), slip=np.zeros(m),
    )


def as_system(obj, *, n_particles=None, area=None) -> System:
    """Normalise the accepted inputs (module docstring) into a :class:`System`."""
    if isinstance(obj, System):
        return obj
    if isinstance(obj, ContactSet):
        return System(obj, n_particles, area, None, None, None)
    if isinstance(obj, dict) and "positions" in obj:
        H, x, r = obj["cell"], obj["positions"], obj["radii"]
        cs = contact_set_from_pairs(H, x, r, obj.get("contacts", np.zeros((0, 2))),
                                    obj.get("contact_forces"), obj.get("contact_keys"))
        return System(cs, len(r), abs(float(np.linalg.det(H))), np.asarray(x), np.asarray(r),
                      np.asarray(H))
    if isinstance(obj, tuple) and len(obj) in (4, 5):
        H, x, r, pairs = obj[:4]
        cs = contact_set_from_pairs(H, x, r, pairs, obj[4] if len(obj) == 5 else None)
        return System(cs, len(r), abs(float(np.linalg.det(H))), np.asarray(x), np.asarray(r),
                      np.asarray(H))
    raise InputError("cannot analyse this object", key="system", value=type(obj).__name__,
                     allowed="ContactSet, snapshot dict, or (H, x, r, contacts[, forces])")


def _need(value, what: str, name: str):
    if value is None:
        raise InputError(f"{what} needs {name}", key=name, value=None,
                         allowed=f"a snapshot or tuple, or the {name}= keyword")
    return value


class _Compute:
    """Base: results live in ``self._r`` once :meth:`compute` has run."""

    _r: dict | None = None

    def _get(self, name: str):
        if self._r is None:
            raise NotComputedError(f"{type(self).__name__}.{name} read before compute()")
        return self._r[name]


def _computed(name: str, doc: str) -> property:
    return property(lambda self: self._get(name), doc=doc)


class Coordination(_Compute):
    """``Z``, backbone ``Z_m``, rattlers (rule: :data:`granfab_dem.micro.RATTLER_DEFINITION`)."""

    def compute(self, system, *, n_particles=None) -> Coordination:
        s = as_system(system, n_particles=n_particles)
        n = _need(s.n_particles, "Coordination", "n_particles")
        Z, Z_m, n_r, mask = micro.coordination(s.contacts, n)
        self._r = {"Z": Z, "Z_m": Z_m, "n_rattlers": n_r, "rattlers": mask}
        return self

    coordination_number = _computed("Z", "Z = 2 N_c / N_p")
    mechanical_coordination_number = _computed("Z_m", "Z over non-rattlers")
    n_rattlers = _computed("n_rattlers", "number of rattlers")
    rattlers = _computed("rattlers", "(N,) bool mask of rattlers")


def _rose(ax, edges, counts, **kw):
    centres = 0.5 * (edges[:-1] + edges[1:])
    w = np.diff(edges)
    ax.bar(np.concatenate([centres, centres + np.pi]), np.concatenate([counts, counts]),
           width=np.concatenate([w, w]), **kw)
    return ax


def _polar_axes(ax):
    if ax is not None:
        return ax
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.figure().add_subplot(projection="polar")


class Fabric(_Compute):
    """Fabric tensor ``F``, anisotropy ``a_c``, direction ``theta_c`` and the direction rose."""

    def __init__(self, n_bins: int = 18) -> None:
        self.n_bins = int(n_bins)

    def compute(self, system) -> Fabric:
        cs = as_system(system).contacts
        F, a_c, theta_c = micro.fabric(cs)
        edges = dirn.theta_edges(self.n_bins)
        counts = dirn.direction_counts(micro.fold_angle(cs.normal), self.n_bins)
        self._r = {"tensor": F, "anisotropy": a_c, "direction": theta_c, "edges": edges,
                   "counts": counts}
        return self

    tensor = _computed("tensor", "Voigt (3,) fabric tensor, trace 1")
    anisotropy = _computed("anisotropy", "a_c = 2 (F_1 - F_2)")
    direction = _computed("direction", "theta_c in [0, pi)")
    counts = _computed("counts", "(B,) contacts per direction bin")

    def plot(self, ax=None):
        """Rose of contact directions (mirrored to a full turn) on a polar axes."""
        ax = _polar_axes(ax)
        return _rose(ax, self._get("edges"), self._get("counts"), color="0.5")


class ContactStress(_Compute):
    """Love-Weber stress, its normal and tangential parts, ``p``, ``q``, ``omega_n``."""

    def compute(self, system, *, area=None) -> ContactStress:
        s = as_system(system, area=area)
        A = _need(s.area, "ContactStress", "area")
        stress, sn, st = micro.love_weber_stress(s.contacts, A)
        p, q = micro.p_q(stress)
        self._r = {"stress": stress, "stress_n": sn, "stress_t": st, "p": p, "q": q,
                   "omega_n": micro.normal_share(stress, sn)}
        return self

    stress = _computed("stress", "Voigt (3,) [Pa], compression positive")
    stress_n = _computed("stress_n", "part from normal forces")
    stress_t = _computed("stress_t", "part from tangential forces")
    mean_stress = _computed("p", "p = (s1 + s2) / 2")
    deviatoric_stress = _computed("q", "q = (s1 - s2) / 2")
    normal_share = _computed("omega_n", "omega_n = (s^n : s) / (s : s)")


class ForceAnisotropy(_Compute):
    """``f0, a_n, theta_n, a_t, theta_t`` by the fabric-weighted tensorial estimators."""

    def compute(self, system) -> ForceAnisotropy:
        cs = as_system(system).contacts
        _, a_c, theta_c = micro.fabric(cs)
        f0, a_n, th_n, a_t, th_t = micro.force_anisotropy(cs, a_c, theta_c)
        self._r = {"f0": f0, "a_n": a_n, "theta_n": th_n, "a_t": a_t, "theta_t": th_t}
        return self

    f0 = _computed("f0", "direction-averaged normal force [N/m]")
    a_n = _computed("a_n", "normal-force anisotropy")
    theta_n = _computed("theta_n", "its direction")
    a_t = _computed("a_t", "tangential-force anisotropy")
    theta_t = _computed("theta_t", "its direction")


class ForceDistribution(_Compute):
    """PDF of ``f_n / <f_n>`` and ``P(0)`` from the CDF with its 95 % interval."""

    def __init__(self, edges=None, x_max: float = 0.1) -> None:
        self.edges = dist.FORCE_EDGES if edges is None else np.asarray(edges, dtype=float)
        self.x_max = float(x_max)

    def compute(self, system) -> ForceDistribution:
        cs = as_system(system).contacts
        fit = dist.force_p0(cs.fn_elastic, x_max=self.x_max)
        self._r = {"pdf": dist.force_pdf(cs.fn_elastic, self.edges), "p0": fit.value,
                   "interval": (fit.lo, fit.hi)}
        return self

    pdf = _computed("pdf", "density on self.edges")
    p0 = _computed("p0", "P(0) from the CDF fit")
    interval = _computed("interval", "(lo, hi) 95 % interval of P(0)")

    def plot(self, ax=None):
        """The PDF as steps on a log-density axis, with P(0) marked."""
        if ax is None:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt

            ax = plt.figure().add_subplot()
        ax.stairs(self._get("pdf"), self.edges)
        ax.plot([0.0], [self._get("p0")], "o")
        ax.set_yscale("log")
        ax.set_xlabel("f_n / <f_n>")
        return ax


class ContactChanges(_Compute):
    """Losses, gains and the e/p/delta split of ``Phi`` between two systems (snapshot diff)."""

    def __init__(self, *, mu: float = 0.5, k_t: float | None = None, c_r: float = 5.0) -> None:
        self.mu, self.k_t, self.c_r = mu, k_t, c_r

    def compute(self, before, after, *, n_particles=None) -> ContactChanges:
        a = as_system(before, n_particles=n_particles)
        b = as_system(after, n_particles=n_particles)
        n = _need(b.n_particles or a.n_particles, "ContactChanges", "n_particles")
        sp = events.mechanism_split(a.contacts, b.contacts, n, mu=self.mu, k_t=self.k_t,
                                    c_r=self.c_r)
        self._r = {"split": sp, "lost": a.contacts.normal[sp.diff.lost],
                   "gained": b.contacts.normal[sp.diff.gained]}
        return self

    split = _computed("split", "events.MechanismSplit of the two systems")
    lost_normals = _computed("lost", "(L, 2) normals of lost contacts (before)")
    gained_normals = _computed("gained", "(G, 2) normals of gained contacts (after)")


def parallel_change(dphi, theta_c) -> np.ndarray:
    """Component of ``Delta(Z a_c e^{2 i theta_c})`` along the current fabric direction.

    ``dphi`` (K, 3) Voigt changes of ``Phi``; ``theta_c`` (K,). Returns
    ``4 [(dPhi_xx - dPhi_yy) cos 2 theta_c + 2 dPhi_xy sin 2 theta_c]`` (docs/theory.md,
    "Mechanisms"), the additive per-mechanism change of ``Z a_c`` to first order.
    """
    dphi = np.asarray(dphi, dtype=float)
    c, s = np.cos(2.0 * np.asarray(theta_c)), np.sin(2.0 * np.asarray(theta_c))
    return 4.0 * ((dphi[..., 0] - dphi[..., 1]) * c + 2.0 * dphi[..., 2] * s)


def threshold_coordination(series: dict, *, window: int = 5, min_strain: float = 1e-5):
    """Threshold Z (docs/theory.md, "DEM protocol"): the Z at which p first out-paces delta.

    Over windows of ``window`` consecutive output intervals (path series), the changes of
    ``Z a_c`` along ``theta_c`` by sliding/rolling (``fabric_p_path``) and by loss and gain
    (``fabric_d_gain_path + fabric_d_loss_path``) are compared; the threshold is the first
    window beyond ``min_strain`` (axial) where ``|p| > |delta|``.

    Args:
        series: run-file series by name (needs strain, Z, theta_c and the three path parts).

    Returns:
        ``(Z, axial_strain, output_index)`` at the end of that window, or None if p never
        out-paces delta.
    """
    e = np.asarray(series["strain"])[:, 0]
    th = np.asarray(series["theta_c"])
    p = parallel_change(series["fabric_p_path"], th)
    d = parallel_change(np.asarray(series["fabric_d_gain_path"])
                        + np.asarray(series["fabric_d_loss_path"]), th)
    for k in range(window, len(e)):
        if e[k - window] < min_strain:
            continue
        if abs(p[k] - p[k - window]) > abs(d[k] - d[k - window]):
            return float(series["Z"][k]), float(e[k]), int(k)
    return None
