"""The identification machinery of ``kinmodels/calibration/identification.py``: the
Jacobian by complex step against central differences and an analytic Jacobian, and the
choice of method. The rank tools are tested in test_identification_rank.py, the fit in
test_identification_fit.py.
"""

from __future__ import annotations

import numpy as np
import pytest
from kinmodels.plugins.dh import DH

from kinmodels.calibration.identification import (
    dependent_columns,
    identification_jacobian,
    length_scales,
    numerical_rank,
    random_configurations,
)
from kinmodels.kinematics.sampling import random_chain
from kinmodels.kinematics.screw import pose_from_vector, rot_x, rot_z, trans_x, trans_z
from kinmodels.kinematics.structure import kinds_of

EPS = np.finfo(float).eps
#: Complex step vs central differences (the library's fourth-order stencil at step
#: CENTRAL_STEP = 1e-3 relative to max(scale, |p_j|)), relative to max(1, max |J|). The complex
#: step is exact to round-off; the stencil errs by round-off ``~ 1.5 eps |T| / h ~ 3e-13`` and by
#: truncation ``h^4 |f^(5)| / 30``, which grows where the extraction bends sharply. Measured
#: over every model below and every chain of CHAIN_SPECS: at most 3.3e-12 for the lower-pair
#: conventions' usual chains, 7.6e-11 for CPC on intersecting axes, 2.3e-10 for the
#: polynomial corrections on the SO-100. 1e-8 leaves a margin of 40 over the worst; a wrong
#: derivative (a sign, a dropped term, a lost imaginary part) misses by O(1).
FD_RTOL = 1e-8
#: Analytic vs complex step: both exact; a product of ~30 4x4 factors of entries ~ |J| accrues
#: ~30 eps |J| of round-off. 1e-12 (relative to max(1, |J|)) leaves a margin of ~100.
ANALYTIC_RTOL = 1e-12

#: A 6R arm with an offset wrist, a 7R arm and a 5R arm; the random chains below add the
#: parallel, near-parallel and intersecting axes of the others
ROBOTS = ("puma560", "panda", "so100")
RANDOM = (("RRRRRR", "generic"), ("RRPRRR", "generic"), ("PPP", "generic"), ("RP", "generic"),
          ("PRRRP", "generic"), ("RRRRRR", "near_parallel"), ("RRRRRR", "parallel"),
          ("RRRRRR", "intersecting"))


@pytest.fixture
def reg(fixture_registry):
    """The installed plugins and the fixture models (tests/conftest.py)."""
    return fixture_registry


def _chain(reg, spec):
    if isinstance(spec, str):
        return reg.robot(spec).chain()
    structure, relation, seed = spec
    return random_chain(np.random.default_rng(seed), structure, relation=relation)


CHAIN_SPECS = [*ROBOTS, *((s, rel, 100 + i) for i, (s, rel) in enumerate(RANDOM))]
CHAIN_IDS = [*ROBOTS, *(f"random-{s}-{rel}" for s, rel in RANDOM)]


def _params(model, chain, rng):
    """The model's parameters of ``chain``, moved by ~1e-3 (L, rad) so that no parameter sits at
    a special value (zeros of the extraction rules) where a wrong derivative could vanish."""
    structure = model.structure_for(chain)
    p = model.from_screw(chain)
    scales = length_scales(model, structure, chain.characteristic_length())
    return structure, p + 1e-3 * rng.standard_normal(p.size) * scales


# ----------------------------------------------------------------------------- Jacobians
#: Regression: screw._rodrigues_coefficients once computed (1 - cos t)/t^2 with an absolute
#: error ~eps/t^2 for 1e-8 <= t^2 << 1; exp_twist multiplies it by |hat(w) theta| ~ t, so a
#: POE prismatic twist with a small rotation (|w| ~ 1e-3) carried ~eps/t of translation noise
#: and central differences of it missed FD_RTOL by 4x (poe on PPP and PRRRP below).
@pytest.mark.parametrize("spec", CHAIN_SPECS, ids=CHAIN_IDS)
def test_complex_step_equals_central_differences(reg, lower_pair_name, spec):
    check_complex_step_against_central_differences(reg, lower_pair_name, spec)


@pytest.mark.parametrize("spec", CHAIN_SPECS, ids=CHAIN_IDS)
def test_complex_step_equals_central_differences_with_a_redundant_parameter(reg, spec):
    check_complex_step_against_central_differences(reg, "mdh_redundant", spec)


