"""Function families for higher-pair joint corrections (the seed's eq. 11 and its variants).

A correction term (one of ``dx, dy, dz`` in the chain's length unit, ``rx, ry, rz`` in rad) is a
function of the joint variable ``q`` (rad for a revolute joint, the chain's length unit for a
prismatic one), linear in its coefficients::

    term(q) = B(q) @ c            B(q): (N, m) basis values, c: (m,) coefficients

so every term of one joint shares the basis ``B`` of its :class:`JointCorrection`:

``polynomial`` of degree ``d`` (``0 <= d <=`` :data:`MAX_DEGREE`)
    ``B = [1, q, q^2, ..., q^d]``; coefficients ``c0 ... cd`` (the seed's eq. 11,
    ``K1 s^2 + K2 s + K3``, is degree 2: ``c2 = K1, c1 = K2, c0 = K3``).
``harmonic`` of order ``k`` (``1 <= k <=`` :data:`MAX_ORDER`; order 0 would be a constant)
    ``B = [1, cos t, sin t, ..., cos kt, sin kt]`` with ``t = q`` for a revolute joint (default
    period ``2 pi``) and ``t = 2 pi q / period`` otherwise; coefficients
    ``c0, cos1, sin1, ..., cosk, sink``. Eccentric bearings and gears of a revolute joint give
    first-harmonic terms.
``piecewise`` polynomial of degree ``d`` with breakpoints ``b_1 < ... < b_m``
    (``m <=`` :data:`MAX_BREAKPOINTS`)
    ``m + 1`` independent pieces: piece ``p`` holds on ``[b_p, b_{p+1})`` (``b_0 = -inf``,
    ``b_{m+1} = +inf``; a reading exactly at a breakpoint takes the piece on its right) and is
    ``sum_k c_{p,k} (q - a_p)^k`` about its left end ``a_p`` (``a_0`` = the low end of the joint
    range). Coefficients ``p0_c0 ... p0_cd, p1_c0, ...``. The pieces are not tied together, so
    the term may jump at a breakpoint: the seed's two bars "not joined evenly".

The constant coefficients (``c0``, and each piece's ``p*_c0``) are the ones that duplicate a
lower-pair link parameter (see :func:`kinmodels.calibration.dependence.dependent_corrections`).

A coefficient of ``q^k`` has the unit of its term per unit joint variable to the power ``k``
(``m/rad^k``, ``rad/m^k``, ...); the parameter records the term's unit (``"m"`` or ``"rad"``),
which is the coefficient's unit for a revolute joint and for every constant coefficient.

**Joint range.** ``joint_range=(lo, hi)`` is the interval the correction is meant for (and
identified over): default ``(-pi, pi)`` rad for a revolute joint and ``(-1, 1)`` in the chain's
length unit (metres for the catalogue) for a prismatic one. Breakpoints must lie strictly
inside it; readings outside it extrapolate the end pieces (no error: the forward kinematics
takes any reading). For a prismatic joint the harmonic period defaults to ``hi - lo``.

Also here: the names of corrected models (:func:`correction_from_name` reads them,
:func:`corrections_name` writes them) and :class:`BaseExtension`, the structure and extraction
shared by every model that appends parameters to a base's (``plugins/higher_pair.py``,
``plugins/nongeometric.py``).
"""

from __future__ import annotations

import functools
import numbers
import re
from dataclasses import dataclass

import numpy as np

from kinmodels.errors import CorrectionError, ModelContractError

