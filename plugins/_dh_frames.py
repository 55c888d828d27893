"""Shared extraction machinery of the Denavit-Hartenberg family (dh, mdh, hayati, hsu_everett,
dh5): link frames built from the canonical chain's lines, and the parameter-vector layout.

Every convention of the family places a frame ``F_i`` on each joint axis ``i`` (z along the
axis, origin on it) and relates consecutive frames by a product of elementary transforms. The
extraction walks the chain from the base:

* **Frame on axis 1.** ``F_1`` has its origin at the point of axis 1 closest to the base origin
  and its x axis along the base x axis projected off axis 1 (the base y, then z, axis when that
  projection vanishes). The convention's own base frame depends on the robot (the seed), so a
  six-parameter base transform (``plugins/_frames.py``) carries ``F_1``.
* **Prismatic lines.** A prismatic joint has a direction only. Its line is placed through the
  origin of the frame of the previous joint, ``F_{i-1}`` (for joint 1: through the base
  origin). The line then meets (or, if parallel, coincides with) the previous axis there, so
  the link length ``a`` and offset ``d`` to it vanish.
* **Links.** From ``F_i`` (origin ``o`` on axis i, z = axis i) to the line of joint ``i + 1``
  by the DH rule (:func:`dh_link`) or Hayati's rule for nearly parallel axes
  (:func:`hayati_link`); ``F_{i+1} = F_i @ link``. Composing the extracted transform (instead of
  rebuilding the next frame geometrically) keeps every later link consistent with what the
  forward kinematics computes.
* **Last link and tool.** There is no axis ``n + 1``: the last link's parameters are zero and
  the tool transform is ``F_n^-1 T0`` (six parameters).

Pure numpy, unbatched (extraction runs once per chain). The link transforms used by the
forward kinematics are built from :mod:`kinmodels.kinematics.screw` elementary transforms, which
are complex-step safe.
"""

from __future__ import annotations

import numpy as np

from kinmodels.kinematics.dh_table import dh_link_transform as dh_transform  # Rz Tz Tx Rx
from kinmodels.kinematics.geometry import (
    common_normal,
    cross3,
    dot3,
    norm3,
    perpendicular_unit,
    signed_angle,
)
from kinmodels.kinematics.geometry import frame as make_frame
from kinmodels.kinematics.screw import inverse_transform, rot_x, rot_y, rot_z, trans_x
from kinmodels.kinematics.twists import factor_product
from kinmodels.model import Parameter

from ._frames import params_from_pose, pose_from_params, pose_parameters

#: Lines closer than this (relative to the chain's characteristic length) are treated as
#: meeting (intersecting axes: the common normal is taken along ``z_i x z_{i+1}``, Paul's
#: choice, instead of being oriented by the tiny offset) or, for parallel lines, as coincident
#: (the previous x axis is kept). Only the choice of sign/direction depends on it; the residual
#: it ignores is below 1e-12 L, two orders under the 1e-10 L accuracy the tests demand.
MEET_TOLERANCE = 1e-12

#: The angle (rad) between two axis lines below which Hayati-Mirmirani's link (rotation beta
#: about y, no offset d) replaces the DH link. pi/4 is where the two forms are equally well
#: conditioned: for lines at angle phi the DH offset grows like L/sin(phi) and the Hayati
#: in-plane intersection like L/cos(phi), with sensitivities L cos(phi)/sin(phi)^2 and
#: L sin(phi)/cos(phi)^2; both are at most about sqrt(2) L at the crossover, and beta stays
#: within [-pi/4, pi/4], far from its gimbal singularity at +-pi/2.
NEAR_PARALLEL_ANGLE = np.pi / 4


def line_angle(u1, u2) -> float:
    """Angle (rad, in [0, pi/2]) between two lines of unit directions ``u1``, ``u2``."""
    return float(np.arctan2(norm3(cross3(u1, u2)), abs(dot3(u1, u2))))


def near_parallel_pairs(chain, threshold: float = NEAR_PARALLEL_ANGLE) -> list[bool]:
    """For each joint ``i``: whether axes ``i`` and ``i + 1`` are within ``threshold`` (rad) of
    parallel (the last joint: always False)."""
    axes = chain.axes
    flags = [line_angle(axes[i], axes[i + 1]) < threshold for i in range(chain.n - 1)]
    return flags + [False]