def check_complex_step_against_central_differences(reg, name, spec):
    model, chain = reg.model(name), _chain(reg, spec)
    rng = np.random.default_rng(7)
    structure, p = _params(model, chain, rng)
    length = chain.characteristic_length()
    q = random_configurations(model.joint_kinds(structure), 6, length, rng)
    cs = identification_jacobian(model, p, q, structure, length=length, method="complex-step")
    fd = identification_jacobian(model, p, q, structure, length=length, method="central")
    assert cs.shape == (6 * len(q), model.parameter_count(structure))
    assert np.all(np.isfinite(cs))
    scale = max(1.0, float(np.max(np.abs(cs))))
    err = float(np.max(np.abs(cs - fd)))
    assert err <= FD_RTOL * scale, f"{name}: |CS - FD| = {err:.3g} > {FD_RTOL:.3g} x {scale:.3g}"


@pytest.mark.parametrize("structure", ["RRRRRR", "RRPRRR", "PPP", "RP"])
def test_complex_step_equals_central_differences_without_offsets(reg, structure):
    """The fixture without offsets cannot express random chains, so random parameters."""
    model = reg.model("dh_no_offsets")
    rng = np.random.default_rng(11)
    p = rng.uniform(-1, 1, model.parameter_count(structure))
    q = random_configurations(kinds_of(structure), 6, 1.0, rng)
    cs = identification_jacobian(model, p, q, structure, method="complex-step")
    fd = identification_jacobian(model, p, q, structure, method="central")
    assert np.max(np.abs(cs - fd)) <= FD_RTOL * max(1.0, float(np.max(np.abs(cs))))


def test_exp_twist_translation_is_accurate_for_small_rotations():
    """A twist rotating by t = |w| theta ~ 1e-4 .. 1e-2 (a prismatic joint with a small
    rotation error, or a revolute joint near zero in POE): the translation ``V v theta`` must be
    exact to round-off. Reference: the same formula with the cancellation-free
    ``(1 - cos t)/t^2 = (sin(t/2)/(t/2))^2 / 2``."""
    from kinmodels.kinematics.screw import exp_twist, hat

    worst = 0.0
    for t in np.logspace(-4, -2, 9):
        w = np.array([0.6, -0.48, 0.64]) * t  # |w| = t, theta = 1
        v = np.array([0.3, -0.5, 0.8])
        k = hat(w)
        b = 0.5 * (np.sin(t / 2) / (t / 2)) ** 2
        c = (t - np.sin(t)) / t**3
        ref = (np.eye(3) + b * k + c * (k @ k)) @ v
        got = exp_twist(np.r_[v, w], np.array(1.0))[:3, 3]
        worst = max(worst, float(np.max(np.abs(got - ref))))
    assert worst <= 4 * EPS, f"translation off by {worst:.3g}"


def test_jacobian_does_not_depend_on_the_length_unit(reg):
    """The module's promise: the same numbers in metres and in millimetres."""
    model, chain = reg.model("dh"), reg.robot("ur5").chain()
    rng = np.random.default_rng(3)
    structure, p = _params(model, chain, rng)
    to_mm = np.where(np.array(model.parameter_units(structure)) == "m", 1000.0, 1.0)
    q = random_configurations(kinds_of(structure), 5, 1.0, rng)
    length = chain.characteristic_length()
    j_m = identification_jacobian(model, p, q, structure, length=length)
    j_mm = identification_jacobian(model, p * to_mm, q, structure, length=1000 * length)
    assert np.max(np.abs(j_m - j_mm)) <= 1e-12 * np.max(np.abs(j_m))


def test_position_measurement_keeps_the_position_rows(reg):
    model, chain = reg.model("mooring"), reg.robot("puma560").chain()
    rng = np.random.default_rng(4)
    structure, p = _params(model, chain, rng)
    q = random_configurations(kinds_of(structure), 7, 1.0, rng)
    pose = identification_jacobian(model, p, q, structure, length=0.6)
    pos = identification_jacobian(model, p, q, structure, length=0.6, measurement="position")
    k = p.size
    assert pos.shape == (3 * len(q), k)
    np.testing.assert_array_equal(pos, pose.reshape(len(q), 6, k)[:, :3].reshape(-1, k))
    with pytest.raises(ValueError, match="measurement"):
        identification_jacobian(model, p, q, structure, measurement="orientation")
    with pytest.raises(ValueError, match="method"):
        identification_jacobian(model, p, q, structure, method="forward")


