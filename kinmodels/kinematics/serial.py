"""Serial link products: pure numpy, batched over configurations.

A serial-link model's tool pose is ``M_0 J_1(q_1) M_1 ... J_n(q_n) M_n`` with constant
transforms ``M_i`` and joint motions ``J_i`` = ``rot_z(s_i q_i)`` (``"R"``) or
``trans_z(s_i q_i)`` (``"P"``), ``s_i = +-1``; more generally a screw motion
``Rz(a_i q_i) Tz(b_i q_i)`` (:func:`screw_product`). This module builds link constants from
elementary factors and evaluates the product for many readings at once; exact derivatives of
the constants and their transport to the tool are in :mod:`kinmodels.kinematics.twists`.

Speed: for large batches the configurations are the last axis (elementwise steps over
contiguous rows), blocks of :data:`_CHUNK` configurations stay in cache, each joint's rotation
mixes two columns instead of a 4x4 product, each constant is one BLAS call, and ``cos``/``sin``
come from one ``tan`` of the half angle (:func:`cos_sin`). Small batches use stacked 4x4
products (fewest numpy calls).
"""

from __future__ import annotations

import cmath
import functools
import math

import numpy as np

from kinmodels.errors import ParameterError
from kinmodels.kinematics.geometry import cross_last

#: Row of the unit twist ``(v, w)`` of each elementary factor, and the axis it acts on.
_CODES = {"tx": (0, 0), "ty": (0, 1), "tz": (0, 2), "rx": (1, 0), "ry": (1, 1), "rz": (1, 2)}

#: Configurations per block of a large batch: a block's working arrays (~0.7 MB) stay in
#: the L2 cache; whole batches of 10^4 ran 1.6x slower, bound by memory traffic.
_CHUNK = 2048
#: Below this many configurations the product is a chain of stacked 4x4 matrix products
#: (fewer numpy calls); above, each step is one BLAS gemm and a few elementwise operations on
#: long arrays. 48 was the crossover measured on a 6R chain.
_SMALL_BATCH = 48


def factor_chain(codes, values, *, twists: bool = False):
    """Products ``E_1(v_1) ... E_m(v_m)`` of elementary factors for ``L`` links at once.

    ``codes``: ``m`` names among ``rx ry rz tx ty tz``; ``values``: ``(L, m)`` (complex allowed).
    Returns ``(L, 4, 4)``, and if ``twists`` also the left twists ``(L, m, 6)`` of the factors'
    parameters in the frame where each product starts.
    """
    values = np.asarray(values)
    nl = values.shape[0]
    dtype = np.result_type(values, float)
    if not twists and tuple(codes[:4]) in _DH_PREFIXES:
        a, alpha = (2, 3) if codes[2] == "tx" else (3, 2)
        out = _dh_links(values[:, 0], values[:, 1], values[:, a], values[:, alpha], dtype)
        if len(codes) > 4:
            out = out @ factor_chain(codes[4:], values[:, 4:])
        return out
    if twists and dtype == float and nl * len(codes) <= _SMALL_FACTORS:
        return _small_factor_chain(codes, values)
    rot = np.zeros((nl, 3, 3), dtype=dtype)
    rot[:, 0, 0] = rot[:, 1, 1] = rot[:, 2, 2] = 1
    pos = np.zeros((nl, 3), dtype=dtype)
    tw = np.zeros((nl, len(codes), 6), dtype=dtype) if twists else None
    for k, code in enumerate(codes):
        kind, axis = _CODES[code]
        v = values[:, k]
        if tw is not None:  # Ad(prefix) of the unit twist
            col = rot[:, :, axis]
            if kind == 0:
                tw[:, k, :3] = col
            else:
                tw[:, k, 3:] = col
                tw[:, k, :3] = cross_last(pos, col)
        if kind == 0:
            pos = pos + rot[:, :, axis] * v[:, None]
            continue
        i, j = [(1, 2), (2, 0), (0, 1)][axis]
        c, s = np.cos(v)[:, None], np.sin(v)[:, None]
        ci, cj = rot[:, :, i].copy(), rot[:, :, j]
        rot[:, :, i] = c * ci + s * cj
        rot[:, :, j] = c * cj - s * ci
    out = np.zeros((nl, 4, 4), dtype=dtype)
    out[:, :3, :3] = rot
    out[:, :3, 3] = pos
    out[:, 3, 3] = 1
    return (out, tw) if twists else out


