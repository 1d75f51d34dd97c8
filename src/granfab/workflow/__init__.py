"""The main job's steps as functions: what ``granfab demo``, the commands and the tutorial run.

A DEM run gives the truth (:func:`read_dem`); a calibrated card (:func:`calibrate_to_file`) is
driven along a path into a drive file (:func:`drive_to_file`); the drives are held against the
DEM in one figure with their errors (:func:`compare_curves`, the errors of one drive
:func:`drive_metrics`); the integrators' cost against their accuracy is charted on a path
(:func:`work_precision_chart`). :func:`run_demo` chains them on the bundled demo scene. The
command line (:mod:`granfab.cli`) only parses arguments, checks outputs and prints.
"""

from granfab.workflow.demo import bundled_scene, run_demo
from granfab.workflow.reporting import ProgressBar, json_safe
from granfab.workflow.steps import (
    CHECK_STRAINS,
    DemTruth,
    ModelCurve,
    calibrate_to_file,
    card_of,
    compare_curves,
    curve_of_drive_file,
    drive_metrics,
    drive_to_file,
    read_dem,
    work_precision_chart,
)

__all__ = [
    "CHECK_STRAINS",
    "DemTruth",
    "ModelCurve",
    "ProgressBar",
    "bundled_scene",
    "calibrate_to_file",
    "card_of",
    "compare_curves",
    "curve_of_drive_file",
    "drive_metrics",
    "drive_to_file",
    "json_safe",
    "read_dem",
    "run_demo",
    "work_precision_chart",
]
