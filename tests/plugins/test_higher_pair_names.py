"""Higher-pair models by name and as the harness sees them (plugins/higher_pair.py): the
registered models, the name grammar and its bounds, the ``model_from_name`` hook, and the
:class:`~kinmodels.model.JointErrorModel` interface."""

import numpy as np
import pytest
from click.testing import CliRunner
from kinmodels.plugins._corrections import MAX_BREAKPOINTS, MAX_DEGREE
from kinmodels.plugins.higher_pair import (
    CorrectedModel,
    JointCorrection,
    corrected_model_from_name,
    model_from_name,
)
from kinmodels.plugins.mdh import MDH

from kinmodels.cli.main import main
from kinmodels.errors import CorrectionError, UnknownModelError
from kinmodels.model.joint_error import JOINT_ERROR_NOT_APPLICABLE, JointErrorModel


@pytest.fixture
def reg(registry):
    """The session's registry of the installed plugins (tests/conftest.py)."""
    return registry


# ----------------------------------------------------------------------------- names
def test_registered_models(reg):
    for name in ("mdh+poly2", "mdh+harmonic1", "dh+poly2"):
        assert reg.model(name).category == "higher-pair"
        assert reg.model_plugin[name] == "higher_pair"
    # eq. 11 on every joint: 18 coefficients a joint
    assert reg.model("mdh+poly2").parameter_count("RRPRRR") == 4 * 6 + 12 + 6 * 18
    # first harmonic on the revolute joints only
    m = reg.model("mdh+harmonic1")
    assert m.convention.corrected_joints("RRPRRR") == [1, 2, 4, 5, 6]


def test_name_parser(reg):
    m = corrected_model_from_name("mdh+poly:3", reg)
    assert m.name == "mdh+poly:3" and m.base.name == "mdh"
    assert m.parameter_count("RP") == MDH().parameter_count("RP") + 2 * 6 * 4
    assert corrected_model_from_name("dh+poly2", reg).parameter_count("R") == 16 + 18
    h = corrected_model_from_name("stone+harmonic:2", reg)
    assert h.parameter_count("RR") == reg.model("stone").parameter_count("RR") + 2 * 6 * 5
    pw = corrected_model_from_name("mdh+piecewise:1:-0.5,0.5", reg)
    assert pw.corrections["*"].breakpoints == (-0.5, 0.5)
    assert pw.parameter_count("R") == MDH().parameter_count("R") + 6 * 3 * 2
    for bad, error, match in [
        ("mdh+poly:x", CorrectionError, "cannot read the correction"),
        ("mdh+cubic", UnknownModelError, "unknown model"),  # not this plugin's grammar
        ("mdh+poly:-1", CorrectionError, "degree must be from 0"),
        ("mdh+harmonic:0", CorrectionError, "order 0 is a constant"),
        ("mdh+poly:10000000", CorrectionError, f"degree D <= {MAX_DEGREE}"),
        ("mdh+poly:99", CorrectionError, f"from 0 to {MAX_DEGREE}"),
        ("mdh+poly:" + "9" * 5000, CorrectionError, "far beyond the bounds"),
        ("mdh+piecewise:1:" + ",".join(str(k / 100) for k in range(30)), CorrectionError,
         f"more than {MAX_BREAKPOINTS} breakpoints"),
        ("mdh+piecewise:1:0.5,0.1", CorrectionError, "not strictly increasing"),
        ("mdh+piecewise:1:a,b", CorrectionError, "comma-separated numbers"),
        ("mdhh+poly:2", UnknownModelError, "did you mean 'mdh'"),
        ("poe+poly:2", CorrectionError, "no link frames"),
    ]:
        with pytest.raises(error, match=match):
            reg.model(bad)
        assert bad not in reg.models


def test_default_names_are_registrable_and_read_back(reg):
    import re

    from kinmodels.model.registry import _NAME

    uniform = CorrectedModel(MDH(), {"*": JointCorrection("polynomial", degree=3)})
    assert uniform.name == "mdh+poly3"
    assert reg.model("mdh+poly3").parameter_count("RP") == uniform.parameter_count("RP")
    mixed = CorrectedModel(MDH(), {1: JointCorrection("harmonic"), "P": JointCorrection(
        "polynomial"), 3: JointCorrection("piecewise", terms=("dy",), breakpoints=(0.0,))})
    assert mixed.name == "mdh+p.poly2+j1.harmonic1+j3.piecewise2"
    assert _NAME.match(uniform.name) and _NAME.match(mixed.name)
    assert re.search(r"j3=piecewise:2:0\[dy\]", mixed.summary)
    assert mixed.correction_twists(np.zeros(mixed.parameter_count("RPR")), [0.1, 0.2, 0.3],
                                   "RPR").shape == (3, 6)


def test_registry_builds_and_caches_names(reg):
    m = reg.model("hsu_everett+poly:1")
    assert reg.model("hsu_everett+poly:1") is m and reg.models["hsu_everett+poly:1"] is m
    with pytest.raises(UnknownModelError):
        reg.model("nothing")


def test_cli_fk_takes_a_corrected_name():
    out = CliRunner().invoke(main, ["fk", "mdh+poly:2", "--robot", "ur5", "--q",
                                    "0.1,0.2,0.3,0.4,0.5,0.6"],
                             catch_exceptions=False, terminal_width=250)
    assert out.exit_code == 0, out.output
    text = " ".join(out.output.split())
    assert "144 parameters" in text  # 36 mdh + 6 x 18
    assert float(text.split("position ")[1].split(" m")[0]) < 1e-10




# ----------------------------------------------------------------------------- the harness's API
def test_corrected_models_are_joint_error_models(reg):
    model = reg.model("mdh+poly2")
    assert isinstance(model.convention, JointErrorModel) and model.base.name == "mdh"
    assert model.inapplicable_properties() == {"completeness": JOINT_ERROR_NOT_APPLICABLE,
                                               "equivalence": JOINT_ERROR_NOT_APPLICABLE}
    assert reg.model("mdh").inapplicable_properties() == {}
    idx = model.coefficient_indices("RR")
    assert isinstance(idx, np.ndarray) and idx[0] == model.base_parameter_count("RR")
    assert idx.size == model.parameter_count("RR") - model.base_parameter_count("RR")


def test_model_from_name_hook_answers_only_its_grammar(reg):
    assert model_from_name("mdh", reg.convention) is None
    assert model_from_name("mdh+spline:2", reg.convention) is None  # another plugin may claim it
    assert model_from_name(5, reg.convention) is None
    built = model_from_name("dh+harmonic:2", reg.convention)
    assert built.name == "dh+harmonic:2" and built.base is reg.model("dh").convention
    assert reg.model("dh+poly:1").name == "dh+poly:1"
    assert reg.model_plugin["dh+poly:1"] == "higher_pair"


def test_a_corrected_model_takes_its_bases_structures(reg):
    model = reg.model("hayati+poly:1")
    s = model.make_structure("RRR", {1: "beta"})
    assert s == reg.model("hayati").make_structure("RRR", {1: "beta"})
    assert model.parameter_count(s) == reg.model("hayati").parameter_count(s) + 3 * 6 * 2
