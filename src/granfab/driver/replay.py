"""Replay of a failure case: rerun the one failed step a case file holds.

The case format is :mod:`granfab.driver.cases`. Replaying drives
(:func:`granfab.driver.run.drive`), so this module sits above the drive, which writes the cases.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from granfab.driver.card import DriveCard
from granfab.driver.cases import case_law, case_path, read_case
from granfab.driver.run import drive


def replay_case(file: str | Path, integrator: str | None = None, **options: Any):
    """Rerun the failed step of a case file; returns the DriveResult (``check=False``)."""
    data = read_case(file)
    law = case_law(data, str(file))
    spec = dict(data["integrator"])
    name = spec.pop("name")
    spec = {k: v for k, v in spec.items() if k not in ("atol", "method")} | (
        {k: spec[k] for k in ("atol", "method") if k in spec and name == "reference"})
    spec.update(options)
    card = DriveCard(law, np.array(data["params"], float), np.array(data["state"], float),
                     data.get("model_card", ""), str(file))
    return drive(card, case_path(data), integrator or name, check=False,
                 **({} if integrator else spec))
