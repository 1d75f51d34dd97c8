"""Probe moduli against the homogeneous-strain moduli of an affinely strained contact set."""

from __future__ import annotations

import numpy as np
import pytest
from _micro_synthetic import make_contact_set
from granfab_dem import micro, moduli
from granfab_dem.errors import InputError


def _affine_response(cs, eps, k_n, k_t):
    """Contact forces after an affine strain eps (compression +) with linear springs."""
    E = np.array([[eps[0], eps[2]], [eps[2], eps[1]]])
    n = cs.normal
    t = np.stack([-n[:, 1], n[:, 0]], axis=1)
    ell = np.hypot(cs.branch[:, 0], cs.branch[:, 1])
    En = n @ E.T
    d_fn = k_n * ell * np.einsum("ij,ij->i", n, En)  # overlap grows by l n.E.n
    d_ft = k_t * ell * np.einsum("ij,ij->i", t, En)  # i resists j's slip -l t.E.n
    return cs._replace(fn=cs.fn + d_fn, fn_elastic=cs.fn + d_fn, ft=cs.ft + d_ft)


@pytest.mark.parametrize("eps", [(1e-5, 1e-5, 0.0), (1e-5, -1e-5, 0.0), (0.0, 0.0, 1e-5)])
def test_probe_recovers_hs_moduli_for_affine_response(eps):
    rng = np.random.Generator(np.random.PCG64(4))
    m = 40000
    cs = make_contact_set(rng, 2 * m, m)  # isotropic fabric
    area, k_n, k_t = 1000.0, 1e4, 5e3
    s0, _, _ = micro.love_weber_stress(cs, area)
    s1, _, _ = micro.love_weber_stress(_affine_response(cs, eps, k_n, k_t), area)
    K, G = moduli.moduli_from_probe(s0, np.zeros(3), s1, np.asarray(eps))
    K_hs, G_hs = moduli.hs_moduli(cs, area, k_n, k_t)
    tol = 5.0 / np.sqrt(m)
    if eps[0] + eps[1] != 0.0:
        assert K == pytest.approx(K_hs, rel=tol)
        assert np.isnan(G)
    else:
        assert np.isnan(K)
        assert G == pytest.approx(G_hs, rel=tol)


def test_probe_without_strain_is_an_input_error():
    with pytest.raises(InputError):
        moduli.moduli_from_probe(np.zeros(3), np.zeros(3), np.ones(3), np.zeros(3))
