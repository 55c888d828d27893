"""Two copies of Paul's DH for the harness's tests of complex-step safety (not registered).

* :class:`RealOnlyDH` (``"dh_real_only"``) builds its link transforms from ``np.real`` of the
  parameters: its forward kinematics is right for real parameters but drops the imaginary
  part a complex step puts in, so a complex-step Jacobian of it is zero.
* :class:`ComplexStepDH` (``"dh_complex_step"``) is the same model written complex-safe.

Both override ``link_constants``, so neither offers DH's analytic Jacobian (a subclass that
changes the link product loses it): identification must differentiate them numerically.
"""

from __future__ import annotations

import numpy as np
from kinmodels.plugins.dh import DH


class ComplexStepDH(DH):
    name = "dh_complex_step"
    summary = "Test fixture: DH without an analytic Jacobian, complex-step safe"

    def link_constants(self, params, structure):
        return super().link_constants(params, structure)


class RealOnlyDH(DH):
    name = "dh_real_only"
    summary = "Test fixture: DH whose forward kinematics drops the imaginary part"

    def link_constants(self, params, structure):
        return super().link_constants(np.real(params), structure)
