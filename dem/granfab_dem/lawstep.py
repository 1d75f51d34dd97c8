"""The step kernel built for a contact law: a copy of :mod:`granfab_dem.step` per law, cached.

Why a copy: numba inlines the law's force kernel into the pair loop only when the step calls it
as a module global; a kernel passed as an argument or captured by a closure makes the step a
specialisation numba never serves from its on-disk cache. So, as the driver does for its laws,
:func:`step_module` writes a copy of ``step.py`` whose one ``CONTACT-LAW`` import line names the
law's kernel, imports it and returns the module. The linear law is the one ``step.py`` binds
itself: it gets :mod:`granfab_dem.step` unchanged.

The file name carries the engine's source digest (the one run files record,
:func:`granfab_dem.sourcedigest.engine_digest`), so an edit anywhere in the engine (the law's
kernel, the step) gives a new file and a fresh numba cache (numba's own invalidation looks only
at the file it caches). The folder is ``$GRANFAB_KERNEL_DIR/dem`` or
``$XDG_CACHE_HOME/granfab/dem`` (``~/.cache``), else the temporary folder.
"""

from __future__ import annotations

import importlib.util
import os
import sys
import tempfile
from functools import lru_cache
from pathlib import Path
from types import ModuleType

from granfab_dem import step
from granfab_dem.cachedirs import cache_folder
from granfab_dem.sourcedigest import engine_digest

BINDING = "from granfab_dem.contact import linear_force as contact_force  # CONTACT-LAW"


def _kernel_dir() -> Path:
    return cache_folder("dem")


def step_text(module: str, function: str) -> str:
    """The source of :mod:`granfab_dem.step` with its contact law bound to ``module.function``."""
    text = Path(step.__file__).read_text(encoding="utf-8")
    if text.count(BINDING) != 1:
        raise RuntimeError("granfab_dem/step.py must hold the CONTACT-LAW import line once")
    return text.replace(BINDING, f"from {module} import {function} as contact_force"
                                 "  # CONTACT-LAW")


@lru_cache(maxsize=8)
def _generate(module: str, function: str, label: str) -> ModuleType:
    name = f"granfab_dem_step_{label}_{engine_digest()}"
    if name in sys.modules:
        return sys.modules[name]
    path = _kernel_dir() / f"{name}.py"
    if not path.exists():  # never rewrite: numba's cache index is keyed on the file's mtime
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(step_text(module, function))
        try:
            os.link(tmp, path)  # create only if absent: a concurrent process may have won
        except FileExistsError:
            pass
        except OSError:  # no hard links on this file system
            os.replace(tmp, path)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def step_module(law) -> ModuleType:
    """The step module whose ``advance`` calls ``law``'s force kernel (see the docstring)."""
    module, function = law.kernel
    if f"from {module} import {function} as contact_force" in BINDING:
        return step
    return _generate(module, function, law.name)
