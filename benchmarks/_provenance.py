"""What every benchmark line records about where it ran: the git revision of the checkout."""

from __future__ import annotations

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def git_rev() -> str:
    """The short revision of the checkout holding the benchmarks ("" without git)."""
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, cwd=ROOT, check=False)
        return out.stdout.strip()
    except OSError:
        return ""
