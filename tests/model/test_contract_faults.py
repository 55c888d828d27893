"""kinmodels/model/contract.py names a convention's real fault: a ``parameters()`` that
leaves out entries its ``from_screw`` and ``forward`` use, and an extraction whose forward
kinematics misses the chain (biased) rather than one that round-off defeats
(ill-conditioned)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from kinmodels.plugins.dh import DH

from kinmodels.errors import ExtractionError, ModelContractError
from kinmodels.kinematics.chain import Chain, Joint
from kinmodels.kinematics.screw import rot_z
from kinmodels.model.checked import checked

#: A bias of a microradian on one DH angle: a thousand times EXTRACTION_TOL's 1e-9 L.
BIAS = 1e-6


class NoTool(DH):
    """DH whose parameters() forgets its tool pose (the forward and from_screw keep it)."""

    name = "dh_no_tool"

    def parameters(self, structure):
        return tuple(p for p in super().parameters(structure) if not p.name.startswith("tool_"))


class Biased(DH):
    """DH whose extraction is off by BIAS on the second parameter."""

    name = "dh_biased"

    def _from_screw(self, chain, structure):
        params = np.array(super()._from_screw(chain, structure))
        params[1] += BIAS
        return params


class WrongLength(DH):
    """DH whose extraction returns a vector neither forward nor parameters() takes."""

    name = "dh_wrong_length"

    def _from_screw(self, chain, structure):
        return np.zeros(3)


def test_parameters_missing_the_tool_entries_is_blamed_on_parameters(registry):
    chain = registry.robot("puma560").chain()
    with pytest.raises(ModelContractError) as info:
        checked(NoTool()).from_screw(chain)
    assert info.value.method == "parameters" and info.value.model == "dh_no_tool"
    text = str(info.value)
    assert "lists 30 entries, but from_screw returns 36 values and forward takes 36" in text
    assert "missing 6 entries (tool_x, tool_y, tool_z, tool_rx, tool_ry, tool_rz)" in text
    assert "parameter_count" in text


def test_a_from_screw_vector_nobody_takes_is_blamed_on_from_screw(registry):
    chain = registry.robot("puma560").chain()
    with pytest.raises(ModelContractError) as info:
        checked(WrongLength()).from_screw(chain)
    assert info.value.method == "from_screw" and "forward does not take 3" in str(info.value)


def test_a_biased_extraction_is_not_called_ill_conditioned(registry):
    chain = registry.robot("puma560").chain()
    with pytest.raises(ExtractionError) as info:
        checked(Biased()).from_screw(chain)
    text = str(info.value)
    assert "biased" in text and "ill-conditioned" not in text
    misfit = float(re.search(r"reproduce the chain only to ([0-9.e+-]+) L", text)[1])
    assert BIAS / 10 < misfit < BIAS * 10


def test_an_ill_conditioned_extraction_is_still_called_so(registry):
    # axis 3 of a UR10 tilted by 1e-9 rad: DH's d runs to ~1e9 L, round-off misses by ~1e-7 L
    nominal = registry.robot("ur10").chain()
    joints = list(nominal.joints)
    j = joints[2]
    joints[2] = Joint(j.kind, rot_z(1e-9)[:3, :3] @ j.axis, j.point, j.name)
    with pytest.raises(ExtractionError) as info:
        registry.model("dh").from_screw(Chain(tuple(joints), nominal.tool))
    assert "ill-conditioned" in str(info.value) and "biased" not in str(info.value)
