"""Tail probabilities and quantiles of the chi-square, normal and F distributions, from
:mod:`scipy.special` (which :mod:`scipy.optimize` loads anyway): the same functions
:mod:`scipy.stats` evaluates, without the second or more that importing :mod:`scipy.stats`
costs a command. Arrays broadcast as numpy's ufuncs do."""

from __future__ import annotations

import scipy.special


def chi2_upper_quantile(tail, dof):
    """The ``x`` with ``P(chi2_dof > x) = tail`` (``scipy.stats.chi2.isf``)."""
    return scipy.special.chdtri(dof, tail)


def chi2_median(dof):
    """The median of the chi-square distribution of ``dof`` degrees of freedom."""
    return scipy.special.chdtri(dof, 0.5)


def chi2_tail(x, dof):
    """``P(chi2_dof > x)`` (``scipy.stats.chi2.sf``)."""
    return scipy.special.chdtrc(dof, x)


def normal_upper_quantile(tail):
    """The ``z`` with ``P(N(0, 1) > z) = tail`` (``scipy.stats.norm.isf``)."""
    return -scipy.special.ndtri(tail) + 0.0  # + 0.0: no -0 at tail 0.5


def f_upper_quantile(tail, dfn, dfd):
    """The ``x`` with ``P(F_(dfn, dfd) > x) = tail`` (``scipy.stats.f.isf``)."""
    return scipy.special.fdtri(dfn, dfd, 1 - tail)