#: The six correction terms, in their parameter order: translations, then rotations.
TERMS = ("dx", "dy", "dz", "rx", "ry", "rz")
TERM_UNITS = {"dx": "m", "dy": "m", "dz": "m", "rx": "rad", "ry": "rad", "rz": "rad"}
FAMILIES = ("polynomial", "harmonic", "piecewise")
#: Default joint range per joint kind: rad (R), the chain's length unit (P).
DEFAULT_RANGES = {"R": (-np.pi, np.pi), "P": (-1.0, 1.0)}
#: Defaults: degree 2 (the seed's eq. 11) for polynomial and piecewise, order 1 for harmonic.
DEFAULT_DEGREE = 2
DEFAULT_ORDER = 1
#: Bounds. A correction is a small, smooth, repeatable motion (the seed's eq. 11 is a
#: quadratic); beyond degree 8 the monomials q^k on a joint range of +-pi differ in scale by
#: pi^8 ~ 1e4 and their columns in the identification Jacobian are nearly dependent, and a
#: harmonic of order above 8 has a period under 45 deg, below what a joint's geometry repeats.
#: 16 breakpoints (17 pieces) cover a travel in steps finer than a calibration samples. They
#: also bound the parameter vector (at most 6 * 9 * 17 = 918 coefficients per joint), which
#: unbounded names would make exhaust memory.
MAX_DEGREE = 8
MAX_ORDER = 8
MAX_BREAKPOINTS = 16


