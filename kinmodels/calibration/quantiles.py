"""Tail probabilities and quantiles of the chi-square, normal and F distributions, in numpy
and the standard library: the values :mod:`scipy.stats` gives (to ~1e-13 relative), without
the tenths of a second that importing scipy costs a command. The chi-square and normal
functions broadcast arrays as numpy's ufuncs do (the F quantile takes numbers); degrees of
freedom are whole numbers, as every test of a fit has.

- Chi-square of ``k`` degrees of freedom: ``P(X > x) = Q(k/2, x/2)``, the regularised upper
  incomplete gamma function, which for whole and half-whole ``a`` is a finite sum
  (Abramowitz and Stegun 6.5.13 and 26.4.4-5): ``Q(a, y) = e^-y sum_{i<a} y^i / i!`` for
  whole ``a``, ``erfc(sqrt y) + e^-y sum_{i<a-1/2} y^(i+1/2) / Gamma(i+3/2)`` otherwise.
- F of ``(m, n)`` degrees of freedom: ``P(F > x) = I_w(n/2, m/2)``, ``w = n / (n + m x)``,
  the regularised incomplete beta function by its continued fraction (Abramowitz and
  Stegun 26.5.8, evaluated by Lentz's method).
- The normal quantile: :meth:`statistics.NormalDist.inv_cdf` (Wichura's AS 241, 1e-16).
- Quantiles invert the tails by Newton's method on the logarithm of the tail, kept inside a
  bracket that bisection shrinks when a step would leave it.
"""

from __future__ import annotations

import functools
import math
from statistics import NormalDist

import numpy as np

#: Newton's iteration stops when a step moves the quantile by less than this fraction.
QUANTILE_RTOL = 1e-15
#: A continued fraction stops when a convergent changes by less than this fraction; it needs
#: of the order of sqrt(max(a, b)) terms, so the limit is not reached for any test of a fit.
FRACTION_RTOL = 1e-16
FRACTION_TERMS = 100_000
_TINY = 1e-300
_NORMAL = NormalDist()


def _out(values: np.ndarray):
    return values[()] if values.ndim == 0 else values


@functools.lru_cache(maxsize=8)
def _log_factorials(terms: int, start: float):
    """The powers ``i + start`` ``(terms,)`` and ``log Gamma(i + start + 1)`` of the sum."""
    powers = np.arange(terms) + start
    return powers, np.array([math.lgamma(p + 1) for p in powers])


def _upper_gamma_half(y: np.ndarray, k: int) -> np.ndarray:
    """``Q(k/2, y)`` ``(n,)`` for whole ``k >= 1`` and ``y >= 0`` ``(n,)``."""
    start = 0.0 if k % 2 == 0 else 0.5
    terms = k // 2
    given = y
    y = np.where(np.isfinite(y) & (y > 0), y, 1.0)  # the others are answered at the end
    out = np.zeros_like(y) if start == 0 else \
        np.array([math.erfc(math.sqrt(v)) for v in y.ravel()]).reshape(y.shape)
    logy = np.log(y)
    if terms <= 64:  # few terms: a loop over them, each vectorised over the points
        for i in range(terms):
            out += np.exp((i + start) * logy - y - math.lgamma(i + start + 1))
    else:  # many terms (a fit's dof): a sum over them for each point, pairwise in numpy
        powers, logs = _log_factorials(terms, start)
        for j in np.ndindex(y.shape):
            out[j] += np.sum(np.exp(powers * logy[j] - y[j] - logs))
    out = np.where(given > 0, np.minimum(out, 1.0), 1.0)
    return np.where(np.isnan(given), np.nan, np.where(given == np.inf, 0.0, out))


def chi2_tail(x, dof):
    """``P(chi2_dof > x)`` (``scipy.stats.chi2.sf``)."""
    x, dof = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(dof))
    out = np.empty(x.shape)
    for k in np.unique(dof):
        sel = dof == k
        out[sel] = _upper_gamma_half(np.maximum(x[sel], 0.0) / 2, int(k))
    return _out(out)


def _chi2_log_density(x: float, k: int) -> float:
    return (k / 2 - 1) * math.log(x) - x / 2 - (k / 2) * math.log(2) - math.lgamma(k / 2)


def _invert(tail: float, log_tail, log_density, start: float, lo: float, hi: float) -> float:
    """The ``x`` in ``(lo, hi)`` (``hi`` may be inf) with ``log_tail(x) = log(tail)``, for a
    decreasing tail whose derivative is minus the density."""
    target, x = math.log(tail), start
    for _ in range(200):
        value = log_tail(x)
        if value > target:
            lo = x
        else:
            hi = x
        slope = -math.exp(log_density(x) - value)  # d log Q / dx
        step = (value - target) / slope if slope < 0 else math.inf
        new = x - step
        if not lo < new < hi:
            new = 0.5 * (lo + hi) if math.isfinite(hi) else 2 * x
        if abs(new - x) <= QUANTILE_RTOL * abs(new):
            return new
        x = new
    return x


def _chi2_quantile(tail: float, k: int) -> float:
    if tail <= 0:
        return math.inf
    if tail >= 1:
        return 0.0
    z = -_NORMAL.inv_cdf(tail)  # Wilson and Hilferty's cube-root normal start
    start = k * max(1 - 2 / (9 * k) + z * math.sqrt(2 / (9 * k)), 0.1) ** 3
    return _invert(tail,
                   lambda x: math.log(max(float(_upper_gamma_half(np.array([x / 2]), k)[0]),
                                          _TINY)),
                   lambda x: _chi2_log_density(x, k), start, 0.0, math.inf)


def chi2_upper_quantile(tail, dof):
    """The ``x`` with ``P(chi2_dof > x) = tail`` (``scipy.stats.chi2.isf``)."""
    tail, dof = np.broadcast_arrays(np.asarray(tail, dtype=float), np.asarray(dof))
    out = np.empty(tail.shape)
    pairs = np.stack([tail.ravel(), dof.ravel().astype(float)], axis=1)
    unique, back = np.unique(pairs, axis=0, return_inverse=True)
    values = np.array([_chi2_quantile(float(t), int(k)) for t, k in unique])
    out.ravel()[:] = values[back.ravel()] if out.size else values[:0]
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
    """The ``x`` with ``P(F_(dfn, dfd) > x) = tail`` (``scipy.stats.f.isf``)."""
    tail, m, n = float(tail), float(dfn), float(dfd)
    if tail <= 0:
        return math.inf
    if tail >= 1:
        return 0.0
    a, b = n / 2, m / 2

    def log_tail(x):  # P(F > x) = I_w(n/2, m/2), w = n / (n + m x)
        return math.log(max(_incomplete_beta(a, b, n / (n + m * x)), _TINY))

    def log_density(x):
        w = n / (n + m * x)
        # |dw/dx| = m w^2 / n; the beta density of w times it
        return (_log_beta_front(a, b, w) - math.log(w) - math.log1p(-w)
                + math.log(m) + 2 * math.log(w) - math.log(n))

    return _invert(tail, log_tail, log_density, 1.0, 0.0, math.inf)
