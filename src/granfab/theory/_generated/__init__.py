"""Generated numba kernels (see granfab.theory.generate). Do not edit."""