#: Up to this many factors (links times factors per link) the twists of :func:`factor_chain`
#: come from Python floats (:func:`_small_factor_chain`): a 6-link DH chain's 24 factors take
#: 39 us there against 79 us in numpy calls on arrays of six rows (measured).
_SMALL_FACTORS = 64


def _small_factor_chain(codes, values):
    """:func:`factor_chain` with twists for a few float links, in Python floats (same
    formulas, same results to round-off)."""
    plan = [(_CODES[code], [(1, 2), (2, 0), (0, 1)][_CODES[code][1]]) for code in codes]
    links, twists = [], []
    for row in values.tolist():
        cols = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]  # columns of the rotation
        px = py = pz = 0.0
        tws = []
        for ((kind, axis), (i, j)), v in zip(plan, row):
            cx, cy, cz = cols[axis]
            if kind == 0:
                tws.append((cx, cy, cz, 0.0, 0.0, 0.0))
                px, py, pz = px + cx * v, py + cy * v, pz + cz * v
                continue
            tws.append((py * cz - pz * cy, pz * cx - px * cz, px * cy - py * cx, cx, cy, cz))
            c, s = math.cos(v), math.sin(v)
            a, b = cols[i], cols[j]
            cols[i] = [c * a[0] + s * b[0], c * a[1] + s * b[1], c * a[2] + s * b[2]]
            cols[j] = [c * b[0] - s * a[0], c * b[1] - s * a[1], c * b[2] - s * a[2]]
        (r00, r10, r20), (r01, r11, r21), (r02, r12, r22) = cols
        links.append([[r00, r01, r02, px], [r10, r11, r12, py], [r20, r21, r22, pz],
                      [0.0, 0.0, 0.0, 1.0]])
        twists.append(tws)
    nl, m = len(links), len(codes)
    return (np.array(links, dtype=float).reshape(nl, 4, 4),
            np.array(twists, dtype=float).reshape(nl, m, 6))


#: Factor orders whose product is DH's link ``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` (Tx and Rx
#: commute), computed in closed form when no twists are asked for.
_DH_PREFIXES = {("rz", "tz", "tx", "rx"), ("rz", "tz", "rx", "tx")}


