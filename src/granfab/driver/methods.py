"""The integrator codes the compiled driver branches on, one definition for Python and numba.

:class:`Method` is an IntEnum: the integrator classes (:mod:`granfab.driver.integrators`) name
their scheme by it, and the kernel template (:mod:`granfab.driver._kernels`) compares the
``method`` argument with its members (numba folds them to integer constants). Pass
``int(method)`` to a compiled entry point: an enum member would be a second argument type and a
second compilation.
"""

from __future__ import annotations

from enum import IntEnum


class Method(IntEnum):
    """The schemes: the explicit Runge–Kutta ones (0–2, their tableaux in
    :mod:`granfab.driver.butcher`), Sloan's adaptive modified Euler (3, Heun's tableau with
    error control), backward Euler (4) and the scipy reference (99, never compiled)."""

    FORWARD_EULER = 0
    HEUN = 1
    RK4 = 2
    ADAPTIVE = 3
    BACKWARD_EULER = 4
    REFERENCE = 99


#: the fixed-step explicit schemes (the "explicit" family of :mod:`granfab.driver.codegen`)
EXPLICIT = (Method.FORWARD_EULER, Method.HEUN, Method.RK4)