def first_frame(chain) -> np.ndarray:
    """``F_1``: origin at the point of axis 1 nearest the base origin, z along axis 1, x the
    base x axis projected off it."""
    j = chain.joints[0]
    z = j.axis
    origin = j.point if j.kind == "R" else np.zeros(3)
    return make_frame(origin, z, perpendicular_unit(z, hint=np.array([1.0, 0.0, 0.0])))


def dh_link(frame, p, u, length) -> tuple[float, float, float, float]:
    """DH link ``(theta, d, a, alpha)`` from ``frame`` (z on axis i, origin on it) to the line
    through ``p`` with direction ``u``: ``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` puts a frame on that
    line with its x axis along the common normal.

    Skew lines: the unique common normal, oriented from axis i to the next line (``a >= 0``).
    Intersecting lines: ``x = z x u`` (``a = 0``). Parallel lines: the normal through the
    frame origin (``d = 0``); coincident lines: additionally the current x axis (``theta = 0``).
    Nearly parallel lines give ``d ~ L/angle``: that is DH's own rule, not an error.
    """
    z, x0, o = frame[:3, 2], frame[:3, 0], frame[:3, 3]
    tol = MEET_TOLERANCE * length
    rel = np.asarray(p, dtype=float) - o
    # the foot of the common normal on axis i is o + d z (for parallel lines: o itself, d = 0)
    d, _, parallel = common_normal(o, z, p, u)
    if parallel:
        w = rel - dot3(rel, z) * z
        a = norm3(w)
        if a <= tol:
            x, a = x0, dot3(w, x0)
        else:
            x = w / a
    else:
        n = cross3(z, u)
        x = n / norm3(n)
        a = dot3(rel, x)
        if a < -tol:
            x, a = -x, -a
    theta = signed_angle(x0, x, z)
    alpha = signed_angle(z, u, x)
    return theta, d, a, alpha


def hayati_link(frame, p, u, length) -> tuple[float, float, float, float]:
    """Hayati-Mirmirani link ``(theta, a, alpha, beta)``: ``Rz(theta) Tx(a) Rx(alpha) Ry(beta)``
    from ``frame`` to the line through ``p`` along ``u`` (not perpendicular to the frame's z).

    The new origin is where the line pierces the x-y plane of ``frame``; ``theta``, ``a`` locate
    it in that plane (``theta = 0`` when it is the frame origin itself); ``alpha``, ``beta`` turn
    z onto ``u``: in the rotated frame ``u = (sin b, -sin a cos b, cos a cos b)``, ``|b| <= pi/2``.
    """
    z, x0, o = frame[:3, 2], frame[:3, 0], frame[:3, 3]
    p = np.asarray(p, dtype=float)
    c = dot3(u, z)
    pierce = p + (dot3(o - p, z) / c) * u
    w = pierce - o
    w = w - dot3(w, z) * z
    a = norm3(w)
    if a <= MEET_TOLERANCE * length:
        x, a = x0, dot3(w, x0)
    else:
        x = w / a
    theta = signed_angle(x0, x, z)
    y = cross3(z, x)
    ux, uy, uz = dot3(u, x), dot3(u, y), dot3(u, z)
    alpha = float(np.arctan2(-uy, uz))
    beta = float(np.arctan2(ux, np.hypot(uy, uz)))
    return theta, a, alpha, beta


def hayati_transform(theta, a, alpha, beta):
    """``Rz(theta) Tx(a) Rx(alpha) Ry(beta)`` (complex-step safe)."""
    return rot_z(theta) @ trans_x(a) @ rot_x(alpha) @ rot_y(beta)