def _count(value, what: str, family: str, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise CorrectionError(f"{family} correction: {what} must be an integer from {low} to "
                              f"{high}, got {value!r}")
    if not low <= value <= high:
        raise CorrectionError(f"{family} correction: {what} must be from {low} to {high}, got "
                              f"{value}" + (" (order 0 is a constant: a constant correction is "
                                            "a constant transform the base's link parameters "
                                            "already describe)" if what == "order" and value == 0
                                            else ""))
    return int(value)


def _finite(value, what: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise CorrectionError(f"{what} must be a number, got {value!r}") from None
    if not np.isfinite(x):
        raise CorrectionError(f"{what} must be finite, got {value!r}")
    return x


@dataclass(frozen=True)
class JointCorrection:
    """The correction of one joint: a function family and the terms it frees.

    ``terms`` (any of :data:`TERMS`; a single name is accepted) are laid out in the order of
    :data:`TERMS` whatever the order given. ``degree`` is for ``polynomial``/``piecewise``
    (default 2), ``order`` for ``harmonic`` (default 1), ``breakpoints`` (at least one, strictly
    increasing, finite) for ``piecewise``, ``period`` (> 0) for ``harmonic``. ``joint_range`` is
    ``(lo, hi)`` or ``None`` (the default of the joint's kind). Raises
    :class:`~kinmodels.errors.CorrectionError` on bad input; what depends on the joint's kind
    (its default range) is checked when the model's structure is known.
    """

    family: str
    terms: tuple[str, ...] = TERMS
    degree: int | None = None
    order: int | None = None
    breakpoints: tuple[float, ...] = ()
    joint_range: tuple[float, float] | None = None
    period: float | None = None

    def __post_init__(self):
        fam = self.family
        if fam not in FAMILIES:
            raise CorrectionError(f"unknown correction family {fam!r}; the families are "
                                  f"{', '.join(FAMILIES)}")
        terms = (self.terms,) if isinstance(self.terms, str) else tuple(self.terms)
        if not terms:
            raise CorrectionError(f"{fam} correction: no terms; choose among {', '.join(TERMS)}")
        for t in terms:
            if t not in TERMS:
                raise CorrectionError(f"{fam} correction: unknown term {t!r}; the terms are "
                                      f"{', '.join(TERMS)} (translations in the length unit, "
                                      "rotations in rad, in the joint's frame)")
        if len(set(terms)) != len(terms):
            raise CorrectionError(f"{fam} correction: repeated term in {terms!r}")
        object.__setattr__(self, "terms", tuple(t for t in TERMS if t in terms))

        if fam == "harmonic":
            if self.degree is not None:
                raise CorrectionError("harmonic correction: takes an order, not a degree")
            object.__setattr__(self, "order", _count(
                DEFAULT_ORDER if self.order is None else self.order, "order", fam, 1, MAX_ORDER))
        else:
            if self.order is not None:
                raise CorrectionError(f"{fam} correction: takes a degree, not an order")
            object.__setattr__(self, "degree", _count(
                DEFAULT_DEGREE if self.degree is None else self.degree, "degree", fam, 0,
                MAX_DEGREE))
        if fam != "harmonic" and self.period is not None:
            raise CorrectionError(f"{fam} correction: a period applies to harmonic corrections")
        if self.period is not None:
            period = _finite(self.period, "harmonic correction: period")
            if period <= 0:
                raise CorrectionError(f"harmonic correction: period must be > 0, got {period}")
            object.__setattr__(self, "period", period)

        bps = self.breakpoints
        bps = (bps,) if isinstance(bps, numbers.Number) else tuple(bps)
        if fam != "piecewise" and bps:
            raise CorrectionError(f"{fam} correction: breakpoints apply to piecewise corrections")
        if fam == "piecewise":
            if not bps:
                raise CorrectionError("piecewise correction: needs at least one breakpoint "
                                      "(with none it is a polynomial correction)")
            if len(bps) > MAX_BREAKPOINTS:
                raise CorrectionError(f"piecewise correction: {len(bps)} breakpoints; at most "
                                      f"{MAX_BREAKPOINTS}")
            bps = tuple(_finite(b, "piecewise correction: breakpoint") for b in bps)
            bad = next((k for k in range(1, len(bps)) if not bps[k] > bps[k - 1]), None)
            if bad is not None:
                raise CorrectionError(f"piecewise correction: breakpoints {list(bps)} are not "
                                      f"strictly increasing ({bps[bad - 1]} then {bps[bad]})")
        object.__setattr__(self, "breakpoints", bps)

        if self.joint_range is not None:
            try:
                lo, hi = self.joint_range
            except (TypeError, ValueError):
                raise CorrectionError(f"joint_range must be a pair (lo, hi), got "
                                      f"{self.joint_range!r}") from None
            lo, hi = _finite(lo, "joint_range low end"), _finite(hi, "joint_range high end")
            if not lo < hi:
                raise CorrectionError(f"joint_range {(lo, hi)}: the low end must be below the "
                                      "high end")
            object.__setattr__(self, "joint_range", (lo, hi))
            self._check_breakpoints(lo, hi, "")

    def _check_breakpoints(self, lo, hi, where):
        for b in self.breakpoints:
            if not lo < b < hi:
                raise CorrectionError(f"{where}piecewise correction: breakpoint {b} is outside "
                                      f"the joint range ({lo:.6g}, {hi:.6g}) (breakpoints lie "
                                      "strictly inside it; set joint_range to widen it)")

    def describe(self) -> str:
        """Short text: ``poly:2``, ``harmonic:1``, ``piecewise:1:0.2,0.5`` (plus the terms when
        not all six)."""
        if self.family == "polynomial":
            text = f"poly:{self.degree}"
        elif self.family == "harmonic":
            text = f"harmonic:{self.order}"
        else:
            text = f"piecewise:{self.degree}:" + ",".join(f"{b:g}" for b in self.breakpoints)
        return text if self.terms == TERMS else f"{text}[{','.join(self.terms)}]"

    def bind(self, kind: str, joint: int) -> "BoundCorrection":
        """This correction on joint ``joint`` (1-based) of kind ``kind``: the range and period
        resolved and checked."""
        lo, hi = self.joint_range or DEFAULT_RANGES[kind]
        where = f"joint {joint} ({kind}): "
        self._check_breakpoints(lo, hi, where)
        frequency = None  # t = q
        if self.family == "harmonic":
            if self.period is not None:
                frequency = 2 * np.pi / self.period
            elif kind == "P":
                frequency = 2 * np.pi / (hi - lo)
        return BoundCorrection(self, kind, joint, lo, hi, frequency)


@dataclass(frozen=True)
class BoundCorrection:
    """A :class:`JointCorrection` on a known joint: its basis and coefficient names."""

    spec: JointCorrection
    kind: str
    joint: int
    lo: float
    hi: float
    frequency: float | None  # harmonic angle t = frequency * q (None: t = q)

    # computed once per joint: the Jacobians ask for them on every evaluation
    @functools.cached_property
    def coefficient_names(self) -> tuple[str, ...]:
        s = self.spec
        if s.family == "polynomial":
            return tuple(f"c{k}" for k in range(s.degree + 1))
        if s.family == "harmonic":
            return ("c0",) + tuple(f"{f}{j}" for j in range(1, s.order + 1)
                                   for f in ("cos", "sin"))
        return tuple(f"p{p}_c{k}" for p in range(len(s.breakpoints) + 1)
                     for k in range(s.degree + 1))

    @functools.cached_property
    def size(self) -> int:
        """Coefficients per term."""
        return len(self.coefficient_names)

    @property
    def constant_positions(self) -> tuple[int, ...]:
        """Positions, within one term's coefficients, of the terms constant in ``q``."""
        s = self.spec
        if s.family == "piecewise":
            return tuple(p * (s.degree + 1) for p in range(len(s.breakpoints) + 1))
        return (0,)

    def basis(self, q: np.ndarray) -> np.ndarray:
        """Basis values ``(N, size)`` at real readings ``q`` ``(N,)``."""
        q = np.asarray(q, dtype=float)
        s = self.spec
        if s.family == "polynomial":
            return np.vander(q, s.degree + 1, increasing=True)
        if s.family == "harmonic":
            t = q if self.frequency is None else self.frequency * q
            cols = [np.ones_like(q)]
            for j in range(1, s.order + 1):
                cols += [np.cos(j * t), np.sin(j * t)]
            return np.stack(cols, axis=-1)
        bps = np.asarray(s.breakpoints)
        piece = np.searchsorted(bps, q, side="right")  # b_p <= q < b_{p+1}
        origins = np.concatenate([[self.lo], bps])
        local = np.vander(q - origins[piece], s.degree + 1, increasing=True)
        out = np.zeros((q.size, self.size))
        cols = piece[:, None] * (s.degree + 1) + np.arange(s.degree + 1)
        np.put_along_axis(out, cols, local, axis=1)
        return out


# --------------------------------------------------------------------------- base extension
class BaseExtension:
    """Mixin of a model whose parameter vector is its :attr:`base` model's followed by its own
    parameters (joint corrections, non-geometric errors), all zero on a lower-pair chain: the
    structure, ``_to_screw`` and ``_from_screw`` are the base's. The class using it defines
    ``base`` and ``base_parameter_count``."""

    def structure_for(self, chain):
        return self.base.structure_for(chain)

    def check_model_structure(self, structure):
        return self.base.check_model_structure(structure)

    def joint_kinds(self, structure):
        return self.base.joint_kinds(structure)

    def _to_screw(self, params, structure):
        return self.base._to_screw(params[:self.base_parameter_count(structure)], structure)

    def _from_screw(self, chain, structure):
        nb = self.base_parameter_count(structure)
        base = self.base.from_screw(chain)
        if base.shape != (nb,):
            raise ModelContractError(f"base {self.base.name!r} extracted {base.shape} "
                                     f"parameters, expected ({nb},)", model=self.name,
                                     method="from_screw")
        return np.concatenate([base, np.zeros(self.parameter_count(structure) - nb)])


# --------------------------------------------------------------------------- names
def _keys_in_order(corrections) -> list:
    """The keys of a corrections mapping: selectors first, then joint numbers ascending."""
    return sorted(corrections, key=lambda k: (isinstance(k, int), str(k).zfill(3)))


def corrections_name(base_name: str, corrections) -> str:
    """The default model name of ``corrections`` (key -> :class:`JointCorrection`) on the base
    ``base_name``: ``mdh+poly2``, ``mdh+harmonic1`` (every joint, all terms: names
    :func:`correction_from_name` reads back); ``mdh+j1.harmonic1+j2.poly2+R.piecewise1``
    otherwise (details in :func:`describe_corrections`)."""
    def short(c):
        return f"{'poly' if c.family == 'polynomial' else c.family}" + str(
            c.order if c.family == "harmonic" else c.degree)
    only = corrections.get("*")
    if set(corrections) == {"*"} and only.family != "piecewise" and only.terms == TERMS:
        return f"{base_name}+{short(only)}"
    return base_name + "".join(
        f"+{'j' + str(k) if isinstance(k, int) else k.lower().replace('*', 'all')}."
        f"{short(corrections[k])}" for k in _keys_in_order(corrections))


def describe_corrections(corrections) -> str:
    """Every correction of ``corrections`` in full, ``key=description`` joined by ``;`` (the
    description alone for a single ``"*"``)."""
    if set(corrections) == {"*"}:
        return corrections["*"].describe()
    return ";".join(f"{'j' + str(k) if isinstance(k, int) else k}="
                    f"{corrections[k].describe()}" for k in _keys_in_order(corrections))


_SPEC = re.compile(r"^(?:(?P<poly>poly(?:nomial)?):?(?P<degree>-?\d+)"
                   r"|(?P<harm>harmonic):?(?P<order>-?\d+)"
                   r"|(?P<pw>piecewise):(?P<pdeg>-?\d+):(?P<bps>.+))$")
FAMILY_WORDS = ("poly", "harmonic", "piecewise")
NAME_GRAMMAR = (f"BASE+poly:D (polynomial of degree D <= {MAX_DEGREE}), BASE+harmonic:K "
                f"(harmonic series of order 1 <= K <= {MAX_ORDER}) or BASE+piecewise:D:b1,b2,... "
                f"(piecewise polynomial of degree D with at most {MAX_BREAKPOINTS} breakpoints "
                "b1 < b2 < ...), on every joint, all six terms")


def _number(text: str, what: str, name: str) -> int:
    """The integer of a name; more than 6 digits is refused before it becomes an integer (every
    bound is far smaller, and a 5000-digit integer is costly to make)."""
    if len(text.lstrip("-")) > 6:  # the bounds are single digits
        raise CorrectionError(f"model name {name!r}: {what} {text[:12]}... is far beyond the "
                              f"bounds ({NAME_GRAMMAR})")
    return int(text)


def correction_from_name(spec: str, name: str) -> JointCorrection:
    """The correction of the family part ``spec`` of a model name ``name`` (``poly:D`` or
    ``polyD``, ``harmonic:K`` or ``harmonicK``, ``piecewise:D:b1,b2,...``; all six terms);
    :class:`~kinmodels.errors.CorrectionError` naming ``name`` if malformed or beyond the
    bounds."""
    m = _SPEC.match(spec)
    if m is None:
        raise CorrectionError(f"model name {name!r}: cannot read the correction {spec!r}; "
                              f"expected {NAME_GRAMMAR}")
    if m["poly"]:
        return JointCorrection("polynomial", degree=_number(m["degree"], "degree", name))
    if m["harm"]:
        return JointCorrection("harmonic", order=_number(m["order"], "order", name))
    degree = _number(m["pdeg"], "degree", name)
    if m["bps"].count(",") >= MAX_BREAKPOINTS:
        raise CorrectionError(f"model name {name!r}: more than {MAX_BREAKPOINTS} breakpoints")
    try:
        bps = tuple(float(b) for b in m["bps"].split(","))
    except ValueError:
        raise CorrectionError(f"model name {name!r}: breakpoints {m['bps']!r} are not "
                              "comma-separated numbers") from None
    return JointCorrection("piecewise", degree=degree, breakpoints=bps)
