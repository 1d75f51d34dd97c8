"""An example granfab law plugin (copy the folder that holds this package to start your own)."""

from granfab.laws import guard_kernel_cache

# the laws' kernels inline the core's theory and helpers: their cache must not outlive an edit
# of those (granfab.laws.guard_kernel_cache)
guard_kernel_cache(__file__)