def walk(chain, link):
    """Walk the chain from the base. ``link(i, frame, point, axis, length)`` returns the link
    values from ``F_{i+1}`` (0-based ``i``) to joint ``i + 2``'s line and their transform.

    Returns ``(F_1, [values per link i = 1..n-1], tool)`` with ``tool = F_n^-1 T0``.
    """
    length = chain.characteristic_length()
    frame = first_frame(chain)
    base = frame.copy()
    values = []
    for i in range(chain.n - 1):
        nxt = chain.joints[i + 1]
        point = nxt.point if nxt.kind == "R" else frame[:3, 3].copy()
        vals, t = link(i, frame, point, nxt.axis, length)
        values.append(vals)
        frame = frame @ np.asarray(t, dtype=float)
    return base, values, inverse_transform(frame) @ chain.tool


def dh_walk(chain):
    """:func:`walk` with the DH rule on every link: values ``(theta, d, a, alpha)``."""
    def link(i, frame, point, axis, length):
        v = dh_link(frame, point, axis, length)
        return v, dh_transform(*v)
    return walk(chain, link)


def layout_parameters(kinds: str, fields_per_joint) -> tuple[Parameter, ...]:
    """Base (6), then per joint ``i`` (1-based) the ``(name, unit, role)`` entries of
    ``fields_per_joint(i, kind)``, then tool (6)."""
    out = list(pose_parameters("base"))
    for i, kind in enumerate(kinds, start=1):
        out += [Parameter(name, unit, i, role) for name, unit, role in fields_per_joint(i, kind)]
    return tuple(out + list(pose_parameters("tool")))


def theta_d_roles(kind: str) -> tuple[str, str]:
    """Roles of ``theta`` and ``d``: the joint variable's offset is the ``"offset"``."""
    return ("offset", "link") if kind == "R" else ("link", "offset")


def dh_fields(i: int, kind: str) -> list[tuple[str, str, str]]:
    """``(name, unit, role)`` of joint ``i``'s four DH parameters ``theta, d, a, alpha``."""
    rt, rd = theta_d_roles(kind)
    return [(f"theta{i}", "rad", rt), (f"d{i}", "m", rd), (f"a{i}", "m", "link"),
            (f"alpha{i}", "rad", "link")]


def distal_constants(params, widths: list[int], transform) -> list[np.ndarray]:
    """``M_0 ... M_n`` of a distal-frame convention: the base pose, then link ``i``'s transform
    ``transform(i, values)`` (``values`` its ``widths[i]`` parameters), the tool pose after the
    last link."""
    base, links, tool = split(params, widths)
    consts = [base] + [transform(i, v) for i, v in enumerate(links)]
    consts[-1] = consts[-1] @ tool
    return consts


def distal_derivatives(params, codes_per_link) -> list[tuple[np.ndarray, np.ndarray]]:
    """Exact derivatives of :func:`distal_constants` (for
    :meth:`~kinmodels.SerialLinkModel.link_derivatives`) when link ``i``'s transform is the
    product of the elementary factors ``codes_per_link[i]`` (``"rz"``, ``"tx"``, ...) of its
    parameters in order: per constant ``M_0 ... M_n`` the parameter indices and their left
    twists ``(m, 6)``. ``params`` real."""
    p = np.asarray(params, dtype=float)
    _, tw = factor_product([("pose", p[:6])])
    out, k = [(np.arange(6), tw)], 6
    for i, codes in enumerate(codes_per_link):
        factors = [(c, p[k + e]) for e, c in enumerate(codes)]
        idx = list(range(k, k + len(codes)))
        k += len(codes)
        if i == len(codes_per_link) - 1:  # the tool pose follows the last link
            factors.append(("pose", p[k:k + 6]))
            idx += range(k, k + 6)
        _, tw = factor_product(factors)
        out.append((np.array(idx), tw))
    return out


def split(params, per_joint: list[int]):
    """``(base pose (4, 4), [per-joint slices], tool pose (4, 4))`` of a parameter vector."""
    base = pose_from_params(params[:6])
    links, k = [], 6
    for m in per_joint:
        links.append(params[k:k + m])
        k += m
    return base, links, pose_from_params(params[k:k + 6])


def pack(base, per_joint_values, tool) -> np.ndarray:
    """Inverse of :func:`split` for extracted values."""
    parts = [params_from_pose(base)] + [np.asarray(v, dtype=float) for v in per_joint_values]
    return np.concatenate(parts + [params_from_pose(tool)])
