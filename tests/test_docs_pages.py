"""The figures of docs/non-geometric.md, higher-pairs.md, observability.md and canonical-form.md
come out of the commands printed beside them: the fast ``console`` blocks run here, in
process, and every line the page shows must be printed (benchmarks/docs_figures.py: same
words, the numbers to the round-off of the digits shown). The slow blocks and the seed tables
run in ``python benchmarks/docs_figures.py`` and ``python benchmarks/nongeometric_figures.py
--check``; here their comparison is checked on the pages' own text."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def _load(name: str):
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


figures = _load("docs_figures")
nongeometric = _load("nongeometric_figures")


#: The pages with blocks fast enough for the suite; observability.md has only slow ones, and
#: canonical-form.md's figures are the code's constants (test_the_pages_constants_are_the_codes).
FAST_PAGES = ("non-geometric.md", "higher-pairs.md", "cli.md")


@pytest.mark.parametrize("page", FAST_PAGES)
def test_the_pages_fast_commands_print_their_figures(page, tmp_path):
    fast = [s for s in figures.steps(figures.DOCS / page) if not s[2]]
    assert fast and all(lines for _, lines, _ in fast)  # each command shows what it prints
    problems = figures.run_steps(fast, tmp_path)
    assert not problems, "\n".join(problems)


def test_the_non_geometric_page_shows_figures_beside_its_commands():
    steps = figures.steps(figures.DOCS / "non-geometric.md")
    fast = [s for s in steps if not s[2]]
    assert sum(len(lines) for _, lines, _ in fast) >= 15  # the seed-1 and thermal jobs
    assert any(slow for *_, slow in steps)  # seed 4, for the script
    commands = {command for command, *_ in steps}
    # the script's seed table runs the page's own commands
    assert nongeometric.SIMULATE.format(seed=1) in commands
    assert nongeometric.CALIBRATE.format(model="mdh+compliance+backlash") in commands


@pytest.mark.parametrize(("page", "printed", "same"), [
    ("held out 100 readings, position RMS 0.03449 mm", "held out 100 readings, position RMS "
     "0.03449 mm", True),
    ("position RMS 0.03449 mm", "position RMS 0.03450 mm", True),  # a flipped last digit
    ("position RMS 0.03449 mm", "position RMS 0.03451 mm", False),
    ("position RMS 0.03449 mm", "position RMS 0.0345 mm", True),
    ("position RMS 0.03449 mm", "orientation RMS 0.03449 mm", False),
    ("150 readings", "151 readings", False),  # integers exactly
    ("\u2502 d2 \u2502 0 \u2502 90.1725709 \u2502 0.23 \u2502 m \u2502",
     "\u2502 d2  \u2502      0 \u2502    90.1725710 \u2502   0.23 \u2502    m \u2502", True),
    ("value 90.1725709", "value 90.1727", False),  # 1e-6 of the value is 9e-5
    ("condition number 1.1e+06", "condition number 1.3e+06", False),
    ("identification … s, 5 evaluations", "identification 0.474 s, 5 evaluations", True),
    ("identification … s, 5 evaluations", "identification 0.474 s, 6 evaluations", False),
    ("the URDF ur_description/urdf/ur10_robot.urdf", "the URDF ur_description/urdf/ur5_robot"
     ".urdf", False),
])
def test_a_figure_agrees_only_to_its_printed_precision(page, printed, same):
    assert figures.agrees(page, printed) is same


def test_the_seed_table_is_read_from_the_page_and_compared():
    table = nongeometric.page_table()
    models = [f"mdh{e}" for e in nongeometric.EFFECTS]
    assert list(table) == models
    assert all(len(cells) == len(nongeometric.COLUMNS) for cells in table.values())
    assert nongeometric.compare(table, table) == []
    other = {m: list(cells) for m, cells in table.items()}
    lo, hi = other["mdh"][0].split("–")
    other["mdh"][0] = f"{lo}–{float(hi) + 0.02:.2f}"
    assert len(nongeometric.compare(other, table)) == 1
    other = {m: cells[:-1] for m, cells in table.items()}
    assert len(nongeometric.compare(other, table)) == len(models)


def _text(page: str) -> str:
    return " ".join((figures.DOCS / page).read_text().split())


def _constant(path: str, name: str) -> float:
    """A ``NAME = number`` of a test module, read from its text (a test is no module to
    import)."""
    import re

    text = (figures.ROOT / path).read_text()
    return float(re.search(rf"^{name} = ([0-9.e+-]+)", text, re.M).group(1))


def _constants(registry):
    import math

    from kinmodels.conformance import higher_pair, proportionality
    from kinmodels.plugins import _corrections

    from kinmodels import complete_parameter_count
    from kinmodels.calibration import observability
    from kinmodels.calibration.planning import plan_configurations
    from kinmodels.io import chain_io
    from kinmodels.kinematics import chain

    example = _load_example()
    plan = {k: p.default for k, p in
            __import__("inspect").signature(plan_configurations).parameters.items()}
    bar = 5e-3  # the page's pitch: I + [xi] stretches a length by sqrt(1 + |delta|^2) - 1
    yield "canonical-form.md", "`UNIT_TOLERANCE = 1e-9`", chain.UNIT_TOLERANCE, 1e-9
    yield "canonical-form.md", "`ORTHONORMAL_TOLERANCE = 1e-9`", chain.ORTHONORMAL_TOLERANCE, 1e-9
    yield "canonical-form.md", "same_robot(a, b, tol=1e-9)", chain.SAME_ROBOT_TOLERANCE, 1e-9
    yield "canonical-form.md", "at most 10^9 (m) in magnitude", chain_io.MAX_COORDINATE, 1e9
    yield "canonical-form.md", "`C = 4R + 2P + 6`", complete_parameter_count("RRP"), 4 * 2 + 2 + 6
    yield "higher-pairs.md", "| 0 to 8 (`MAX_DEGREE`) |", _corrections.MAX_DEGREE, 8
    yield "higher-pairs.md", "| 1 to 8 (`MAX_ORDER`) |", _corrections.MAX_ORDER, 8
    yield "higher-pairs.md", "| 1 to 16 (`MAX_BREAKPOINTS`) |", _corrections.MAX_BREAKPOINTS, 16
    yield ("higher-pairs.md", "at most 918 coefficients per joint",
           6 * (_corrections.MAX_DEGREE + 1) * (_corrections.MAX_BREAKPOINTS + 1), 918)
    yield ("higher-pairs.md", "tested at 1e-12 L",
           _constant("tests/plugins/test_higher_pair.py", "REFERENCE_TOL"), 1e-12)
    yield "higher-pairs.md", "`REDUCTION_TOL` = 1e-14 L", higher_pair.REDUCTION_TOL, 1e-14
    yield ("higher-pairs.md", "`AMPLIFICATION_BOUND` = 1e3", proportionality.AMPLIFICATION_BOUND,
           1e3)
    yield ("higher-pairs.md", "(12.5 ppm for a 5 mrad pitch",
           round((math.sqrt(1 + bar**2) - 1) * 1e6, 1), 12.5)
    yield "higher-pairs.md", "radius 200 m", example.BAR_RADIUS, 200.0
    yield "higher-pairs.md", "200 urad `sin(q - 0.4)`", example.GEAR_ERROR, 200e-6
    yield "higher-pairs.md", "(tilt 80 urad `cos q`", example.WOBBLE, 80e-6
    yield "higher-pairs.md", "radial runout 30 um `cos q`", example.RUNOUT, 30e-6
    yield "higher-pairs.md", "twisted by 1 mrad/m", example.ROLL_PER_M, 1e-3
    yield "higher-pairs.md", "sliding carriage over 0 to 0.5 m", example.TRAVEL, (0.0, 0.5)
    end = example.TRAVEL[1]
    yield ("higher-pairs.md", "`s/R`, up to 2.5 mrad,", end / example.BAR_RADIUS * 1e3, 2.5)
    yield ("higher-pairs.md", "`R (1 - cos(s/R))`, up to 0.625 mm)",
           round(example.BAR_RADIUS * (1 - math.cos(end / example.BAR_RADIUS)) * 1e3, 3), 0.625)
    yield "observability.md", "(`s_m ≤ 1e-9 s_1`)", observability.RANK_RTOL, 1e-9
    yield ("observability.md", "position_sigma=5e-5, rotation_sigma=1.7e-4)",
           (plan["position_sigma"], plan["rotation_sigma"]), (5e-5, 1.7e-4))
    yield ("observability.md", "greedy takes the long vector first and ends at `det = 0.72`",
           "approx(0.72)" in (figures.ROOT / "tests/calibration/test_planning.py").read_text(),
           True)
    yield ("observability.md", "within 1e-9 m and 1e-9 rad",
           (_constant("tests/io/test_urdf_out.py", "ROUND_TRIP_M"),
            _constant("tests/io/test_urdf_out.py", "ROUND_TRIP_RAD")), (1e-9, 1e-9))
    yield ("observability.md", "(√3 · 0.05 mm = 0.0866 mm", round(math.sqrt(3) * 0.05, 4),
           0.0866)
    yield ("non-geometric.md", "`mdh+harmonic1` has 108 coefficients on a 6R arm",
           len(registry.model("mdh+harmonic1").coefficient_indices("RRRRRR")), 108)
    yield ("non-geometric.md", "where 12 describe its eccentricities",
           sum(n.startswith("ecc") for n in
               registry.model("dh+transducer").parameter_names("RRRRRR")), 12)
    yield ("non-geometric.md", "the floor `sqrt(3) sigma` = 0.0346 mm",
           round(math.sqrt(3) * 0.02, 4), 0.0346)
    yield ("non-geometric.md", "at most 12 kg x 9.81 m/s^2 x 50 mm = 5.9 N m",
           round(12 * 9.81 * 0.05, 1), 5.9)
    yield ("non-geometric.md", "which twists the joint by 12 urad at 2 urad/(N m)",
           round(2 * 5.886), 12)
    yield ("non-geometric.md", "the simulated 0.01 deg = 1.745e-4 rad",
           float(f"{math.radians(0.01):.4g}"), 1.745e-4)
    yield ("non-geometric.md", "as 11.11 +- 0.22 ppm/K (the truth 11.5, 1.8 standard deviations",
           round((11.5 - 11.1125302) / 0.22, 1), 1.8)


def _load_example():
    name = "higher_pair_identification"
    if name not in sys.modules:
        path = figures.DOCS / "examples" / f"{name}.py"
        spec = importlib.util.spec_from_file_location(name, path)
        sys.modules[name] = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(sys.modules[name])
    return sys.modules[name]


def test_the_pages_constants_are_the_codes(registry):
    """Each figure a page states that is a constant of the code, a test's tolerance, the
    example's input or arithmetic on other figures, is that value."""
    wrong = [(page, words, actual) for page, words, actual, stated in _constants(registry)
             if words not in _text(page) or actual != stated]
    assert not wrong


