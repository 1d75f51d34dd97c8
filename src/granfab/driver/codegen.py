"""Per-law driver modules: the kernel template with the law's kernels bound in, cached on disk.

Why: numba specialises a function on every dispatcher passed to it as an argument, and such a
specialisation is never served from numba's on-disk cache (it is a "dynamic global"; checked on
numba 0.68 — ``cache_hits`` stays empty across processes). Calling the law through a module
global instead compiles and caches normally. So :func:`kernels_for` writes a copy of
:mod:`granfab.driver._kernels` whose one ``LAW-BINDING`` import line names the law's kernels,
imports it, and hands back the module. The file name carries a hash of the template and of the
law kernels' sources (the whole package defining each kernel, and granfab's theory, law protocol
and driver stubs), so a change to any of them gives a new file and a fresh numba cache (numba's
own invalidation looks only at the file it caches).

Kernels that cannot be imported by module and name (defined inside a function, say) are bound
as module attributes after import, and that copy is compiled without numba's cache.

The folder is ``$GRANFAB_KERNEL_DIR`` or ``$XDG_CACHE_HOME/granfab/driver`` (``~/.cache``).
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import sys
import tempfile
from functools import lru_cache
from pathlib import Path
from types import ModuleType

from granfab_dem.cachedirs import cache_folder

from granfab.driver import _kernels, _stub, butcher, methods, numerics

BINDING_MARK = "# LAW-BINDING"
NRT_MARK = "# LAW-NRT"
METHODS_MARK = "# LAW-METHODS"
#: integrator families a driver module can be compiled for: (explicit fixed-step, the others)
FAMILIES = {"all": (True, True), "explicit": (True, False), "other": (False, True)}


def kernel_dir() -> Path:
    """Where generated driver modules go (created on demand; :mod:`granfab_dem.cachedirs`)."""
    return cache_folder("driver", env_is_folder=True)


def _address(fn) -> tuple[str, str] | None:
    """(module, name) under which ``fn`` can be imported, or None."""
    py = getattr(fn, "py_func", None)
    if py is None:
        return None
    mod, name = py.__module__, py.__qualname__
    if "." in name or "<" in name:
        return None
    try:
        module = sys.modules.get(mod) or importlib.import_module(mod)
    except ImportError:
        return None
    return (mod, name) if getattr(module, name, None) is fn else None


def _package_sources(module_name: str) -> list[Path]:
    """Every source file of the top-level package that defines ``module_name``."""
    top = module_name.split(".")[0]
    module = sys.modules.get(top) or importlib.import_module(top)
    files = getattr(module, "__file__", None)
    if not files:
        return []
    root = Path(files).resolve().parent
    if Path(files).name != "__init__.py":
        return [Path(files)]
    # a plugin template shipped inside a package is not code its kernels can reach
    return sorted(f for f in root.rglob("*.py") if "_template" not in f.relative_to(root).parts)


def _granfab_kernel_sources() -> list[Path]:
    """The files of granfab that compiled law code can reach: the theory kernels, the law
    protocol (and its borrow helper), the driver's stubs and the modules the template imports
    (numerical helpers, tableaux, method codes). The template itself is hashed as text; the
    command line, calibration, io... are not, so editing them keeps the cache."""
    root = Path(_stub.__file__).resolve().parents[1]
    return [*sorted((root / "theory").rglob("*.py")), *sorted((root / "laws").rglob("*.py")),
            *(Path(m.__file__).resolve() for m in (_stub, numerics, butcher, methods))]


def _source_digest(fn) -> str:
    """Digest of the sources a law kernel can depend on.

    numba's disk cache does not notice a change in a function that a cached function calls, so
    the generated module's name must change whenever any of them can have changed: the whole
    package that defines the kernel, plus granfab's kernel sources (theory kernels, law
    protocol: :func:`_granfab_kernel_sources`).
    """
    try:
        module_name = fn.py_func.__module__
    except AttributeError:
        return "nosource"
    files = _granfab_kernel_sources()
    if module_name.split(".")[0] != "granfab":
        files = _package_sources(module_name) + files
    else:  # a kernel of granfab's own: its module too
        own = getattr(sys.modules.get(module_name), "__file__", None)
        files = ([Path(own).resolve()] if own else []) + files
    digest = hashlib.sha256()
    for path in files:
        digest.update(str(path.name).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def _binding(rate, tangent, jacobian, outputs=None) -> tuple[str, bool]:
    lines = []
    importable = True
    for fn, alias, missing in (
        (rate, "law_rate", None),
        (tangent, "law_tangent", "no_tangent"),
        (jacobian, "law_jacobian", "no_jacobian"),
        (outputs, "law_outputs", "no_outputs"),
    ):
        if fn is None:
            lines.append(f"from granfab.driver._stub import {missing} as {alias}")
            continue
        addr = _address(fn)
        if addr is None:
            importable = False
            lines.append(f"{alias} = None  # bound after import")
        else:
            lines.append(f"from {addr[0]} import {addr[1]} as {alias}")
    return "\n".join(lines), importable


def _template_text() -> str:
    return Path(_kernels.__file__).read_text()


def family(method_id: int) -> str:
    """The smallest :data:`FAMILIES` entry that compiles integrator ``method_id``."""
    return "explicit" if method_id in methods.EXPLICIT else "other"


@lru_cache(maxsize=64)
def _generate(rate, tangent, jacobian, outputs=None, allocates=True,
              methods: str = "all") -> ModuleType:
    template = _template_text()
    binding, importable = _binding(rate, tangent, jacobian, outputs)
    lines = template.splitlines(keepends=True)
    explicit, other = FAMILIES[methods]
    for mark, replacement in ((BINDING_MARK, binding), (NRT_MARK, f"STAGE_NRT = {allocates}"),
                              (METHODS_MARK,
                               f"EXPLICIT_METHODS, OTHER_METHODS = {explicit}, {other}")):
        marked = [i for i, ln in enumerate(lines) if mark in ln]
        if len(marked) != 1:
            raise RuntimeError(f"the driver kernel template must have exactly one {mark} line")
        lines[marked[0]] = replacement + "\n"
    text = "".join(lines)
    if not importable:
        text = text.replace("@njit(cache=True", "@njit(cache=False")
    digest = hashlib.sha256()
    digest.update(text.encode())
    for fn in (rate, tangent, jacobian, outputs):
        if fn is not None:
            digest.update(_source_digest(fn).encode())
    if not importable:
        digest.update(str(id(rate)).encode())
    tag = digest.hexdigest()[:20]
    header = (
        f'"""Generated by granfab.driver.codegen from granfab/driver/_kernels.py; do not edit.\n\n'
        f"Law kernels: {binding.replace(chr(10), '; ')}\nStage reference counting: {allocates}\n"
        f"Integrators: {methods}\n"
        f"Digest: {tag}\n\"\"\"\n"
    )
    text = header + text.split('"""', 2)[2].lstrip("\n")
    folder = kernel_dir()
    name = f"granfab_drv_{tag}"
    path = folder / f"{name}.py"
    if not path.exists() or path.read_text() != text:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{name}.", suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    if not importable:
        module.law_rate = rate
        module.law_tangent = tangent if tangent is not None else _stub.no_tangent
        module.law_jacobian = jacobian if jacobian is not None else _stub.no_jacobian
        module.law_outputs = outputs if outputs is not None else _stub.no_outputs
    return module


def kernels_for(law, methods: str = "all") -> ModuleType:
    """The compiled driver module for an :class:`~granfab.laws.EvolutionLaw` instance.

    Its per-stage functions are compiled without numba's reference counting when the law's
    rate and tangent kernels are marked :func:`~granfab.laws.allocation_free` (then
    :attr:`~granfab.laws.EvolutionLaw.kernels_allocate` is False). ``methods`` (a key of
    :data:`FAMILIES`, :func:`family` of an integrator) limits the integrators compiled in:
    ``"explicit"`` (forward Euler, Heun, RK4) compiles about half the code of ``"all"``; a
    module must only be called with a method of its family.
    """
    if methods not in FAMILIES:
        raise ValueError(f"methods must be one of {sorted(FAMILIES)}, not {methods!r}")
    # only backward Euler calls the Jacobian: without it, two laws that differ in their Jacobian
    # alone (a closure option, say) share one explicit module and one compile
    jacobian = law.jacobian_kernel if FAMILIES[methods][1] else None
    return _generate(law.rate_kernel, law.tangent_kernel, jacobian,
                     getattr(law, "output_kernel", None),
                     bool(getattr(law, "kernels_allocate", True)), methods)
