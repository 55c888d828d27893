"""No silent local minimum: a fit that stopped short of what a complete convention reaches
is restarted from the proportional pilot's fit (:mod:`.pilot`).

Two tests decide it. For a complete lower-pair convention fitted without held model
parameters, priors or constraints, the *stationarity* test: complete conventions describe
the same robots (the seed's equivalence), so at a minimum of one of them the pilot, which is
proportional everywhere, cannot lower the chi-square either; one Gauss-Newton step of the
pilot from the fitted robot (:func:`~.pilot.stationarity_gain`) that would lower it beyond the
:data:`~.solve.SIGNIFICANCE` quantile of one degree of freedom says the fit stopped where its
parameters are singular (CPC's ``b`` near its pole, DH at nearly parallel axes) or in a local
minimum. For every other model (non-geometric and higher-pair models, a user's fixed
parameters) the *stall* test: a chi-square beyond its quantile for the stated noise.

Either way the pilot fits the same readings, first from the nominal robot, then, if that does
not beat the fit, from the fitted robot; its robot is converted by the model's ``from_screw``
(a model of non-geometric or higher-pair errors starts its own terms at zero) with the user's
fixed parameters kept at their values, and the model's fit from there is kept only if it
lowers the chi-square significantly.
"""

from __future__ import annotations

import numpy as np

from kinmodels.calibration.pilot import pilot_start, stationarity_gain
from kinmodels.calibration.quantiles import chi2_upper_quantile
from kinmodels.calibration.solve import (
    SIGNIFICANCE,
    fit_from,
    residual_variance,
    significantly_better,
    stalled,
)


def complete_convention(model, structure) -> bool:
    """Whether ``model`` in ``structure`` is a lower-pair convention of the joint readings
    alone, as it declares itself (:attr:`~kinmodels.model.Model.category` ``"lower-pair"``,
    not a higher-pair or non-geometric model, and no
    :meth:`~kinmodels.model.Model.required_inputs`): such conventions are complete, and all
    describe the same robots."""
    return model.category == "lower-pair" and not model.required_inputs(structure)


def certifiable(model, structure, fixed_model: bool, priors_on_model: bool,
                lower_pair: bool) -> bool:
    """Whether the stationarity test applies: a complete lower-pair convention
    (:func:`complete_convention`), no model parameter held by the user, no prior on one, no
    constraint rows."""
    return complete_convention(model, structure) and not (fixed_model or priors_on_model
                                                          or lower_pair)


def restart_if_stuck(model, structure, nominal, problem, fit, stages, scales, extra, f_scale,
                     max_nfev, certify: bool):
    """``(fit, note)``: the fit kept (``fit`` or a restarted one) and, for a restart, the
    sentence saying so (``None`` otherwise). ``fit`` is ``model``'s (in ``structure``, from
    the ``nominal`` chain) of ``problem`` in ``stages``, with ``scales``, ``extra`` rows,
    ``f_scale`` and ``max_nfev`` as :func:`~.solve.fit_from`'s; ``certify``: whether the
    stationarity test applies (:func:`certifiable`), else the stall test decides."""
    if nominal is None:
        return fit, None
    variance = residual_variance(fit.sol, len(fit.chosen))
    threshold = chi2_upper_quantile(SIGNIFICANCE, 1) * variance
    gain = None
    if certify:
        candidates = [i for stage in stages for i in stage]
        gain = stationarity_gain(model, structure, nominal, problem, fit.x, candidates)
    if gain is not None:
        stuck = gain > threshold
    else:
        stuck = stalled(fit.sol, problem.equations, len(fit.chosen))
    if not stuck:
        return fit, None

    def fitter(*args):
        return fit_from(*args, "linear", f_scale, max_nfev)

    nominal_start = fit.x.copy()
    nominal_start[:problem.k] = fit.start[:problem.k]  # the nominal robot, the fit's frames
    for origin in (nominal_start, fit.x):
        start = pilot_start(model, structure, nominal, problem, origin, stages, fitter)
        if start is None:
            continue
        other = fit_from(problem, start, stages, scales, extra, "linear", f_scale, max_nfev)
        if significantly_better(other, fit):
            why = (f"one step of a proportional model from its robot would lower the "
                   f"chi-square by {gain / variance:.3g} times the residual variance"
                   if gain is not None else
                   f"it stalled at {np.sqrt(variance):.3g} times the stated noise")
            return other, (f"the fit stopped short of the best robot ({why}); it was "
                           "restarted from a proportional pilot fit converted to "
                           f"{model.name!r} (docs/calibration.md)")
    return fit, None
