"""granfab.driver.codegen: a law whose kernels cannot be imported by name is bound after import,
and then no function of its driver module may use numba's on-disk cache."""

from __future__ import annotations

from pathlib import Path

from numba import njit

from granfab.driver.codegen import kernels_for
from granfab.laws import get_law

_FROZEN = get_law("frozen")


def _local_rate_kernel():
    inner = _FROZEN.rate_kernel

    @njit
    def rate(params, y, deps, dsig, stress_given, out):
        return inner(params, y, deps, dsig, stress_given, out)

    return rate


class _LocalFrozen(type(_FROZEN)):
    name = "frozen_local_kernel"
    _kernel = _local_rate_kernel()

    @property
    def rate_kernel(self):
        return self._kernel


def test_attribute_bound_law_compiles_without_cache():
    mod = kernels_for(_LocalFrozen())
    text = Path(mod.__file__).read_text()
    assert "cache=True" not in text
    assert text.count("cache=False") >= 20  # every decorator form, inlined helpers included


def test_importable_law_keeps_the_cache():
    text = Path(kernels_for(get_law("frozen")).__file__).read_text()
    assert "cache=False" not in text


def test_an_explicit_integrator_compiles_only_its_family():
    from granfab.driver import drive
    from granfab.driver.paths import drained_biaxial

    card = {"K": 4.0e7, "G": 3.0e7}, {"stress": [1.0e5, 1.0e5, 0.0]}
    res = drive(_FROZEN, drained_biaxial(axial_strain=1e-4, steps=5), "rk4", params=card[0],
                initial=card[1])
    mod = kernels_for(_FROZEN, "explicit")
    assert "EXPLICIT_METHODS, OTHER_METHODS = True, False" in Path(mod.__file__).read_text()
    # what rk4 needs was compiled (here, or loaded from numba's disk cache when another test
    # process compiled it first: the entry point then holds the code and the helpers it inlined
    # keep no signatures of their own) ...
    assert mod.drive_point.signatures
    assert not mod.backward_euler.signatures  # ... and the other family's code never was
    assert not mod.adaptive_segment.signatures
    # (the error norm is not the module's own: granfab.driver.numerics compiles it once for
    # every law, so another test's adaptive drive in this process may have compiled it)
    assert mod.sloan_error.py_func.__module__ == "granfab.driver.numerics"
    assert res.success and len(res.y) == 6
    other = kernels_for(_FROZEN, "other")
    assert other is not mod and "= False, True" in Path(other.__file__).read_text()
