"""The contact-law seam: what a contact law declares, and the registry of the engine's laws.

A contact law (after the sub-model idea of LAMMPS's GRANULAR package) is a small object that
declares

* ``name``: the value of ``[contact] law`` in a scene;
* ``kernel``: ``(module, function)`` of its compiled force kernel, with the one signature the
  step calls, ``f(params, pair, hist, p, overlap, v_n, v_t, dt) -> (fn_elastic, fn, ft,
  sliding, slip, friction_energy)`` (it reads and updates row ``p`` of ``hist`` in place; the
  last value is the energy the Coulomb slide of this step dissipated [J/m]; conventions in
  :mod:`granfab_dem.contact`);
* ``history``: the names of its per-contact history columns, stored as the ``(M, n_hist)``
  array ``ContactTable.hist`` and carried over neighbour rebuilds column-blind;
* ``pair_columns``: the names of its per-pair mixed parameters, the ``(M, n_pair)`` array
  ``ContactTable.pair``, and :meth:`mix` that fills it from the particles of each pair;
* :meth:`params`: its run-wide parameters as the plain tuple the kernel receives (a record);
* :meth:`reference_stiffness`: one normal and one tangential stiffness [Pa] for the time step,
  the preparation drag, the servo's floor and the recorder;
* :meth:`contact_stiffness`: the tangent stiffnesses of the current contacts (the servo's
  affine stiffness estimate);
* :meth:`elastic_energy`: the energy stored in the springs of the current contacts [J/m].

The engine builds a step kernel for each law (:mod:`granfab_dem.lawstep`). The classes live in
the law's own module (:mod:`granfab_dem.contact` for ``linear``,
:mod:`granfab_dem.hertz_mindlin`); this module only names them, so that reading a scene does
not import numba.
"""

from __future__ import annotations

import importlib

#: ``[contact] law`` value -> (module, class) of the law
LAWS: dict[str, tuple[str, str]] = {
    "linear": ("granfab_dem.contact", "LinearLaw"),
    "hertz_mindlin": ("granfab_dem.hertz_mindlin", "HertzMindlinLaw"),
}
LAW_NAMES: tuple[str, ...] = tuple(LAWS)


def contact_law(name: str):
    """The contact law called ``name`` (one of :data:`LAW_NAMES`; the scene has checked it)."""
    module, cls = LAWS[name]
    return getattr(importlib.import_module(module), cls)()