def _dh_links(theta, d, a, alpha, dtype):
    """``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` ``(L, 4, 4)`` in closed form (Paul's A matrix)."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    out = np.zeros((theta.shape[0], 4, 4), dtype=dtype)
    out[:, 0, 0], out[:, 0, 1], out[:, 0, 2], out[:, 0, 3] = ct, -st * ca, st * sa, a * ct
    out[:, 1, 0], out[:, 1, 1], out[:, 1, 2], out[:, 1, 3] = st, ct * ca, -ct * sa, a * st
    out[:, 2, 1], out[:, 2, 2], out[:, 2, 3] = sa, ca, d
    out[:, 3, 3] = 1
    return out


def scalar_rodrigues(t2, fn=math):
    """``sin(t)/t``, ``(1-cos t)/t^2``, ``(t - sin t)/t^3`` of a Python scalar ``t^2``: the
    formulas of :func:`kinmodels.kinematics.screw._rodrigues_coefficients` (the series below 1e-2)
    with
    ``fn`` = ``math``, or ``cmath`` for a complex step."""
    if abs(t2) < 1e-2:
        a = 1 - t2 / 6 * (1 - t2 / 20 * (1 - t2 / 42 * (1 - t2 / 72)))
        b = 0.5 * (1 - t2 / 12 * (1 - t2 / 30 * (1 - t2 / 56 * (1 - t2 / 90))))
        c = (1 - t2 / 20 * (1 - t2 / 42 * (1 - t2 / 72 * (1 - t2 / 110)))) / 6
        return a, b, c
    t = fn.sqrt(t2)
    sin_t = fn.sin(t)
    half = fn.sin(t / 2) / (t / 2)
    return sin_t / t, 0.5 * half * half, (t - sin_t) / (t2 * t)


def small_poses(p6) -> np.ndarray:
    """Poses ``(L, 4, 4)`` of a few ``(L, 6)`` vectors (translation, rotation vector) in
    Python scalars: the fixed-cost path of :func:`kinmodels.kinematics.screw.pose_from_vector`
    (same
    formulas, ``R = I + a K + b K^2`` with ``K^2 = r r^T - t^2 I``; complex-step safe)."""
    p6 = np.asarray(p6)
    fn = cmath if np.iscomplexobj(p6) else math
    rows = []
    for x, y, z, rx, ry, rz in p6.tolist():
        t2 = rx * rx + ry * ry + rz * rz
        a, b, _ = scalar_rodrigues(t2, fn)
        d = 1 - b * t2
        bxy, bxz, byz = b * rx * ry, b * rx * rz, b * ry * rz
        rows.append([[d + b * rx * rx, bxy - a * rz, bxz + a * ry, x],
                     [bxy + a * rz, d + b * ry * ry, byz - a * rx, y],
                     [bxz - a * ry, byz + a * rx, d + b * rz * rz, z],
                     [0.0, 0.0, 0.0, 1.0]])
    return np.array(rows, dtype=np.result_type(p6, float))


def link_product(consts, kinds: str, q: np.ndarray, corrections: dict | None = None,
                 signs=None, frames: tuple | None = None) -> np.ndarray:
    """``M_0 J_1 M_1 ... J_n M_n`` for readings ``q`` ``(N, n)``: ``(N, 4, 4)``.

    ``consts``: ``n + 1`` transforms ``(4, 4)`` (complex allowed: complex step). ``signs``:
    ``(n,)`` of +-1 (default all +1). ``corrections`` maps a 0-based joint to transforms
    ``(N, 4, 4)`` applied on the left of its motion (a higher-pair joint). ``frames``, if
    given, is a pair of float arrays ``(R (n, 3, 3, N), p (n, 3, N))`` that receive the frames
    ``G_1 ... G_n`` where ``M_1 ... M_n`` start, configurations last (``G_0`` is the base).
    """
    consts = np.asarray(consts)
    nconf = q.shape[0]
    if corrections and frames is not None:
        raise ParameterError("link_product: frames are not recorded for corrected joints "
                             "(use link_frames)")
    if signs is not None:
        q = q * np.asarray(signs, dtype=float)
    if corrections or (nconf < _SMALL_BATCH and frames is None):
        return _stacked_product(consts, kinds, q, corrections)
    revolute = np.array([k == "R" for k in kinds], dtype=float)
    return screw_product(consts, revolute, 1.0 - revolute, q, frames)


def screw_product(consts, angular, linear, q: np.ndarray, frames: tuple | None = None):
    """``M_0 J_1 M_1 ... J_n M_n`` with screw motions ``J_i = Rz(a_i q_i) Tz(b_i q_i)``:
    ``angular`` ``a (n,)`` and ``linear`` ``b (n,)`` rates (complex allowed; an exact zero
    skips that part). ``(N, 4, 4)``; ``frames`` as for :func:`link_product`."""
    consts = np.asarray(consts)
    nconf = q.shape[0]
    angular, linear = np.asarray(angular), np.asarray(linear)
    dtype = np.result_type(consts, q, angular, linear, float)
    if nconf > _CHUNK and frames is None:
        out = np.empty((nconf, 4, 4), dtype=dtype)
        for start in range(0, nconf, _CHUNK):
            out[start:start + _CHUNK] = screw_product(consts, angular, linear,
                                                      q[start:start + _CHUNK])
        return out
    # configurations last: every elementwise step runs over contiguous length-N rows, in
    # buffers allocated once (fresh large arrays cost page faults on every step)
    cos, sin = cos_sin(q.T * angular[:, None])  # (n, N)
    w = np.empty((3, 3, nconf), dtype=dtype)
    tmp = np.empty((3, nconf), dtype=dtype)
    buffers = [np.empty((3, 4, nconf), dtype=dtype), np.empty((3, 4, nconf), dtype=dtype)]
    state = buffers[0]
    state[:] = consts[0][:3, :, None]
    for i in range(len(angular)):
        rot, pos = state[:, :3], state[:, 3]
        if frames is not None:  # the frame is built in place
            w = frames[0][i]
        if angular[i] != 0:  # rot @ Rz(a q): mix columns 0 and 1
            c, s = cos[i], sin[i]
            np.multiply(rot[:, 0], c, out=w[:, 0])
            np.multiply(rot[:, 1], s, out=tmp)
            w[:, 0] += tmp
            np.multiply(rot[:, 1], c, out=w[:, 1])
            np.multiply(rot[:, 0], s, out=tmp)
            w[:, 1] -= tmp
            w[:, 2] = rot[:, 2]
        else:
            w[:] = rot
        if linear[i] != 0:  # then along z by b q (Rz and Tz commute)
            np.multiply(rot[:, 2], linear[i] * q[:, i], out=tmp)
            tmp += pos
            origin = tmp
        else:
            origin = pos
        if frames is not None:
            frames[1][i] = origin
        # [w M_R, w M_t] for all configurations: (4, 3) @ (3, 3, N) -> (3, 4, N)
        state = buffers[1] if state is buffers[0] else buffers[0]
        np.matmul(np.ascontiguousarray(consts[i + 1][:3, :4].T), w, out=state)
        state[:, 3] += origin
    out = np.empty((nconf, 4, 4), dtype=dtype)
    out[:, :3] = np.moveaxis(state, -1, 0)
    out[:, 3] = (0, 0, 0, 1)
    return out


def line_constants(axes, points, tool, signs=None):
    """Constants and signs of the product ``exp(xi_1 q_1) ... exp(xi_n q_n) T0`` of unit
    joint lines (axes ``(n, 3)`` unit, points ``(n, 3)``): ``exp(xi_i q) = F_i J(s_i q)
    F_i^-1`` with a frame ``F_i`` whose z is ``s_i u_i`` (``s_i = -1`` when ``u_z < 0``, so
    that the rotation taking z onto it, ``R(b)`` of ``plugins/cpc.py``'s CPC link, stays far
    from its singularity ``b_z = -1``; or the given ``signs``, those of a nearby chain).
    Returns ``(consts (n + 1, 4, 4), signs (n,))``.
    Complex-step safe (the branch follows the real part)."""
    axes, points, tool = np.asarray(axes), np.asarray(points), np.asarray(tool)
    n = axes.shape[0]
    signs = (np.where(np.real(axes[:, 2]) < 0, -1.0, 1.0) if signs is None
             else np.asarray(signs, dtype=float))
    dtype = np.result_type(axes, points, tool, float)
    frames = np.zeros((n, 4, 4), dtype=dtype)
    frames[:, :3, :3] = unit_line_rotation(axes * signs[:, None])
    frames[:, :3, 3] = points
    frames[:, 3, 3] = 1
    inv = np.zeros_like(frames)
    rt = np.swapaxes(frames[:, :3, :3], 1, 2)
    inv[:, :3, :3] = rt
    inv[:, :3, 3] = -np.einsum("nij,nj->ni", rt, points)
    inv[:, 3, 3] = 1
    consts = np.empty((n + 1, 4, 4), dtype=dtype)
    consts[0] = frames[0]
    consts[1:n] = inv[:-1] @ frames[1:]
    consts[n] = inv[-1] @ tool
    return consts, signs


def unit_line_rotation(b) -> np.ndarray:
    """The rotation taking z onto unit vectors ``b`` ``(..., 3)`` about ``z x b`` (the frames
    of :func:`line_constants`, CPC's ``R(b)``): ``(..., 3, 3)``, singular at ``b_z = -1``.
    Complex-step safe."""
    b = np.asarray(b)
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    c = 1 / (1 + bz)
    return np.stack([np.stack([1 - bx * bx * c, -bx * by * c, bx], -1),
                     np.stack([-bx * by * c, 1 - by * by * c, by], -1),
                     np.stack([-bx, -by, bz], -1)], -2)


def cos_sin(angles: np.ndarray):
    """``cos`` and ``sin`` of an array. For real input both come from one ``tan`` of the half
    angle, ``c = (1 - t^2) / (1 + t^2)``, ``s = 2 t / (1 + t^2)`` (accurate to a few ulps
    absolutely, and a third of the cost of ``np.cos`` and ``np.sin``); complex input uses
    ``np.cos``/``np.sin``."""
    if np.iscomplexobj(angles):
        return np.cos(angles), np.sin(angles)
    t = np.tan(0.5 * angles)
    t2 = t * t
    d = 1.0 / (1.0 + t2)
    return (1.0 - t2) * d, 2.0 * t * d


def link_frames(consts, kinds: str, q: np.ndarray, corrections: dict | None = None,
                signs=None):
    """The frames of :func:`link_product`'s chain, corrections included: ``(before (N, n, 4,
    4), after (N, n, 4, 4), tool (N, 4, 4))``, ``before[:, i]`` the frame ``F_i`` where joint
    ``i``'s motion starts (its correction, if any, then ``J_i``), ``after[:, i]`` the frame
    ``G_{i+1}`` where ``M_{i+1}`` starts. Float, stacked products (a Jacobian's batch)."""
    consts = np.asarray(consts, dtype=float)
    if signs is not None:
        q = q * np.asarray(signs, dtype=float)
    motions = _joint_motions(kinds, q, corrections)
    nconf, n = q.shape
    before = np.empty((nconf, n, 4, 4))
    acc = np.broadcast_to(consts[0], (nconf, 4, 4))
    for i in range(n):
        before[:, i] = acc
        acc = acc @ (motions[:, i] @ consts[i + 1])
    return before, before @ motions, acc


@functools.lru_cache(maxsize=256)
def _revolute_mask(kinds) -> tuple[np.ndarray, bool]:
    """Which joints of ``kinds`` are revolute (read-only), and whether all are: the same few
    structures are evaluated many times."""
    revolute = np.array([k == "R" for k in kinds])
    revolute.setflags(write=False)
    return revolute, bool(revolute.all())


def _joint_motions(kinds, q, corrections):
    """Joint motions ``(N, n, 4, 4)`` (rotation about or translation along z), each
    corrected joint's transforms ``(N, 4, 4)`` of ``corrections`` on its left."""
    nconf, n = q.shape
    revolute, all_revolute = _revolute_mask(kinds if isinstance(kinds, str) else tuple(kinds))
    c, s = np.cos(q), np.sin(q)
    if not all_revolute:
        c, s = np.where(revolute, c, 1.0), np.where(revolute, s, 0.0)
    motions = np.zeros((nconf, n, 4, 4), dtype=np.result_type(q, float))
    motions[..., 0, 0] = motions[..., 1, 1] = c
    motions[..., 1, 0] = s
    motions[..., 0, 1] = -s
    motions[..., 2, 2] = motions[..., 3, 3] = 1
    if not all_revolute:
        motions[..., 2, 3] = np.where(revolute, 0.0, q)
    if corrections:
        motions = motions.astype(np.result_type(motions, *corrections.values()))
        for i, corr in corrections.items():
            motions[:, i] = corr @ motions[:, i]
    return motions


def _stacked_product(consts, kinds, q, corrections):
    """The product as stacked 4x4 matrix products, joint motions built at once (fewest
    numpy calls: the small-batch path)."""
    n = q.shape[1]
    steps = _joint_motions(kinds, q, corrections) @ consts[1:]
    out = consts[0] @ steps[:, 0]
    for i in range(1, n):
        out = out @ steps[:, i]
    return out


def base_tool_poses(params, n_links: int, width: int):
    """Base and tool poses ``(2, 4, 4)`` of a vector laid out ``base (6), n_links x width, tool
    (6)``; complex-step safe."""
    return small_poses([params[:6], params[6 + n_links * width:]])


def distal_constants(params, n_links: int, codes) -> np.ndarray:
    """``M_0 ... M_n`` ``(n + 1, 4, 4)`` of the layout ``base (6), per link the factors
    ``codes``, tool (6)``: ``M_0 = B``, ``M_i`` = link ``i``, the tool after the last link.
    Complex-step safe."""
    width = len(codes)
    links = factor_chain(codes, params[6:6 + n_links * width].reshape(n_links, width))
    poses = base_tool_poses(params, n_links, width)
    out = np.concatenate([poses[:1], links], axis=0)
    out[-1] = out[-1] @ poses[1]
    return out

