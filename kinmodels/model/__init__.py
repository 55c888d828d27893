"""The plugin contracts and their registry.

What a plugin author imports: :class:`Model` (a convention), :class:`SerialLinkModel` (a
convention of link constants), :class:`JointErrorModel` (a higher-pair model),
:class:`Parameter`, and the reading-kind contract in :mod:`kinmodels.model.kinds`. The
registry (:mod:`kinmodels.model.registry`) loads plugins and wraps each registered model in
the one plugin boundary (:mod:`kinmodels.boundary`).
"""

from kinmodels.model.contract import EXTRACTION_TOL, UNITS, Model, Parameter
from kinmodels.model.joint_error import JointErrorModel
from kinmodels.model.serial_link import SerialLinkModel, defined_below, link_product

__all__ = ["EXTRACTION_TOL", "UNITS", "JointErrorModel", "Model", "Parameter",
           "SerialLinkModel", "defined_below", "link_product"]
