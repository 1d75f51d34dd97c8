"""Make the runs outside the reference family that the family's card is checked on.

Each scene ``dem/reference/outside/<name>.toml`` differs from the family in one way the card was
not calibrated on (preparation protocol, unit system and particle number, an intermediate
friction and stiffness); ``dem/reference/biaxial_dense.h5`` and ``biaxial_loose.h5`` (N = 4000)
are two more. Exact procedure, from the repository root::

    NUMBA_NUM_THREADS=1 nice python dem/reference/make_outside.py

It runs ``granfab dem run`` on each scene and repacks the result like the family's
(``make_family.py``) into ``dem/reference/outside/<name>.h5``; existing files are kept.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from make_reference import repack  # noqa: E402  (a sibling script)

OUTSIDE = HERE / "outside"


def main() -> None:
    for scene in sorted(OUTSIDE.glob("*.toml")):
        final = scene.with_suffix(".h5")
        if final.exists():
            print(f"{scene.stem}: kept")
            continue
        raw = Path(tempfile.gettempdir()) / f"granfab_outside_{scene.stem}.h5"
        t0 = time.time()
        subprocess.run([sys.executable, "-m", "granfab.cli.main", "dem", "run", str(scene),
                        "-o", str(raw), "--no-progress"], check=True)
        repack(raw, final)
        raw.unlink()
        print(f"{scene.stem}: {time.time() - t0:.0f} s, {final.stat().st_size / 1e6:.2f} MB",
              flush=True)


if __name__ == "__main__":
    main()
