"""Exact derivatives of link constants, as left twists, carried to the tool: pure numpy.

Derivatives are *left twists*: ``dM/dp = hat(zeta) M`` with ``zeta = (v, w)`` expressed in the
frame where ``M`` starts. For an elementary factor ``exp(hat(e) p)`` (a rotation about or
translation along a coordinate axis) ``zeta = e``; in a product ``A B`` a twist of ``B`` becomes
``Ad(A) zeta_B``; for the pose ``[R(r), t]`` of a translation and a rotation vector ``r``:
``zeta = (e_k, 0)`` for ``t_k`` and ``(t x w, w)``, ``w = J_l(r) e_k``, for ``r_k``, with the
SO(3) left Jacobian ``J_l(r) = I + (1 - cos t)/t^2 K + (t - sin t)/t^3 K^2`` (``K = hat(r)``,
``t = |r|``).

At the tool, a twist ``zeta`` of ``M_i`` seen from the frame ``G_i = M_0 J_1 ... J_i`` where
``M_i`` starts gives the tool position derivative ``R_G v + w_s x (p_T - p_G)`` and the rotation
rate ``w_s = R_G w`` in the base frame (:func:`carry_to_tool`). A serial-link model offers them
through :meth:`kinmodels.SerialLinkModel.link_derivatives`; the frames ``G_i`` come from one
pass of :func:`kinmodels.kinematics.serial.link_product`.
"""

from __future__ import annotations

import numpy as np

from kinmodels.errors import ModelContractError
from kinmodels.kinematics.geometry import cross_last
from kinmodels.kinematics.screw import _rodrigues_coefficients, hat
from kinmodels.kinematics.serial import (
    factor_chain,
    link_frames,
    link_product,
    scalar_rodrigues,
    small_poses,
    unit_line_rotation,
)


def pose_with_twists(p6):
    """Poses ``(L, 4, 4)`` of ``(L, 6)`` vectors ``(x, y, z, rx, ry, rz)`` (translation, then
    rotation vector) and their left twists ``(L, 6, 6)`` (one row per vector entry)."""
    p6 = np.asarray(p6, dtype=float)
    if p6.shape[0] <= _SMALL_POSES:
        return _small_pose_with_twists(p6)
    r = p6[:, 3:]
    k = hat(r)
    k2 = k @ k
    a, b, c = _rodrigues_coefficients(np.sum(r * r, axis=-1))
    eye = np.eye(3)
    rot = eye + a[:, None, None] * k + b[:, None, None] * k2
    jl = eye + b[:, None, None] * k + c[:, None, None] * k2  # SO(3) left Jacobian
    out = np.zeros((p6.shape[0], 4, 4))
    out[:, :3, :3] = rot
    out[:, :3, 3] = p6[:, :3]
    out[:, 3, 3] = 1
    tw = np.zeros((p6.shape[0], 6, 6))
    tw[:, [0, 1, 2], [0, 1, 2]] = 1
    w = np.swapaxes(jl, 1, 2)  # row k is J_l e_k
    tw[:, 3:, 3:] = w
    tw[:, 3:, :3] = cross_last(p6[:, None, :3], w)
    return out, tw


#: Up to this many vectors :func:`pose_with_twists` works in Python floats: for a base and a
#: tool pose 14 us against 80 us for the ~25 numpy calls of the batched formulas (measured).
_SMALL_POSES = 8


def _small_pose_with_twists(p6):
    """:func:`pose_with_twists` of a few float vectors in Python floats: the poses of
    :func:`kinmodels.kinematics.serial.small_poses`, and the twists' ``J_l = I + b K + c K^2`` with
    ``K^2 = r r^T - t^2 I``."""
    twists = []
    for x, y, z, rx, ry, rz in p6.tolist():
        t2 = rx * rx + ry * ry + rz * rz
        _, b, c = scalar_rodrigues(t2)
        xy, xz, yz = rx * ry, rx * rz, ry * rz
        jl = ((1 + c * (rx * rx - t2), c * xy - b * rz, c * xz + b * ry),
              (c * xy + b * rz, 1 + c * (ry * ry - t2), c * yz - b * rx),
              (c * xz - b * ry, c * yz + b * rx, 1 + c * (rz * rz - t2)))
        rows = [(1.0, 0.0, 0.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0, 0.0, 0.0),
                (0.0, 0.0, 1.0, 0.0, 0.0, 0.0)]
        for k in range(3):  # row 3 + k: (p x w, w) with w = J_l e_k, column k of J_l
            wx, wy, wz = jl[0][k], jl[1][k], jl[2][k]
            rows.append((y * wz - z * wy, z * wx - x * wz, x * wy - y * wx, wx, wy, wz))
        twists.append(rows)
    return small_poses(p6), np.array(twists, dtype=float).reshape(len(twists), 6, 6)


