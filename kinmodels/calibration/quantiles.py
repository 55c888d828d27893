"""Tail probabilities and quantiles of the chi-square, normal and F distributions, in numpy
and the standard library: the values :mod:`scipy.stats` gives, without the tenths of a
second that importing scipy costs a command. The chi-square and normal functions broadcast
arrays as numpy's ufuncs do (the F quantile takes numbers); chi-square degrees of freedom are
whole numbers, as every test of a fit has (others are a ParameterError).

- Chi-square of ``k`` degrees of freedom: ``P(X > x) = Q(k/2, x/2)``, the regularised upper
  incomplete gamma function, which for whole and half-whole ``a`` is a finite sum
  (Abramowitz and Stegun 6.5.13 and 26.4.4-5): ``Q(a, y) = e^-y sum_{i<a} y^i / i!`` for
  whole ``a``, ``erfc(sqrt y) + e^-y sum_{i<a-1/2} y^(i+1/2) / Gamma(i+3/2)`` otherwise.
- F of ``(m, n)`` degrees of freedom: ``P(F > x) = I_w(n/2, m/2)``, ``w = n / (n + m x)``,
  the regularised incomplete beta function by its continued fraction (Abramowitz and
  Stegun 26.5.8, evaluated by Lentz's method).
- The normal quantile: :meth:`statistics.NormalDist.inv_cdf` (Wichura's AS 241, 1e-16).
- Quantiles invert the tails by Newton's method on the logarithm of the tail, kept inside a
  bracket that bisection shrinks when a step would leave it: the upper tail up to 1/2, the
  lower one (``P(a, y)`` by its own series, A&S 6.5.29; ``I_(1-w)(m/2, n/2)``) above, where
  ``1 - tail`` is exact and the upper tail's logarithm would be round-off.

Measured against scipy.stats within 6 standard deviations of the mean (tests in
tests/calibration/test_diagnoses.py): chi-square tails to 1e-15 relative at 10 degrees of
freedom, growing with the round-off of ``lgamma`` of large arguments to 5e-12 at 1e4 and
8e-10 at 1e6; its quantiles to 1e-12; F quantiles to ~1e-9, where scipy's own ``f.isf``
errs by as much at a million degrees of freedom.
"""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np

from kinmodels.errors import ParameterError

#: Newton's iteration stops when a step moves the quantile by less than this fraction.
QUANTILE_RTOL = 1e-15
#: A continued fraction stops when a convergent changes by less than this fraction; it needs
#: of the order of sqrt(max(a, b)) terms, so the limit is not reached for any test of a fit.
FRACTION_RTOL = 1e-16
FRACTION_TERMS = 100_000
_TINY = 1e-300  # Lentz's guard against a zero denominator
_NORMAL = NormalDist()


def _out(values: np.ndarray):
    return values[()] if values.ndim == 0 else values


def _terms(y: float, start: float, first: int, stop: int | None) -> float:
    """``sum_{first <= i < stop} e^-y y^(i + start) / Gamma(i + start + 1)`` for ``y > 0``
    (``stop`` ``None``: no end). The terms are a Poisson-like bell of width ``sqrt(y)`` about
    ``i + start = y``: those more than 40 widths out, below e^-800 of the largest, are left
    out, so a sum costs ~80 sqrt(y) terms whatever ``first`` and ``stop``."""
    width = 40.0 * math.sqrt(y) + 60.0
    lo, hi = max(first, int(y - start - width)), int(y - start + width) + 1
    hi = hi if stop is None else min(stop, hi)
    if hi <= lo:
        return 0.0
    powers = np.arange(lo, hi) + start
    logs = np.array([math.lgamma(p + 1) for p in powers])
    return float(np.sum(np.exp(powers * math.log(y) - y - logs)))


