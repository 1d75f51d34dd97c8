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