# ----------------------------------------------------------------------------- analytic
def test_analytic_jacobian_where_offered(reg, lower_pair_name):
    """A model without an exact Jacobian makes ``method="analytic"`` refuse; one that offers it
    must agree with the complex step."""
    model, chain = reg.model(lower_pair_name), reg.robot("puma560").chain()
    rng = np.random.default_rng(5)
    structure, p = _params(model, chain, rng)
    q = random_configurations(kinds_of(structure), 4, 1.0, rng)
    if model.pose_jacobian(p, q, structure) is None:
        with pytest.raises(ValueError, match="no analytic parameter Jacobian"):
            identification_jacobian(model, p, q, structure, method="analytic")
    else:
        an = identification_jacobian(model, p, q, structure, length=0.64, method="analytic")
        cs = identification_jacobian(model, p, q, structure, length=0.64,
                                     method="complex-step")
        assert np.max(np.abs(an - cs)) <= ANALYTIC_RTOL * max(1.0, float(np.max(np.abs(cs))))


def _gen(i, j):
    g = np.zeros((4, 4))
    g[i, j] = 1.0
    return g


#: Generators: d/dx of Rz(x) is Rz(x) GZ, of Rx(x) Rx(x) GX; Tz'(x) = TZ, Tx'(x) = TX.
GZ, GX, TZ, TX = _gen(1, 0) - _gen(0, 1), _gen(2, 1) - _gen(1, 2), _gen(2, 3), _gen(0, 3)


def _pose_derivatives(x6):
    """``pose_from_vector(x6)`` and its six derivatives ``(6, 4, 4)``, in closed form:
    ``d exp(hat r) / dr_k = hat(J_l(r) e_k) exp(hat r)`` with the left Jacobian
    ``J_l = I + (1 - cos t)/t^2 K + (t - sin t)/t^3 K^2``."""
    t = pose_from_vector(x6)
    r = np.asarray(x6[3:], dtype=float)
    th = float(np.linalg.norm(r))
    k = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
    if th < 1e-8:
        jl = np.eye(3) + k / 2
    else:
        jl = np.eye(3) + (1 - np.cos(th)) / th**2 * k + (th - np.sin(th)) / th**3 * (k @ k)
    out = np.zeros((6, 4, 4))
    for i in range(3):
        out[i, i, 3] = 1.0
        w = jl[:, i]
        out[3 + i, :3, :3] = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]],
                                       [-w[1], w[0], 0]]) @ t[:3, :3]
    return t, out


class DHAnalytic(DH):
    """DH with a hand-written analytic parameter Jacobian (product rule over the elementary
    factors ``B, J_1 Rz Tz Tx Rx, ..., E``) to exercise ``method="analytic"``."""

    name = "dh_analytic"

    def parameter_jacobian(self, params, q, structure):
        params = np.asarray(params, dtype=float)
        n, nq = len(structure), q.shape[0]
        eye = np.broadcast_to(np.eye(4), (nq, 4, 4))
        factors, derivs = [], []  # derivs: (parameter index, factor index, dF)
        base, dbase = _pose_derivatives(params[:6])
        factors.append(np.broadcast_to(base, (nq, 4, 4)))
        derivs += [(j, 0, np.broadcast_to(dbase[j], (nq, 4, 4))) for j in range(6)]
        for i, kind in enumerate(structure):
            factors.append(rot_z(q[:, i]) if kind == "R" else trans_z(q[:, i]))
            theta, d, a, alpha = params[6 + 4 * i: 10 + 4 * i]
            for j, (f, df) in enumerate([(rot_z(theta), rot_z(theta) @ GZ), (trans_z(d), TZ),
                                         (trans_x(a), TX), (rot_x(alpha), rot_x(alpha) @ GX)]):
                factors.append(np.broadcast_to(f, (nq, 4, 4)))
                derivs.append((6 + 4 * i + j, len(factors) - 1, np.broadcast_to(df, (nq, 4, 4))))
        tool, dtool = _pose_derivatives(params[6 + 4 * n:])
        factors.append(np.broadcast_to(tool, (nq, 4, 4)))
        derivs += [(6 + 4 * n + j, len(factors) - 1, np.broadcast_to(dtool[j], (nq, 4, 4)))
                   for j in range(6)]
        prefix, acc = [], eye
        for f in factors:
            prefix.append(acc)
            acc = acc @ f
        suffix, acc = [None] * len(factors), eye
        for idx in range(len(factors) - 1, -1, -1):
            suffix[idx] = acc
            acc = factors[idx] @ acc
        jac = np.zeros((nq, 4, 4, params.size))
        for j, fi, df in derivs:
            jac[..., j] = prefix[fi] @ df @ suffix[fi]
        return jac


@pytest.mark.parametrize("spec", ["puma560", "ur5", ("RRPRRR", "generic", 9),
                                  ("PPP", "generic", 9)],
                         ids=["puma560", "ur5", "random-RRPRRR", "random-PPP"])
def test_analytic_path_equals_complex_step(reg, spec):
    """``method="analytic"`` (pose rows and column scaling of a model's own dT/dp) agrees with
    the complex step; and so the complex step agrees with an independent exact derivative."""
    model, chain = DHAnalytic(), _chain(reg, spec)
    rng = np.random.default_rng(6)
    structure, p = _params(model, chain, rng)
    p[9:6 + 4 * chain.n:4] += 0.3  # twist angles away from the extraction's special values
    length = chain.characteristic_length()
    q = random_configurations(kinds_of(structure), 6, length, rng)
    an = identification_jacobian(model, p, q, structure, length=length, method="analytic")
    cs = identification_jacobian(model, p, q, structure, length=length)
    scale = max(1.0, float(np.max(np.abs(cs))))
    assert np.max(np.abs(an - cs)) <= ANALYTIC_RTOL * scale
    # the analytic Jacobian is not trivially the same object: FD differs from it at ~eps/h
    fd = identification_jacobian(model, p, q, structure, length=length, method="central")
    assert 0 < np.max(np.abs(an - fd)) <= FD_RTOL * scale


# ----------------------------------------------------------------------------- method choice
class RealOnlyDH(DH):
    """DH whose link constants drop the imaginary part: complex step silently gives zero."""

    name = "dh_real_only"

    def link_constants(self, params, structure):
        return super().link_constants(np.real(params), structure)


def test_a_model_dropping_the_imaginary_part_is_detected_and_falls_back(reg):
    from kinmodels.calibration.identification import jacobian_method

    chain = reg.robot("puma560").chain()
    rng = np.random.default_rng(4)
    model, exact = RealOnlyDH(), reg.model("dh")
    structure, p = _params(exact, chain, rng)
    length = chain.characteristic_length()
    q = random_configurations(kinds_of(structure), 8, length, rng)
    choice = jacobian_method(model, p, q, structure)
    assert choice.method == "central" and "imaginary part" in choice.reason
    assert jacobian_method(exact, p, q, structure).method == "analytic"
    jac = identification_jacobian(model, p, q, structure, length=length)
    ref = identification_jacobian(exact, p, q, structure, length=length)
    assert np.max(np.abs(jac - ref)) <= FD_RTOL * max(1.0, float(np.max(np.abs(ref))))
    assert numerical_rank(jac)[0] == numerical_rank(ref)[0]
    assert dependent_columns(jac, numerical_rank(jac)[0]) == \
        dependent_columns(ref, numerical_rank(ref)[0])


class MutatingDH(DH):
    """DH whose link code writes into the arrays it is handed."""

    name = "dh_mutating"

    def link_constants(self, params, structure):
        consts = super().link_constants(params.copy(), structure)
        params[:] = 7.0
        return consts

    def link_derivatives(self, params, structure):  # still DH's product: keep its Jacobian
        return super().link_derivatives(params, structure)


class CachingDH(DH):
    """DH that hands out the same Jacobian array at every call (a cache of its own)."""

    name = "dh_caching"

    def pose_jacobian(self, params, q, structure):
        if not hasattr(self, "kept"):
            self.kept = super().pose_jacobian(params, q, structure)
        return self.kept


def _puma_job(reg, model):
    """``model``'s parameters of the PUMA 560 and 4 readings."""
    chain = reg.robot("puma560").chain()
    return model.from_screw(chain), random_configurations(
        "RRRRRR", 4, chain.characteristic_length(), np.random.default_rng(5))


def test_the_jacobian_never_scales_the_model_s_own_array(reg):
    model = CachingDH()
    p, q = _puma_job(reg, model)
    first = identification_jacobian(model, p, q, "RRRRRR", length=0.5, method="analytic")
    kept = model.kept.copy()
    second = identification_jacobian(model, p, q, "RRRRRR", length=0.5, method="analytic")
    assert np.array_equal(model.kept, kept)  # length 0.5 scales the columns: not in place
    assert np.array_equal(first, second)


def test_the_jacobian_never_hands_the_callers_arrays_to_model_code(reg):
    model = MutatingDH()
    p, q = _puma_job(reg, model)
    p_before, q_before = p.copy(), q.copy()
    for method in ("analytic", "complex-step", "central"):
        identification_jacobian(model, p, q, "RRRRRR", method=method)
    model.pose_jacobian(p, q, "RRRRRR")
    assert np.array_equal(p, p_before) and np.array_equal(q, q_before)
