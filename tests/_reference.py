"""Independent references the tests compare the package against (not part of the package).

* :func:`corrected_forward_reference`: the forward kinematics of a higher-pair model by
  Pinocchio's SE3 algebra, built from the link frames and Pinocchio's exponential only.
* :func:`complex_step_pose_jacobian`: the pose Jacobian ``(N, 6, k)`` (tool position
  derivative, rotation rate, both in the base frame) of any model by complex step on its
  ``forward``, one parameter at a time: the check of every analytic Jacobian.
* :func:`pinocchio_configurations`: Pinocchio configurations for joint readings, written out
  independently of :mod:`kinmodels.io.pinocchio_bridge`.

The tests reach this module through the ``reference`` fixture of ``tests/conftest.py``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from kinmodels.kinematics.chain import check_joint_readings

#: Complex-step increment: the derivative carries no subtraction error, so any tiny step works;
#: 1e-30 keeps the truncation term (h^2) far below double precision.
COMPLEX_STEP = 1e-30


def corrected_forward_reference(model, params, q, structure) -> np.ndarray:
    """Reference forward kinematics of a higher-pair model
    (:class:`kinmodels.plugins.higher_pair.CorrectedModel`), one configuration at a time::

        T = SE3(M_0) * prod_i [ exp6(xi_i(q_i)) * exp6(joint twist) * SE3(M_i) ]

    ``M_i`` are the base convention's link constants (``model.base.link_constants``),
    ``xi_i(q_i)`` the correction twist of joint i in its joint frame
    (``model.correction_twists``: ``(d, delta)``, linear part first, as ``pin.Motion``), and the
    joint twist is ``(0, q_i e_z)`` (R) or ``(q_i e_z, 0)`` (P), also through ``pin.exp6``.
    ``q``: ``(n,)`` or ``(N, n)``. Returns ``(4, 4)`` or ``(N, 4, 4)``.
    """
    model = getattr(model, "convention", model)  # the plugin's own object: its link constants
    structure = model.check_model_structure(structure)
    p = np.asarray(model.check_params(params, structure), dtype=float)
    kinds = model.joint_kinds(structure)
    qq, single = check_joint_readings(q, len(kinds), "joint readings")
    nb = model.base_parameter_count(structure)
    consts = [pin.SE3(np.asarray(m, dtype=float))
              for m in model.base.link_constants(p[:nb], structure)]
    twists = model.correction_twists(p, qq, structure)
    ez = np.array([0.0, 0.0, 1.0])
    out = np.empty((qq.shape[0], 4, 4))
    for k, qk in enumerate(qq):
        t = consts[0]
        for i, kind in enumerate(kinds):
            joint = (pin.Motion(np.zeros(3), qk[i] * ez) if kind == "R"
                     else pin.Motion(qk[i] * ez, np.zeros(3)))
            xi = pin.Motion(twists[k, i, :3], twists[k, i, 3:])
            t = t * pin.exp6(xi) * pin.exp6(joint) * consts[i + 1]
        out[k] = t.homogeneous
    return out[0] if single else out


def complex_step_pose_jacobian(model, params, q, structure) -> np.ndarray:
    """``(N, 6, k)``: column ``j`` is ``(dp/dp_j, vee(dR/dp_j R^T))`` by complex step on
    ``model.forward``, for real ``params`` ``(k,)`` and readings ``q`` ``(N, n)``."""
    p = np.asarray(params, dtype=float)
    pose = model.forward(p, q, structure)
    rot_t = np.swapaxes(pose[:, :3, :3], 1, 2)
    out = np.empty((pose.shape[0], 6, p.size))
    for j in range(p.size):
        step = p.astype(complex)
        step[j] += 1j * COMPLEX_STEP
        d = model.forward(step, q, structure).imag / COMPLEX_STEP
        out[:, :3, j] = d[:, :3, 3]
        w = d[:, :3, :3] @ rot_t
        out[:, 3:, j] = np.stack([w[:, 2, 1], w[:, 0, 2], w[:, 1, 0]], axis=-1)
    return out


def pinocchio_configurations(model, names, readings) -> np.ndarray:
    """``(N, model.nq)`` Pinocchio configurations for joint readings ``(n,)`` or ``(N, n)`` of
    the joints ``names`` of ``model``: neutral for joints off the chain, ``(cos q, sin q)`` for a
    continuous joint (``nq = 2, nv = 1``)."""
    readings = np.atleast_2d(readings)
    out = np.tile(pin.neutral(model), (len(readings), 1))
    for k, name in enumerate(names):
        jm = model.joints[model.getJointId(name)]
        if jm.nq == 1:
            out[:, jm.idx_q] = readings[:, k]
        else:
            assert (jm.nq, jm.nv) == (2, 1), name
            out[:, jm.idx_q] = np.cos(readings[:, k])
            out[:, jm.idx_q + 1] = np.sin(readings[:, k])
    return out
