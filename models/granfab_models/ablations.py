"""``loss_only`` and ``gain_only``: the grid law with one mechanism switched off (ablations).

They are configurations of :class:`~granfab_models.loss_gain.LossGainLaw`, not copies: the same
kernels run with the gain (or loss) bit of the option word cleared, and the parameters of the
missing mechanism are not accepted.
"""

from __future__ import annotations

from granfab_models.loss_gain import LossGainLaw


class LossOnlyLaw(LossGainLaw):
    """Contact losses only (no gains): the drained-biaxial benchmark's setting."""

    name = "loss_only"
    description = "ablation of loss_gain: contact losses only, no gains"
    mechanisms = ("losses",)


class GainOnlyLaw(LossGainLaw):
    """Contact gains only (no losses): the structure changes only by new contacts."""

    name = "gain_only"
    description = "ablation of loss_gain: contact gains only, no losses"
    mechanisms = ("gains",)
    option_doc = {k: v for k, v in LossGainLaw.option_doc.items() if k not in ("pdf", "closure")}
