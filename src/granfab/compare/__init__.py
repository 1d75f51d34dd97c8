"""Model against DEM, and speed against accuracy.

* :mod:`.metrics`: errors of a model curve against a DEM curve, joined on glossary names.
* :mod:`.plots`: model-vs-DEM figures.
* :mod:`.calibrate`: a model card from a DEM run.
* :mod:`.work_precision`: cost against error for integrators and step sizes, with the failures.
"""
