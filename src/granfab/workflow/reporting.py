"""What a long job tells its user: a progress bar on standard error, JSON-safe summaries."""

from __future__ import annotations

import math
import sys
import time

import numpy as np


class ProgressBar:
    """A one-line progress bar on standard error when it is a terminal (a callback
    ``bar(done, total, what)``, as the DEM runner and the preparation call it)."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled and sys.stderr.isatty()
        self.last = 0.0

    def __call__(self, done, total, what: str) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self.last < 0.2:
            return
        self.last = now
        frac = min(1.0, done / total) if total else 0.0
        bar = "#" * int(30 * frac)
        sys.stderr.write(f"\r{what[:30]:<30} [{bar:<30}] {100 * frac:5.1f}%")
        sys.stderr.flush()

    def close(self) -> None:
        """End the bar's line (if it drew one)."""
        if self.enabled and self.last:
            sys.stderr.write("\n")


def json_safe(obj):
    """A copy JSON can write: NaN and infinities become None, numpy scalars Python numbers."""
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    if isinstance(obj, float | np.floating):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj
