"""Standard DH tables -> canonical chains, checked against the DH product written out here."""

from __future__ import annotations

import numpy as np
import pytest

from kinmodels.errors import ChainError
from kinmodels.kinematics.chain import forward_kinematics
from kinmodels.kinematics.dh_table import screw_from_dh
from kinmodels.kinematics.screw import pose_error
from kinmodels.robots import PUMA560_DH

#: Two double-precision evaluations of a product of at most 8 link transforms (lengths <= ~1,
#: angles <= pi) differ by ~1e-15; 1e-12 (m, rad) leaves three orders of margin.
DH_TOL = 1e-12


def dh_product(rows, q, tool=None):
    """Independent FK: explicit matrices Rz(theta) Tz(d) Tx(a) Rx(alpha), one joint at a time."""
    t = np.eye(4)
    for (theta, d, a, alpha, kind), qi in zip(rows, q):
        if kind == "R":
            theta = theta + qi
        else:
            d = d + qi
        ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
        rz = np.array([[ct, -st, 0, 0], [st, ct, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
        tz = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, d], [0, 0, 0, 1]])
        tx = np.array([[1, 0, 0, a], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
        rx = np.array([[1, 0, 0, 0], [0, ca, -sa, 0], [0, sa, ca, 0], [0, 0, 0, 1]])
        t = t @ rz @ tz @ tx @ rx
    return t if tool is None else t @ tool


def assert_close(a, b, tol=DH_TOL):
    dp, dr = pose_error(a, b)
    assert np.max(dp) <= tol and np.max(dr) <= tol, (np.max(dp), np.max(dr))
    return float(np.max(dp)), float(np.max(dr))


def test_puma560_matches_explicit_dh_product():
    chain = screw_from_dh(PUMA560_DH)
    assert chain.structure == "RRRRRR" and chain.names == tuple(f"j{i}" for i in range(1, 7))
    rng = np.random.default_rng(560)
    q = rng.uniform(-np.pi, np.pi, size=(200, 6))
    expected = np.array([dh_product(PUMA560_DH, qk) for qk in q])
    dp, dr = assert_close(forward_kinematics(chain, q), expected)
    print(f"puma560 vs explicit DH: position {dp:.2e} m, rotation {dr:.2e} rad")


def test_puma560_known_poses():
    """Closed-form poses of Corke's model: zero angles (L shape) and the 'ready' pose."""
    d1, a2, a3, d3, d4 = 0.67183, 0.4318, 0.0203, 0.15005, 0.4318
    chain = screw_from_dh(PUMA560_DH)
    # qz: the product of the twists Rx(pi/2) Rx(0) Rx(-pi/2) Rx(pi/2) Rx(-pi/2) Rx(0) = I
    np.testing.assert_allclose(chain.tool[:3, :3], np.eye(3), atol=1e-15)
    np.testing.assert_allclose(chain.tool[:3, 3], [a2 + a3, -d3, d1 + d4], atol=1e-15)
    # qr = (0, pi/2, -pi/2, 0, 0, 0): upper arm vertical, forearm straight up
    t = forward_kinematics(chain, [0, np.pi / 2, -np.pi / 2, 0, 0, 0])
    np.testing.assert_allclose(t[:3, 3], [a3, -d3, d1 + a2 + d4], atol=1e-15)


def test_puma560_axes_at_zero():
    """Joint axes and lines are the z axes of DH frames 0..5 at zero (Corke's qz), by hand:
    frame rotations I, Rx(pi/2), Rx(pi/2), I, Rx(pi/2), I; origins 0, 0, (a2, 0, 0),
    (a2 + a3, -d3, 0), (a2 + a3, -d3, d4), (a2 + a3, -d3, d4), all raised by d1."""
    d1, a2, a3, d3, d4 = 0.67183, 0.4318, 0.0203, 0.15005, 0.4318
    chain = screw_from_dh(PUMA560_DH)
    np.testing.assert_allclose(chain.axes, [[0, 0, 1], [0, -1, 0], [0, -1, 0], [0, 0, 1],
                                            [0, -1, 0], [0, 0, 1]], atol=1e-15)
    # points of each line closest to the base origin
    np.testing.assert_allclose(chain.points, [[0, 0, 0], [0, 0, d1], [a2, 0, d1],
                                              [a2 + a3, -d3, 0], [a2 + a3, 0, d1 + d4],
                                              [a2 + a3, -d3, 0]], atol=1e-15)


def test_random_tables_with_prismatic_joints_and_tool():
    rng = np.random.default_rng(1)
    for _ in range(50):
        n = int(rng.integers(1, 9))
        rows = [(rng.uniform(-np.pi, np.pi), rng.uniform(-1, 1), rng.uniform(-1, 1),
                 rng.uniform(-np.pi, np.pi), rng.choice(["R", "R", "P"])) for _ in range(n)]
        tool = dh_product([(0.3, 0.1, 0.2, 0.7, "R")], [rng.uniform(-1, 1)])
        chain = screw_from_dh(rows, tool=tool)
        assert chain.structure == "".join(r[4] for r in rows)
        q = rng.uniform(-np.pi, np.pi, size=(10, n))
        expected = np.array([dh_product(rows, qk, tool) for qk in q])
        assert_close(forward_kinematics(chain, q), expected, tol=DH_TOL * 10)


def test_names_and_errors():
    rows = [(0, 0.1, 0.2, 0.3, "R"), (0, 0, 0.1, 0, "P")]
    assert screw_from_dh(rows, names=["a", "b"]).names == ("a", "b")
    with pytest.raises(ChainError, match="names"):
        screw_from_dh(rows, names=["a"])
    with pytest.raises(ChainError, match="kind"):
        screw_from_dh([(0, 0, 0, 0, "H")])
    with pytest.raises(ChainError, match="5|entries"):
        screw_from_dh([(0, 0, 0, 0)])
    with pytest.raises(ChainError, match="non-finite"):
        screw_from_dh([(0, np.nan, 0, 0, "R")])
    with pytest.raises(ChainError, match="at least one"):
        screw_from_dh([])