@pytest.mark.parametrize("page", ["observability.md", "higher-pairs.md"])
def test_the_pages_python_runs(page):
    import re

    blocks = re.findall(r"```python\n(.*?)```", (figures.DOCS / page).read_text(), re.S)
    assert blocks
    for block in blocks:
        exec(compile(block, page, "exec"), {})


def test_the_higher_pair_table_repeats_the_printed_figures():
    """The table of docs/higher-pairs.md shows the figures of the console line above it."""
    import re

    text = (figures.DOCS / "higher-pairs.md").read_text()
    printed = {line[:4]: figures.skeleton(line)[1] for _, lines, _ in
               figures.steps(figures.DOCS / "higher-pairs.md") for line in lines
               if line.startswith(("(i) ", "(ii)"))}
    rows = re.findall(r"^\| (\(i+\)) [^|]*\|(.*)\|$", text, re.M)
    assert len(rows) == 2 == len(printed)
    for label, cells in rows:
        shown = figures.skeleton(cells)[1]
        line = printed[f"{label} "[:4]]
        assert len(shown) == 4 and shown == line[-4:], (label, shown, line)


@pytest.mark.parametrize(("page", "words", "category"), [
    ("non-geometric.md", "Registered: `mdh+compliance`, `mdh+backlash`, `mdh+compliance+backlash`, "
     "`dh+transducer`, `mdh+thermal`.", ("compliance", "backlash", "transducer", "thermal")),
    ("higher-pairs.md", "Registered: `mdh+poly2` (eq. 11 on every joint), `mdh+harmonic1` (first "
     "harmonic on every revolute joint), `dh+poly2`.", ("poly", "harmonic")),
])
def test_the_pages_name_the_registered_models(registry, page, words, category):
    import re

    assert words in _text(page)
    named = set(re.findall(r"`([a-z0-9_+]+)`", words))
    registered = {n for n in registry.models if "+" in n and any(c in n for c in category)}
    assert named == registered
