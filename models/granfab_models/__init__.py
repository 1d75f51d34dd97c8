"""granfab_models: the built-in evolution-law plugins.

Each law lives in its own module and is registered under the entry-point group ``granfab.laws``
in granfab's ``pyproject.toml``, exactly as a third-party plugin would be. Nothing in the core
imports this package; the registry finds it through the entry points.
"""

from granfab.laws import guard_kernel_cache

# the laws' kernels inline the core's theory and helpers: their cache must not outlive an edit
# of those (granfab.laws.guard_kernel_cache)
guard_kernel_cache(__file__)
