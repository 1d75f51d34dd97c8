"""The microstatistics recorder the engine calls at every output point.

``MicroRecorder`` keeps what must survive from one output point to the next (the previous
contact set, positions and cell, the cumulative mechanism parts, the chatter filter) and turns
each new :class:`~granfab_dem.contactset.ContactSet` into the ``/series/`` and ``/hist/`` rows of
the run file (docs/dem.md §4). Everything it computes comes from the pure functions of
:mod:`granfab_dem.micro`, :mod:`granfab_dem.events`, :mod:`granfab_dem.distributions` and
:mod:`granfab_dem.directional`.

Usage (the engine)::

    rec = MicroRecorder(n_particles, radii, mu=0.5, k_t=kt)   # or options=RecorderOptions(...)
    writer.write_hist_edges(rec.edges())            # once
    series, hist = rec.record(cs, positions, H)     # at each output point
    writer.append(series | engine_series, hist)

Two bookkeepings of losses and gains (docs/theory.md, "Mechanisms", :mod:`granfab_dem.events`):

* **net** (``n_gained``, ``n_lost``, ``fabric_e``, ``fabric_p``, ``fabric_d_gain``,
  ``fabric_d_loss``, ``*_rattler``; hist ``gained_dir_net``, ``lost_dir_net``): the contact set
  now against the one of output 0. Independent of the output interval.
* **path** (the same names with ``_path``, ``n_chatter``; hist ``gained_dir``, ``lost_dir``,
  ``force_at_loss``, ``gap_at_gain``, ``dfn_*``): consecutive output points diffed and summed
  along the path, with the chatter take-back. Breaks and re-formations seen at output points
  count, so these grow as the output interval shrinks, towards the gross event counts.

Both sets of four fabric parts sum to ``Phi(k) - Phi(0)`` and both count differences equal
``N_c(k) - N_c(0)``, exactly. Series are zero at the first output point; interval histograms
refer to the interval ending at the current point and are zero at the first.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from granfab_dem import directional as dirn
from granfab_dem import distributions as dist
from granfab_dem import micro
from granfab_dem.contactset import ContactSet
from granfab_dem.errors import InputError
from granfab_dem.events import ChatterFilter, NetTracker, interval_events, min_image_gaps

#: Series names the recorder returns (docs/dem.md §4).
SERIES_NAMES = (
    "stress", "stress_n", "stress_t", "p", "q", "solid_fraction", "n_contacts", "Z", "Z_m",
    "n_rattlers", "fabric", "a_c", "theta_c", "f0", "a_n", "theta_n", "a_t", "theta_t", "omega_n",
    "mean_branch", "sliding_fraction", "plastic_fraction", "n_gained", "n_lost",
    "n_gained_rattler", "n_lost_rattler", "fabric_e", "fabric_p", "fabric_d_gain",
    "fabric_d_loss", "n_gained_path", "n_lost_path", "n_gained_path_rattler",
    "n_lost_path_rattler", "n_chatter", "fabric_e_path", "fabric_p_path", "fabric_d_gain_path",
    "fabric_d_loss_path", "force_p0", "force_p0_lo", "force_p0_hi", "gap_rho0", "gap_rho0_lo",
    "gap_rho0_hi",
)
HIST_NAMES = (
    "contacts_dir", "gained_dir", "lost_dir", "gained_dir_net", "lost_dir_net",
    "neighbours_dir", "force_pdf", "gap_pdf",
    "dfn_mean_dir", "dfn_std_dir", "force_at_loss", "gap_at_gain", "force_p0_dir",
)


@dataclass(frozen=True)
class RecorderOptions:
    """How the recorder measures (the defaults are the engine's); the contact law's own
    ``mu`` and ``k_t`` are arguments of :class:`MicroRecorder` itself.

    Attributes:
        c_r: rolling-bound factor ``c_r`` (2-10).
        n_bins: direction bins on ``[0, pi)``.
        g_max: near-neighbour gap cut-off [m]; None: half the mean diameter.
        force_edges: edges of the ``f_n / <f_n>`` histograms; None: the standard edges.
        gap_edges: edges of the ``g / d_mean`` histograms; None: 50 bins up to
            ``g_max / d_mean``.
        chatter_gap: ``h_tol`` of the chatter hysteresis in units of the mean overlap.
        p0_range: upper end of the CDF fit for ``force_p0`` (in ``f_n / <f_n>``).
        rho0_range: upper end of the CDF fit for ``gap_rho0`` (in ``g / d_mean``).
    """

    c_r: float = 5.0
    n_bins: int = 18
    g_max: float | None = None
    force_edges: Any = None
    gap_edges: Any = None
    chatter_gap: float = 1e-3
    p0_range: float = 0.1
    rho0_range: float = 0.05


class MicroRecorder:
    """Stateful microstatistics at output points (module docstring).

    Args:
        n_particles: number of particles N_p.
        radii: (N,) radii [m].
        mu: friction coefficient (bound of the rolling test, docs/theory.md "Mechanisms").
        k_t: tangential stiffness [N/m]; None disables the rolling test (sliding only).
        options: how to measure (:class:`RecorderOptions`; default: its defaults).
    """

    def __init__(
        self,
        n_particles: int,
        radii,
        *,
        mu: float = 0.5,
        k_t: float | None = None,
        options: RecorderOptions | None = None,
    ) -> None:
        opt = RecorderOptions() if options is None else options
        if not isinstance(opt, RecorderOptions):
            raise InputError("recorder options must be a RecorderOptions", key="options",
                             value=type(opt).__name__, allowed="RecorderOptions(...) or None")
        c_r, n_bins, g_max = opt.c_r, opt.n_bins, opt.g_max
        force_edges, gap_edges = opt.force_edges, opt.gap_edges
        self.n_particles = int(n_particles)
        self.radii = np.ascontiguousarray(radii, dtype=float)
        if self.radii.shape != (self.n_particles,):
            raise InputError("radii must have one entry per particle", key="radii",
                             value=self.radii.shape, allowed=f"shape ({self.n_particles},)")
        self.d_mean = 2.0 * float(self.radii.mean())
        self.mu, self.k_t, self.c_r = float(mu), k_t, float(c_r)
        self.n_bins = int(n_bins)
        self.theta_edges = dirn.theta_edges(self.n_bins)
        self.g_max = 0.5 * self.d_mean if g_max is None else float(g_max)
        if not self.g_max > 0.0:
            raise InputError("near-neighbour cut-off must be positive", key="g_max",
                             value=g_max, allowed="> 0")
        self.force_edges = np.asarray(dist.FORCE_EDGES if force_edges is None else force_edges)
        ge = (np.linspace(0.0, self.g_max / self.d_mean, 51) if gap_edges is None
              else np.asarray(gap_edges, dtype=float))
        self.gap_edges = ge
        self.chatter_gap = float(opt.chatter_gap)
        self.p0_range, self.rho0_range = float(opt.p0_range), float(opt.rho0_range)
        self.reset()

    def reset(self) -> None:
        """Forget the previous output point (the next record starts the cumulative series)."""
        self._prev: ContactSet | None = None
        self._prev_positions = None
        self._prev_H = None
        self._prev_rattler = None
        self._prev_fn_bin = None
        self._prev_theta = None
        self._chatter = ChatterFilter()
        self._cum = {k: np.zeros(3) for k in ("fabric_e_path", "fabric_p_path",
                                               "fabric_d_gain_path", "fabric_d_loss_path")}
        self._counts = {k: 0 for k in ("n_gained_path", "n_lost_path", "n_gained_path_rattler",
                                       "n_lost_path_rattler", "n_chatter")}
        self._gross = [0, 0]
        self._net: NetTracker | None = None
        self._rattler0 = None
        self._theta0 = None

    def state_dict(self) -> tuple[dict, dict]:
        """What survives between output points, for an exact restart: (arrays, JSON attrs).

        Arrays: the previous output's contacts and what was measured there (``prev_``), the
        chatter filter's pending contacts (``chatter_``), the cumulative fabric parts
        (``cum_``), the net tracker's state (``net_``) and the rattlers of output 0."""
        from granfab_dem.checkpoint import prefixed, record_arrays

        arrays: dict = {}
        if self._prev is not None:
            arrays.update(prefixed("prev_", record_arrays(self._prev)))
            arrays.update(prev_positions=self._prev_positions, prev_H=self._prev_H,
                          prev_rattler=self._prev_rattler, prev_fn_bin=self._prev_fn_bin)
        arrays.update(prefixed("chatter_", self._chatter.state_dict()))
        arrays.update(prefixed("cum_", self._cum))
        if self._net is not None:
            arrays.update(prefixed("net_", self._net.state_dict()))
            arrays["net_rattler0"] = self._rattler0
        attrs = {"has_prev": self._prev is not None, "counts": dict(self._counts),
                 "gross": list(self._gross)}
        return {k: np.array(v, copy=True) for k, v in arrays.items()}, attrs

    def load_state(self, arrays: dict, attrs: dict) -> None:
        """Restore what :meth:`state_dict` saved (bitwise). A checkpoint written before the
        net tracker had its own state holds output 0's contacts as ``net0_<field>``."""
        from granfab_dem.checkpoint import prefixed, record_from, unprefixed

        self.reset()
        if attrs["has_prev"]:
            self._prev = record_from(ContactSet, unprefixed("prev_", arrays))
            self._prev_positions = np.array(arrays["prev_positions"])
            self._prev_H = np.array(arrays["prev_H"])
            self._prev_rattler = np.array(arrays["prev_rattler"])
            self._prev_fn_bin = np.array(arrays["prev_fn_bin"])
            self._prev_theta = micro.fold_angle(self._prev.normal)
        self._chatter.load_state(unprefixed("chatter_", arrays))
        for name in self._cum:
            self._cum[name] = np.array(arrays["cum_" + name])
        self._counts = {k: int(v) for k, v in attrs["counts"].items()}
        self._gross = [int(v) for v in attrs["gross"]]
        if "net_slid" in arrays:
            net = {**prefixed("first_", unprefixed("net0_", arrays)), **unprefixed("net_", arrays)}
            self._net = NetTracker.from_state(net, self.n_particles)
            self._rattler0 = np.array(arrays["net_rattler0"])
            self._theta0 = micro.fold_angle(self._net.first.normal)

    def edges(self) -> dict:
        """Fixed ``/hist/`` edges: ``theta_edges`` (B+1), ``force_edges``, ``gap_edges``."""
        return {"theta_edges": self.theta_edges.copy(), "force_edges": self.force_edges.copy(),
                "gap_edges": self.gap_edges.copy()}

    def record(
        self, cs: ContactSet, positions, H, *, n_made: int | None = None,
        n_broken: int | None = None,
    ) -> tuple[dict, dict]:
        """Microstatistics at one output point.

        Args:
            cs: the current contact set (``slip`` accumulated since the previous output).
            positions: (N, 2) particle centres [m] (wrapped or unwrapped).
            H: (2, 2) cell matrix [m]; the area is ``det H``.
            n_made, n_broken: optional gross (per-step event) counts of contacts made and
                broken since the previous output, from the engine; accumulated into the series
                ``n_made_steps`` and ``n_broken_steps``.

        Returns:
            ``(series, hist)`` dicts keyed by run-file names (:data:`SERIES_NAMES`,
            :data:`HIST_NAMES`); scalars as Python numbers, tensors as (3,) Voigt arrays.
        """
        positions = np.array(positions, dtype=float)
        H = np.array(H, dtype=float)
        area = abs(float(np.linalg.det(H)))
        if positions.shape != (self.n_particles, 2):
            raise InputError("positions must be (N, 2)", key="positions", value=positions.shape,
                             allowed=f"({self.n_particles}, 2)")
        B = self.n_bins
        series: dict = {}
        hist: dict = {}

        stress, stress_n, stress_t = micro.love_weber_stress(cs, area)
        p, q = micro.p_q(stress)
        Z, Z_m, n_r, rattler = micro.coordination(cs, self.n_particles)
        F, a_c, theta_c = micro.fabric(cs)
        f0, a_n, theta_n, a_t, theta_t = micro.force_anisotropy(cs, a_c, theta_c)
        series.update(
            stress=stress, stress_n=stress_n, stress_t=stress_t, p=p, q=q,
            solid_fraction=micro.solid_fraction(self.radii, area), n_contacts=cs.n, Z=Z,
            Z_m=Z_m, n_rattlers=n_r, fabric=F, a_c=a_c, theta_c=theta_c, f0=f0, a_n=a_n,
            theta_n=theta_n, a_t=a_t, theta_t=theta_t,
            omega_n=micro.normal_share(stress, stress_n), mean_branch=micro.mean_branch(cs),
            sliding_fraction=micro.sliding_fraction(cs),
        )

        theta = micro.fold_angle(cs.normal)
        hist["contacts_dir"] = dirn.direction_counts(theta, B)
        ni, nj, ng, nn = dirn.near_pairs(positions, self.radii, H, self.g_max)
        hist["neighbours_dir"] = dirn.direction_counts(micro.fold_angle(nn), B)
        hist["force_pdf"] = dist.force_pdf(cs.fn_elastic, self.force_edges)
        hist["force_p0_dir"] = dist.force_p0_by_direction(theta, cs.fn_elastic, B,
                                                          x_max=self.p0_range)
        hist["gap_pdf"] = dist.gap_pdf(ng / self.d_mean, self.n_particles, self.gap_edges)
        fit = dist.force_p0(cs.fn_elastic, x_max=self.p0_range)
        series.update(force_p0=fit.value, force_p0_lo=fit.lo, force_p0_hi=fit.hi)
        gfit = dist.gap_rho0(ng / self.d_mean, self.n_particles, h_max=self.rho0_range)
        series.update(gap_rho0=gfit.value, gap_rho0_lo=gfit.lo, gap_rho0_hi=gfit.hi)

        nF, nG = len(self.force_edges) - 1, len(self.gap_edges) - 1
        zeros_b = np.zeros(B)
        interval = dict(gained_dir=zeros_b, lost_dir=zeros_b.copy(), dfn_mean_dir=zeros_b.copy(),
                        dfn_std_dir=zeros_b.copy(), force_at_loss=np.zeros(nF),
                        gap_at_gain=np.zeros(nG))
        plastic_fraction = 0.0
        if self._prev is not None:
            interval, plastic_fraction = self._interval(cs, positions, H, rattler, theta)
        hist.update(interval)
        series["plastic_fraction"] = plastic_fraction
        series.update({k: v.copy() for k, v in self._cum.items()})
        series.update(self._counts)
        self._record_net(cs, rattler, theta, series, hist)
        if n_made is not None or n_broken is not None:
            if self._prev is not None:
                self._gross[0] += int(n_made or 0)
                self._gross[1] += int(n_broken or 0)
            series.update(n_made_steps=self._gross[0], n_broken_steps=self._gross[1])

        self._prev = cs
        self._prev_positions = positions
        self._prev_H = H
        self._prev_rattler = rattler
        self._prev_theta = theta
        fe_mean, _ = dirn.direction_mean_std(theta, cs.fn_elastic, B)
        self._prev_fn_bin = fe_mean
        return series, hist

    def _record_net(self, cs, rattler, theta, series, hist) -> None:
        """Net bookkeeping against output 0 (module docstring); ``theta``: the folded angles
        of ``cs.normal``."""
        if self._net is None:
            self._net = NetTracker(cs, self.n_particles)
            self._rattler0 = rattler
            self._theta0 = theta
        ns = self._net.update(cs, mu=self.mu, k_t=self.k_t, c_r=self.c_r)
        first = self._net.first
        rat = self._rattler0 | rattler
        series.update(
            fabric_e=ns.dphi_e, fabric_p=ns.dphi_p, fabric_d_gain=ns.dphi_gain,
            fabric_d_loss=ns.dphi_loss, n_gained=int(ns.gained.size), n_lost=int(ns.lost.size),
            n_gained_rattler=int(np.count_nonzero(rat[cs.i[ns.gained]] | rat[cs.j[ns.gained]])),
            n_lost_rattler=int(np.count_nonzero(rat[first.i[ns.lost]] | rat[first.j[ns.lost]])),
        )
        hist["gained_dir_net"] = dirn.direction_counts(theta[ns.gained], self.n_bins)
        hist["lost_dir_net"] = dirn.direction_counts(self._theta0[ns.lost], self.n_bins)

    def _interval(self, cs, positions, H, rattler, theta):
        """Events and interval histograms between the stored output point and ``cs``
        (``theta``: the folded angles of ``cs.normal``; the stored point's are kept, as the
        angle of a contact is the same whichever contacts it is folded with)."""
        prev = self._prev
        B = self.n_bins
        overlap = float(prev.overlap.mean()) if prev.n else 0.0  # scale of the lost ones
        ev = interval_events(
            prev, cs, self.n_particles, self._chatter, positions, self.radii, H,
            h_tol=self.chatter_gap * overlap, mu=self.mu, k_t=self.k_t, c_r=self.c_r,
        )
        self._cum["fabric_e_path"] += ev.dphi_e
        self._cum["fabric_p_path"] += ev.dphi_p
        self._cum["fabric_d_gain_path"] += ev.dphi_gain
        self._cum["fabric_d_loss_path"] += ev.dphi_loss
        rat = self._prev_rattler | rattler
        lost, gained = ev.lost, ev.gained
        self._counts["n_gained_path"] += ev.d_gained
        self._counts["n_lost_path"] += ev.d_lost
        self._counts["n_chatter"] += ev.n_chatter
        self._counts["n_gained_path_rattler"] += int(np.count_nonzero(rat[cs.i[gained]]
                                                                      | rat[cs.j[gained]]))
        self._counts["n_lost_path_rattler"] += int(np.count_nonzero(rat[prev.i[lost]]
                                                                    | rat[prev.j[lost]]))

        th_lost = self._prev_theta[lost]
        th_gain = theta[gained]
        out = {"gained_dir": dirn.direction_counts(th_gain, B),
               "lost_dir": dirn.direction_counts(th_lost, B)}
        d = ev.split.diff
        th_pers = self._prev_theta[d.persist_prev]
        dfn = cs.fn_elastic[d.persist_cur] - prev.fn_elastic[d.persist_prev]
        out["dfn_mean_dir"], out["dfn_std_dir"] = dirn.direction_mean_std(th_pers, dfn, B)
        # force just before loss, relative to its direction's mean at that output
        kb = np.clip(np.floor(th_lost * (B / np.pi)).astype(np.int64), 0, B - 1)
        ref = self._prev_fn_bin[kb]
        xi = np.where(ref > 0.0, prev.fn_elastic[lost] / np.where(ref > 0.0, ref, 1.0), 0.0)
        out["force_at_loss"] = np.histogram(xi, bins=self.force_edges)[0].astype(float)
        # gap just before gain, at the previous output's positions and cell
        if gained.size:
            g, _ = min_image_gaps(cs.i[gained], cs.j[gained], self._prev_positions, self.radii,
                                  self._prev_H)
            out["gap_at_gain"] = np.histogram(g / self.d_mean, bins=self.gap_edges)[0].astype(
                float)
        else:
            out["gap_at_gain"] = np.zeros(len(self.gap_edges) - 1)
        n_pers = d.persist_prev.size
        plastic_fraction = float(ev.split.plastic.sum()) / n_pers if n_pers else 0.0
        return out, plastic_fraction