def _upper_gamma_half(y: np.ndarray, k: int) -> np.ndarray:
    """``Q(k/2, y)`` ``(n,)`` for whole ``k >= 1`` and ``y`` ``(n,)`` (1 at ``y <= 0``)."""
    start, terms = (0.0, k // 2) if k % 2 == 0 else (0.5, k // 2)
    given = y
    y = np.where(np.isfinite(y) & (y > 0), y, 1.0)  # the others are answered at the end
    out = np.zeros_like(y) if start == 0 else \
        np.array([math.erfc(math.sqrt(v)) for v in y.ravel()]).reshape(y.shape)
    if terms <= 64:  # few terms: a loop over them, each vectorised over the points
        logy = np.log(y)
        for i in range(terms):
            out += np.exp((i + start) * logy - y - math.lgamma(i + start + 1))
    else:  # many terms (a fit's dof): the bell of terms of each point
        for j in np.ndindex(y.shape):
            out[j] += _terms(float(y[j]), start, 0, terms)
    out = np.where(given > 0, np.minimum(out, 1.0), 1.0)
    return np.where(np.isnan(given), np.nan, np.where(given == np.inf, 0.0, out))


def _lower_gamma_half(y: float, k: int) -> float:
    """``P(k/2, y) = 1 - Q(k/2, y)`` for ``y > 0``, as the series of its own terms
    (A&S 6.5.29), exact where it is small and ``1 - Q`` would be round-off."""
    start, terms = (0.0, k // 2) if k % 2 == 0 else (0.5, k // 2)
    return min(_terms(y, start, terms, None), 1.0)


def _distinct(values: np.ndarray) -> np.ndarray:
    """The distinct values of ``values``, sorted (numpy's ``unique`` loads its masked-array
    module, a hundredth of a second of a command)."""
    ordered = np.sort(values.ravel())
    return ordered[np.concatenate([[True], ordered[1:] != ordered[:-1]])] if ordered.size \
        else ordered


def _whole_dof(dof) -> np.ndarray:
    dof = np.asarray(dof)
    bad = ~np.isfinite(dof.astype(float)) | (dof < 1) | (dof != np.round(dof))
    if np.any(bad):
        raise ParameterError(f"chi-square degrees of freedom are whole numbers >= 1, got "
                             f"{dof[bad].ravel()[0].item()!r}")
    return dof.astype(int)


def chi2_tail(x, dof):
    """``P(chi2_dof > x)`` (``scipy.stats.chi2.sf``), ``dof`` whole and >= 1."""
    x, dof = np.broadcast_arrays(np.asarray(x, dtype=float), _whole_dof(dof))
    out = np.empty(x.shape)
    for k in _distinct(dof):
        sel = dof == k
        out[sel] = _upper_gamma_half(np.maximum(x[sel], 0.0) / 2, int(k))
    return _out(out)


def _chi2_log_density(x: float, k: int) -> float:
    return (k / 2 - 1) * math.log(x) - x / 2 - (k / 2) * math.log(2) - math.lgamma(k / 2)


def _log(value: float) -> float:
    return math.log(value) if value > 0 else -math.inf


def _invert(target: float, log_f, log_density, start: float, increasing: bool) -> float:
    """The ``x > 0`` with ``log_f(x) = target``, for ``f`` a tail probability of ``x``: the
    upper one (decreasing, its derivative minus the density) or, ``increasing``, the lower
    one (the density); Newton's method on the logarithm, in a bracket."""
    lo, hi, x = 0.0, math.inf, start
    sign = 1.0 if increasing else -1.0
    for _ in range(400):
        value = log_f(x)
        if (value < target) == increasing:
            lo = x
        else:
            hi = x
        slope = sign * math.exp(log_density(x) - value) if value > -math.inf else 0.0
        new = x - (value - target) / slope if slope != 0 and math.isfinite(value) else math.nan
        if not lo < new < hi:
            new = 0.5 * (lo + hi) if math.isfinite(hi) else 2 * x
        if abs(new - x) <= QUANTILE_RTOL * abs(new):
            return new
        x = new
    return x


def _at_the_ends(tail: float) -> float | None:
    """The quantile of a distribution on ``[0, inf)`` where ``tail`` decides it alone: nan
    for nan, inf for a tail of 0 (or less), 0 for 1 (or more); ``None`` in between."""
    if math.isnan(tail):
        return math.nan
    if tail <= 0:
        return math.inf
    return 0.0 if tail >= 1 else None


def _chi2_quantile(tail: float, k: int) -> float:
    if (end := _at_the_ends(tail)) is not None:
        return end
    z = -_NORMAL.inv_cdf(tail)  # Wilson and Hilferty's cube-root normal start
    start = k * max(1 - 2 / (9 * k) + z * math.sqrt(2 / (9 * k)), 0.1) ** 3
    if tail > 0.5:  # the lower tail, 1 - tail, is exact where the upper one is near 1
        return _invert(math.log1p(-tail), lambda x: _log(_lower_gamma_half(x / 2, k)),
                       lambda x: _chi2_log_density(x, k), start, increasing=True)
    return _invert(math.log(tail),
                   lambda x: _log(float(_upper_gamma_half(np.array([x / 2]), k)[0])),
                   lambda x: _chi2_log_density(x, k), start, increasing=False)


def chi2_upper_quantile(tail, dof):
    """The ``x`` with ``P(chi2_dof > x) = tail`` (``scipy.stats.chi2.isf``), ``dof`` whole
    and >= 1."""
    tail, dof = np.broadcast_arrays(np.asarray(tail, dtype=float), _whole_dof(dof))
    out = np.empty(tail.shape)
    for t in _distinct(tail):  # each distinct pair once (a fit asks per reading)
        at = (tail == t) if not np.isnan(t) else np.isnan(tail)
        for k in _distinct(dof[at]):
            out[at & (dof == k)] = _chi2_quantile(float(t), int(k))
    return _out(out)


def sample_median(values) -> float:
    """The median of ``values`` ``(n,)``, n >= 1, as :func:`numpy.median` computes it (the
    mean of the two middle values for even n), without the masked-array module that
    :func:`numpy.median` loads (a hundredth of a second of a command)."""
    ordered = np.sort(np.asarray(values, dtype=float).ravel())
    mid = ordered.size // 2
    return float(ordered[mid] if ordered.size % 2 else (ordered[mid - 1] + ordered[mid]) / 2)


def chi2_median(dof):
    """The median of the chi-square distribution of ``dof`` degrees of freedom."""
    return chi2_upper_quantile(0.5, dof)


def normal_upper_quantile(tail):
    """The ``z`` with ``P(N(0, 1) > z) = tail`` (``scipy.stats.norm.isf``)."""
    tail = np.asarray(tail, dtype=float)
    flat = [math.inf if t <= 0 else -math.inf if t >= 1 else 0.0 if t == 0.5 else
            -_NORMAL.inv_cdf(t) for t in tail.ravel()]
    return _out(np.array(flat, dtype=float).reshape(tail.shape))


def _beta_fraction(a: float, b: float, w: float) -> float:
    """The continued fraction of ``I_w(a, b)`` (A&S 26.5.8), for ``w < (a + 1)/(a + b + 2)``."""
    c, d = 1.0, 1 - (a + b) * w / (a + 1)
    d = 1 / (d if abs(d) > _TINY else _TINY)
    h = d
    for m in range(1, FRACTION_TERMS):
        for numerator in (m * (b - m) * w / ((a + 2 * m - 1) * (a + 2 * m)),
                          -(a + m) * (a + b + m) * w / ((a + 2 * m) * (a + 2 * m + 1))):
            d = 1 + numerator * d
            d = 1 / (d if abs(d) > _TINY else _TINY)
            c = 1 + numerator / c
            c = c if abs(c) > _TINY else _TINY
            h *= d * c
        if abs(d * c - 1) < FRACTION_RTOL:
            break
    return h


def _log_beta_front(a: float, b: float, w: float) -> float:
    """``log(w^a (1 - w)^b / B(a, b))``, ``-inf`` at ``w`` 0 or 1."""
    if not 0 < w < 1:
        return -math.inf
    return (math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(w)
            + b * math.log1p(-w))


def _incomplete_beta(a: float, b: float, w: float) -> float:
    """The regularised incomplete beta function ``I_w(a, b)``."""
    if w <= 0:
        return 0.0
    if w >= 1:
        return 1.0
    if w < (a + 1) / (a + b + 2):
        return math.exp(_log_beta_front(a, b, w)) * _beta_fraction(a, b, w) / a
    return 1 - math.exp(_log_beta_front(a, b, w)) * _beta_fraction(b, a, 1 - w) / b


def f_upper_quantile(tail, dfn, dfd):
    """The ``x`` with ``P(F_(dfn, dfd) > x) = tail`` (``scipy.stats.f.isf``), for degrees of
    freedom > 0."""
    tail, m, n = float(tail), float(dfn), float(dfd)
    if not (math.isfinite(m) and math.isfinite(n) and m > 0 and n > 0):
        raise ParameterError(f"F degrees of freedom are finite and > 0, got {dfn!r}, {dfd!r}")
    if (end := _at_the_ends(tail)) is not None:
        return end
    a, b = n / 2, m / 2

    def upper(x):  # P(F > x) = I_w(n/2, m/2), w = n / (n + m x)
        return _log(_incomplete_beta(a, b, n / (n + m * x)))

    def lower(x):  # P(F <= x) = I_(1 - w)(m/2, n/2), exact where it is small
        return _log(_incomplete_beta(b, a, m * x / (n + m * x)))

    def log_density(x):
        w = n / (n + m * x)
        # the beta density of w, w^(a-1) (1-w)^(b-1) / B(a, b), times |dw/dx| = m w^2 / n
        front = _log_beta_front(a, b, w)
        if front == -math.inf:
            return -math.inf
        return front - math.log(w) - math.log1p(-w) + math.log(m) + 2 * math.log(w) \
            - math.log(n)

    if tail > 0.5:
        return _invert(math.log1p(-tail), lower, log_density, 1.0, increasing=True)
    return _invert(math.log(tail), upper, log_density, 1.0, increasing=False)
