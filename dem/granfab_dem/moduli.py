"""Tangent moduli from small stress probes, and the homogeneous-strain (Voigt) bounds.

A probe is a small strain increment applied from an equilibrium state (the stiffness closure of
docs/theory.md, "Updates"); the
moduli follow from the stress and strain changes it produces (compression positive, Voigt
``[xx, yy, xy]`` with tensor shear):

* bulk: ``K = dp / d eps_v`` with ``p = (s_xx + s_yy)/2`` and ``eps_v = e_xx + e_yy``;
* shear: ``G = (ds . de) / (2 de . de)`` over the deviatoric parts
  ``ds = ((ds_xx - ds_yy)/2, ds_xy)``, ``de = ((de_xx - de_yy)/2, de_xy)``, so that
  ``dq = 2 G d eps_q`` for a coaxial probe.

The homogeneous-strain moduli of a contact set (docs/theory.md, "SFF relation", isotropic fabric):
``K_HS = m_v <l^2> k_n / 4`` and ``G_HS = m_v <l^2> (k_n + k_t) / 8`` with ``m_v = N_c / A``;
``beta_K = K / K_HS`` and ``beta_G = G / G_HS`` are the reduction factors the laws use.
"""

from __future__ import annotations

import numpy as np

from granfab_dem.contactset import ContactSet
from granfab_dem.errors import InputError


def moduli_from_probe(stress0, strain0, stress1, strain1) -> tuple[float, float]:
    """Tangent bulk and shear moduli ``(K, G)`` [Pa] from a probe's end states (module docstring).

    A probe without volumetric (or deviatoric) strain gives NaN for that modulus rather than a
    division by zero; a probe with no strain at all is an input error.
    """
    ds = np.asarray(stress1, dtype=float) - np.asarray(stress0, dtype=float)
    de = np.asarray(strain1, dtype=float) - np.asarray(strain0, dtype=float)
    if not np.any(de):
        raise InputError("the probe has no strain increment", key="strain", value=de.tolist(),
                         allowed="a non-zero strain change")
    dp = 0.5 * (ds[0] + ds[1])
    d_ev = de[0] + de[1]
    d_s = np.array([0.5 * (ds[0] - ds[1]), ds[2]])
    d_e = np.array([0.5 * (de[0] - de[1]), de[2]])
    scale = float(np.max(np.abs(de)))
    K = float(dp / d_ev) if abs(d_ev) > 1e-12 * scale else float("nan")
    ee = float(d_e @ d_e)
    G = float(d_s @ d_e) / (2.0 * ee) if ee > (1e-12 * scale) ** 2 else float("nan")
    return K, G


def hs_moduli(cs: ContactSet, area: float, k_n: float, k_t: float) -> tuple[float, float]:
    """Homogeneous-strain moduli ``(K_HS, G_HS)`` [Pa] of a contact set (module docstring)."""
    if cs.n == 0:
        return 0.0, 0.0
    m_v = cs.n / float(area)
    l2 = float(np.mean(cs.branch[:, 0] ** 2 + cs.branch[:, 1] ** 2))
    return m_v * l2 * k_n / 4.0, m_v * l2 * (k_n + k_t) / 8.0


def probe_moduli(stress0, strain0, stress1, strain1, cs: ContactSet, area, k_n, k_t) -> dict:
    """``K, G, K_HS, G_HS, beta_K, beta_G`` of one probe, as a dict of floats."""
    K, G = moduli_from_probe(stress0, strain0, stress1, strain1)
    K_hs, G_hs = hs_moduli(cs, area, k_n, k_t)
    return {"K": K, "G": G, "K_HS": K_hs, "G_HS": G_hs,
            "beta_K": K / K_hs if K_hs > 0 else float("nan"),
            "beta_G": G / G_hs if G_hs > 0 else float("nan")}