def transport(t: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """``Ad(t) zeta``: twists ``(..., 6)`` given in the frame ``t`` ``(4, 4)`` expressed where
    ``t`` starts."""
    return zeta @ adjoint(t).T


def adjoint(t: np.ndarray) -> np.ndarray:
    """``Ad(t)`` ``(6, 6)`` of a transform ``(4, 4)``, for twists ordered ``(v, w)``:
    ``[[R, hat(p) R], [0, R]]``."""
    r, p = t[:3, :3], t[:3, 3]
    out = np.zeros((6, 6), dtype=np.result_type(t, float))
    out[:3, :3] = out[3:, 3:] = r
    out[:3, 3:] = hat(p) @ r
    return out


def factor_product(factors):
    """One link constant and its parameters' left twists from a list of factors.

    ``factors``: ``(kind, value)`` with kind ``rx ry rz tx ty tz`` (one parameter), ``"pose"``
    (value a 6-vector, six parameters) or ``"const"`` (value a ``(4, 4)`` transform, none).
    Returns ``(M (4, 4), twists (m, 6))``, one twist row per parameter in factor order.
    """
    acc = np.eye(4)
    rows = []
    for kind, value in factors:
        if kind == "const":
            m, tw = np.asarray(value, dtype=float), np.zeros((0, 6))
        elif kind == "pose":
            m, tw = pose_with_twists(np.asarray(value, dtype=float)[None])
            m, tw = m[0], tw[0]
        else:
            m, tw = factor_chain([kind], np.array([[float(np.real(value))]]), twists=True)
            m, tw = m[0], tw[0]
        rows.append(transport(acc, tw))
        acc = acc @ m
    return acc, np.concatenate(rows, axis=0) if rows else np.zeros((0, 6))


#: From this many readings :func:`link_pose_jacobian` works link by link, each link's
#: parameters only; below it, one product of all frames by all twists (the per-link loop's
#: Python steps cost more than the product there). Measured on the PUMA 560's MDH pose
#: Jacobian, one thread, process time (one product against link by link): 512 readings 3.9
#: and 7.1 ms, 2048 14.4 and 19.0 ms, 8192 38-39 and 38-40 ms, 16384 82-89 and 74-77 ms.
BY_LINK_FROM = 8192


def link_pose_jacobian(consts, kinds: str, q: np.ndarray, derivatives, k: int,
                       signs=None) -> np.ndarray:
    """Tool pose derivatives ``(N, 6, k)``: rows ``(dp_tool, w)`` in the base frame.

    ``derivatives``: for each ``M_i`` a pair ``(indices (m_i,), left twists (m_i, 6))`` (see
    the module docstring); float ``consts``, readings ``q`` ``(N, n)``.

    A left twist ``(v, w)`` of ``M_i``, seen from ``G_i = (R_i, o_i)``, moves the tool point by
    ``R_i v + (o_i - p_T) x R_i w`` and turns it at ``R_i w``; a parameter moving several
    constants gets the sum of their contributions. Summed over links, both are one matrix
    product: the frames side by side, ``[R_0 .. R_n, hat(o_0 - p_T) R_0 .. hat(o_n - p_T)
    R_n]`` ``(N * 3, 6 (n + 1))``, times the twists stacked by link, each in the column of its
    parameter; from :data:`BY_LINK_FROM` readings the same sums link by link, configurations
    last (contiguous), laid out ``(N, 6, k)`` once.
    """
    nconf, nl = q.shape[0], len(derivatives)
    # frames G_0 (the base) .. G_n, configurations last: (n + 1, 3, 3, N); levers o_i - p_T
    rot = np.empty((nl, 3, 3, nconf))
    lever = np.empty((nl, 3, nconf))
    rot[0] = lever[0] = 0
    rot[0, 0, 0] = rot[0, 1, 1] = rot[0, 2, 2] = 1
    tool = link_product(np.asarray(consts, dtype=float), kinds, q, signs=signs,
                        frames=(rot[1:], lever[1:]))
    lever -= tool[:, :3, 3].T
    # (link, parameter) pairs are unique (indices are unique within a link)
    links = np.repeat(np.arange(nl), [len(i) for i, _ in derivatives])
    idx = np.concatenate([np.asarray(i, dtype=int) for i, _ in derivatives])
    tw = np.concatenate([np.asarray(t, dtype=float).reshape(-1, 6) for _, t in derivatives])
    pairs = links * k + idx
    if idx.size and (idx.min() < 0 or idx.max() >= k or bool(np.any(np.diff(np.sort(pairs)) == 0))):
        # no method named here: the caller (SerialLinkModel.pose_jacobian) adds the model
        # and the method, link_derivatives, whose output this is
        raise ModelContractError(f"each link needs unique parameter indices in [0, {k})")
    if tw.shape != (idx.size, 6):
        raise ModelContractError(f"{tw.shape[0]} twists for {idx.size} parameter indices")
    if nconf >= BY_LINK_FROM:
        return _by_link(rot, lever, links, idx, tw, k)
    lin, ang = np.zeros((nl, 3, k)), np.zeros((nl, 3, k))
    lin[links, :, idx] = tw[:, :3]
    ang[links, :, idx] = tw[:, 3:]
    # [R_i, hat(o_i - p_T) R_i] side by side: (N * 3, 2 * 3 (n + 1)), row (n, i), column
    # (part, l, j); hat(o - p) R column by column: (o - p) x R[:, j]
    side = np.empty((nconf, 3, 2, nl, 3))
    side[:, :, 0] = rot.transpose(3, 1, 0, 2)
    o0, o1, o2 = lever[:, 0, None], lever[:, 1, None], lever[:, 2, None]
    hor = np.empty_like(rot)
    hor[:, 0] = o1 * rot[:, 2] - o2 * rot[:, 1]
    hor[:, 1] = o2 * rot[:, 0] - o0 * rot[:, 2]
    hor[:, 2] = o0 * rot[:, 1] - o1 * rot[:, 0]
    side[:, :, 1] = hor.transpose(3, 1, 0, 2)
    side = side.reshape(nconf * 3, 6 * nl)
    lin, ang = lin.reshape(nl * 3, k), ang.reshape(nl * 3, k)
    jac = np.empty((nconf, 6, k))
    jac[:, :3] = (side @ np.concatenate([lin, ang])).reshape(nconf, 3, k)
    jac[:, 3:] = (side[:, :3 * nl] @ ang).reshape(nconf, 3, k)
    return jac


#: Readings per chunk of :func:`_by_link`: a chunk's sums, ``(6, k, c)``, stay in the cache
#: while every link adds to them and while they are turned to readings first (measured, 16384
#: readings of 45 parameters: the sums laid out ``(6, k, N)`` 9 ms, one transposed copy of
#: them to ``(N, 6, k)`` 40 ms; chunk by chunk, both 37 ms).
BY_LINK_CHUNK = 1024


def _by_link(rot, lever, links, idx, tw, k) -> np.ndarray:
    """:func:`link_pose_jacobian`'s sums link by link: ``(N, 6, k)`` from the frames ``rot``
    ``(n + 1, 3, 3, N)``, the levers ``(n + 1, 3, N)`` and each pair's link, parameter index
    and twist; chunk by chunk of :data:`BY_LINK_CHUNK` readings, each row of a frame times a
    link's twists one product ``(m, 3) @ (3, c)``."""
    nconf = rot.shape[-1]
    out = np.empty((nconf, 6, k))
    per_link = [(link, idx[links == link], tw[links == link]) for link in range(len(rot))]
    per_link = [(link, ind, ind.size, v[:, :3], v[:, 3:]) for link, ind, v in per_link
                if ind.size]
    for start in range(0, nconf, BY_LINK_CHUNK):
        part = slice(start, min(start + BY_LINK_CHUNK, nconf))
        width = part.stop - start
        sums = np.zeros((6, k, width))
        lin, ang = np.empty((3, k, width)), np.empty((3, k, width))
        for link, ind, m, v, w in per_link:
            frame = rot[link, :, :, part]
            for r in range(3):  # row r of R_i v and of R_i w
                np.matmul(v, frame[r], out=lin[r, :m])
                np.matmul(w, frame[r], out=ang[r, :m])
            o0, o1, o2 = lever[link, :, part]
            a0, a1, a2 = ang[0, :m], ang[1, :m], ang[2, :m]
            sums[0, ind] += lin[0, :m] + o1 * a2 - o2 * a1
            sums[1, ind] += lin[1, :m] + o2 * a0 - o0 * a2
            sums[2, ind] += lin[2, :m] + o0 * a1 - o1 * a0
            sums[3:, ind] += ang[:, :m]
        out[part] = sums.transpose(2, 0, 1)
    return out


def corrected_pose_jacobian(consts, kinds: str, q: np.ndarray, derivatives, k: int,
                            corrections: dict, signs=None) -> np.ndarray:
    """Tool pose derivatives ``(N, 6, k)`` of ``M_0 C_1 J_1 M_1 ... C_n J_n M_n``, joint ``i``
    moving by ``C_i(q) J_i(q_i)`` (a higher-pair joint; ``C_i`` the identity if absent).

    ``derivatives``: as for :func:`link_pose_jacobian` (left twists of each ``M_i`` in the
    frame where it starts, now ``G_i = F_i C_i J_i``). ``corrections`` maps a 0-based joint to
    ``(C (N, 4, 4), indices (m,), twists (N, m, 6))``: ``dC/dp = hat(twist) C`` per
    configuration, a left twist in the frame ``F_i`` where ``C_i`` starts (for ``C = exp(xi)``
    with ``xi`` linear in the parameters: the SE(3) left Jacobian :func:`se3_left_jacobian`
    of ``xi`` times ``dxi/dp``). Float ``consts``, readings ``q`` ``(N, n)``.
    """
    nconf = q.shape[0]
    before, after, tool = link_frames(consts, kinds, q,
                                      {i: c[0] for i, c in corrections.items()}, signs)
    jac = np.zeros((nconf, 6, k))
    p_tool = tool[:, :3, 3]
    # one batched product per factor (a loop over links, not configurations); a parameter
    # moving several factors gets the sum of their columns
    for i, (ind, tw) in enumerate(derivatives):
        ind = np.asarray(ind, dtype=int)
        if ind.size == 0:
            continue
        tw = np.asarray(tw, dtype=float).reshape(-1, 6)
        if i == 0:  # M_0 starts at the base: the twist is already in the base frame
            rot, origin = np.broadcast_to(np.eye(3), (nconf, 3, 3)), np.zeros((nconf, 3))
        else:
            rot, origin = after[:, i - 1, :3, :3], after[:, i - 1, :3, 3]
        carry_to_tool(jac, ind, tw, rot, origin, p_tool)
    for i, (_, ind, tw) in corrections.items():
        carry_to_tool(jac, np.asarray(ind, dtype=int), np.asarray(tw, dtype=float),
                      before[:, i, :3, :3], before[:, i, :3, 3], p_tool)
    return jac


def distal_derivatives(params, n_links: int, codes) -> list:
    """:meth:`~kinmodels.SerialLinkModel.link_derivatives` of :func:`distal_constants`."""
    width = len(codes)
    params = np.asarray(params, dtype=float)
    links, tw = factor_chain(codes, params[6:6 + n_links * width].reshape(n_links, width),
                             twists=True)
    _, ptw = pose_with_twists(np.stack([params[:6], params[6 + n_links * width:]]))
    index = np.arange(12 + n_links * width)  # the last link's and the tool's run on
    out = [(index[:6], ptw[0])]
    out += [(index[6 + width * i:6 + width * (i + 1)], tw[i]) for i in range(n_links - 1)]
    out.append((index[6 + width * (n_links - 1):],
                np.concatenate([tw[-1], transport(links[-1], ptw[1])])))
    return out


def line_frame_rates(b) -> np.ndarray:
    """``(..., 3, 3)``: row ``k`` is ``vee(dR/db_k R^T)`` for the rotation ``R(b / |b|)`` taking z
    onto a unit ``b`` of :func:`kinmodels.kinematics.serial.line_constants` (the CPC rotation;
    real, non-unit ``b`` ``(..., 3)``): the rotation rate, in the frame ``R`` starts in, per
    component
    of ``b``."""
    b = np.asarray(b, dtype=float)
    norm = np.sqrt(np.sum(b * b, axis=-1))[..., None]
    u = b / norm
    ux, uy, uz = u[..., 0], u[..., 1], u[..., 2]
    c = 1 / (1 + uz)
    zero, one = np.zeros_like(ux), np.ones_like(ux)
    d_u = np.stack([  # dR/du_x, dR/du_y, dR/du_z of the matrix R(u): (..., 3, 3, 3)
        [[-2 * ux * c, -uy * c, one], [-uy * c, zero, zero], [-one, zero, zero]],
        [[zero, -ux * c, zero], [-ux * c, -2 * uy * c, one], [zero, -one, zero]],
        [[ux * ux * c * c, ux * uy * c * c, zero], [ux * uy * c * c, uy * uy * c * c, zero],
         [zero, zero, one]]])
    d_u = np.moveaxis(d_u, (0, 1, 2), (-3, -2, -1))
    du_db = (np.eye(3) - u[..., :, None] * u[..., None, :]) / norm[..., None]  # symmetric
    rot = unit_line_rotation(u)
    d_b = np.einsum("...jk,...jab->...kab", du_db, d_u) @ np.swapaxes(rot, -1, -2)[..., None, :, :]
    return np.stack([d_b[..., 2, 1], d_b[..., 0, 2], d_b[..., 1, 0]], axis=-1)


def compose(*parts):
    """``(M, indices, twists)`` of a product of parts, each ``(M_k (4, 4), indices_k (m_k,),
    twists_k (m_k, 6))`` with left twists in the frame where ``M_k`` starts."""
    acc = np.eye(4)
    idx, rows = [], []
    for m, i, tw in parts:
        idx.append(np.asarray(i, dtype=int))
        rows.append(transport(acc, np.asarray(tw, dtype=float)))
        acc = acc @ m
    return acc, np.concatenate(idx), np.concatenate(rows, axis=0)


def carry_to_tool(jac, idx, zeta, rot, origin, p_tool) -> None:
    """Add to ``jac`` ``(N, 6, k)`` the columns ``idx`` of left twists ``zeta`` (``(m, 6)`` or
    per configuration ``(N, m, 6)``) of a factor starting at the frames ``rot (N, 3, 3)``,
    ``origin (N, 3)``, for the tool positions ``p_tool (N, 3)``."""
    if zeta.ndim == 2:
        w = rot @ zeta[:, 3:].T  # (N, 3, m)
        v = rot @ zeta[:, :3].T
    else:
        w = rot @ np.swapaxes(zeta[..., 3:], 1, 2)
        v = rot @ np.swapaxes(zeta[..., :3], 1, 2)
    lever = (p_tool - origin)[:, :, None]
    v[:, 0] += w[:, 1] * lever[:, 2] - w[:, 2] * lever[:, 1]
    v[:, 1] += w[:, 2] * lever[:, 0] - w[:, 0] * lever[:, 2]
    v[:, 2] += w[:, 0] * lever[:, 1] - w[:, 1] * lever[:, 0]
    jac[:, :3, idx] += v
    jac[:, 3:, idx] += w


def se3_left_jacobian(x: np.ndarray) -> np.ndarray:
    """Left Jacobian ``(..., 6, 6)`` of SE(3) at twists ``x`` ``(..., 6)`` ordered ``(v, w)``:
    ``exp(hat(x + dx)) = exp(hat(J dx)) exp(hat(x))`` to first order. Blocks ``[[J_l, Q],
    [0, J_l]]`` with the SO(3) left Jacobian ``J_l`` and ``Q`` of Barfoot and Furgale,
    "Associating uncertainty with three-dimensional poses for use in estimation problems",
    IEEE T-RO 30(3), 2014, eq. (102); series below ``|w|^2 = 1e-2``."""
    x = np.asarray(x, dtype=float)
    rho, phi = hat(x[..., :3]), hat(x[..., 3:])
    t2 = np.sum(x[..., 3:] ** 2, axis=-1)
    _, b, c1 = _rodrigues_coefficients(t2)
    small = t2 < 1e-2
    safe = np.where(small, 1.0, t2)
    t = np.sqrt(safe)
    c2 = np.where(small, 1 / 24 - t2 / 720 + t2 ** 2 / 40320, (0.5 - b) / safe)
    c3 = np.where(small, 1 / 120 - t2 / 2520 + t2 ** 2 / 120960,
                  (2 * t - 3 * np.sin(t) + t * np.cos(t)) / (2 * safe * safe * t))
    c1, c2, c3 = (c[..., None, None] for c in (c1, c2, c3))
    pr, rp = phi @ rho, rho @ phi
    prp = pr @ phi
    pp = phi @ phi
    q = (0.5 * rho + c1 * (pr + rp + prp) + c2 * (phi @ pr + rp @ phi - 3 * prp)
         + c3 * (prp @ phi + phi @ prp))
    jl = np.eye(3) + b[..., None, None] * phi + c1 * pp
    out = np.zeros(x.shape[:-1] + (6, 6))
    out[..., :3, :3] = jl
    out[..., 3:, 3:] = jl
    out[..., :3, 3:] = q
    return out
