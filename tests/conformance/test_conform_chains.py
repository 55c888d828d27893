"""``kinmodels conform`` in process on geometries given as chain files (``--chain``), each
chosen to show one verdict at once, without a family drawn and its failure shrunk: a generic
6R arm for the fixture models' completeness, a nearly parallel pair for an unbounded score in
strict JSON, coincident axes for a loose plugin's printed replay; and the provenance of the
reports (the other tests of the command are in test_conform_cli.py)."""

import json
import math
import re
import xml.etree.ElementTree as ET

import numpy as np


def _junit_suite(path):
    return ET.parse(path).getroot().find("testsuite")


def test_incomplete_and_redundant_fixture_models(cli, fixtures_dir, tmp_path):
    from kinmodels.io.chain_io import chain_to_json
    from kinmodels.kinematics.sampling import random_chain

    # a generic 6R arm (random axes and points: no special relation between any two axes)
    arm = tmp_path / "arm.json"
    arm.write_text(chain_to_json(random_chain(np.random.default_rng(6), "RRRRRR")))
    out = cli("conform", fixtures_dir / "conformance_models.py", "--chain", arm, "--samples",
              "1", "--property", "completeness", "--json", tmp_path / "r.json")
    assert out.exit_code == 0, out.output
    doc = {m["model"]: m for m in json.loads((tmp_path / "r.json").read_text())["models"]}
    assert set(doc) == {"dh_no_offsets", "mdh_redundant"}
    cells = {name: next(c for c in m["cells"] if c["property"] == "completeness")
             for name, m in doc.items()}
    # DH without joint offsets cannot express a generic 6R arm, and lacks four independent
    # parameters: the interior revolute offsets (joint 1's is absorbed by the base, joint 6's
    # by the tool)
    incomplete = cells["dh_no_offsets"]
    assert incomplete["passed"] == 0 and incomplete["extra"]["rank"]["missing"] == 4
    assert "4 independent parameter(s) missing" in incomplete["worst"]["message"]
    assert "4 independent parameter(s) missing" in out.stdout
    redundant = cells["mdh_redundant"]["extra"]["rank"]
    assert redundant["complete"] and redundant["parameter_count"] == 37
    assert redundant["rank_pose"] == 30 and len(redundant["redundant"]) == 7


def test_reports_are_strict_json(cli, tmp_path):
    """DH's worst proportionality on near-parallel axes is unbounded (a parameter beyond
    100 L has an amplification of inf): written as null plus its text, never as Infinity."""
    from kinmodels.io.chain_io import chain_to_json
    from kinmodels.kinematics.chain import Chain

    # axes 1 and 2 misaligned by 1e-6 rad, their lines ~0.4 L apart: DH's d runs to ~1e5 L
    a = np.array([0.3, 0.4, math.sqrt(0.75)])
    across = np.cross(a, [1.0, 0.0, 0.0])
    b = a + 1e-6 * across / np.linalg.norm(across)
    chain = Chain.from_arrays("RRR", [a, b / np.linalg.norm(b), [1.0, 0.0, 0.0]],
                              [[0, 0, 0], [0.5, 0.2, 0.1], [0.3, 0.9, 0.4]])
    (tmp_path / "near_parallel.json").write_text(chain_to_json(chain))
    out = cli("conform", "dh", "--chain", tmp_path / "near_parallel.json", "--samples", "1",
              "--property", "proportionality", "--json", tmp_path / "r.json")
    assert out.exit_code == 0, out.output
    text = (tmp_path / "r.json").read_text()

    def refuse(token):
        raise ValueError(f"non-strict JSON token {token}")

    doc = json.loads(text, parse_constant=refuse)
    values = [c["worst"] for c in doc["models"][0]["cells"] if c["worst"]]
    unbounded = [w for w in values if w["value"] is None]
    assert unbounded and all(w["value_text"] == "inf" for w in unbounded)
    assert all(math.isfinite(w["value"]) for w in values if w["value"] is not None)


LOOSE_PLUGIN = """
from kinmodels import hookimpl
from kinmodels.plugins.dh import DH

class LooseDH(DH):
    name = "loose_dh"

@hookimpl
def register_models(register):
    register(LooseDH())
"""


def test_a_printed_replay_runs_as_printed_for_a_loose_plugin_file(cli, tmp_path):
    import shlex

    from kinmodels.io.chain_io import chain_to_json
    from kinmodels.kinematics.chain import Chain

    plugin = tmp_path / "loose plugin.py"  # a space: the hint is quoted for a shell
    plugin.write_text(LOOSE_PLUGIN)
    # two coincident axes: DH's joint offset is not proportional there (its counterexample)
    axis = np.array([0.871, 0.164, 0.463]) / np.linalg.norm([0.871, 0.164, 0.463])
    parallel = tmp_path / "parallel.json"
    parallel.write_text(chain_to_json(Chain.from_arrays("RR", [axis, axis], np.zeros((2, 3)))))
    run = ("conform", plugin, "--chain", parallel, "--samples", "1", "--property",
           "proportionality")
    out = cli(*run, "--json", tmp_path / "r.json")
    assert out.exit_code == 0, out.output
    (cell,) = json.loads((tmp_path / "r.json").read_text())["models"][0]["cells"]
    hint = cell["geometry"]["replay_hint"]
    assert cell["geometry"]["replay"] is None and "FILE" not in hint
    assert hint.startswith("add --save-counterexamples DIR to write this geometry to "
                           "DIR/loose_dh--proportionality--chain.json, then run ")
    assert f"--plugin {shlex.quote(str(plugin))} conform loose_dh" in hint
    assert "replay: add --save-counterexamples DIR" in out.stdout
    # as the hint says: the same run with --save-counterexamples, then its printed replay
    folder = tmp_path / "cx"
    saved = cli(*run, "--save-counterexamples", folder, "--json", tmp_path / "s.json")
    assert saved.exit_code == 0, saved.output
    (cell,) = json.loads((tmp_path / "s.json").read_text())["models"][0]["cells"]
    chain = folder / "loose_dh--proportionality--chain.json"
    printed = cell["geometry"]["replay"]
    assert printed == shlex.join(["kinmodels", "--plugin", str(plugin), "conform", "loose_dh",
                                  "--chain", str(chain), "--property", "proportionality"])
    assert f"replay: {printed}" in " ".join(saved.stdout.split())
    argv = shlex.split(printed)
    assert argv[0] == "kinmodels" and cell["geometry"]["replay_argv"] == argv
    replay = cli(*argv[1:], "--json", tmp_path / "again.json")
    assert replay.exit_code == 0, replay.output
    (again,) = json.loads((tmp_path / "again.json").read_text())["models"][0]["cells"]
    # the counterexample, replayed: the same model fails on that geometry again
    assert (again["model"], again["family"]) == ("loose_dh", "chain")
    assert again["total"] >= 1 and again["passed"] == 0


def test_the_reports_state_their_provenance(cli, tmp_path):
    import hashlib

    chain = tmp_path / "puma.json"
    assert cli("export", "puma560", "-o", chain).exit_code == 0
    md = tmp_path / "c.md"
    out = cli("conform", "poe", "--chain", chain, "--samples", "1", "--property",
              "completeness", "--json", tmp_path / "r.json", "--junitxml", tmp_path / "j.xml",
              "--markdown", md)
    assert out.exit_code == 0, out.output
    digest = hashlib.sha256(chain.read_bytes()).hexdigest()
    prov = json.loads((tmp_path / "r.json").read_text())["provenance"]
    assert prov["argv"] == ["kinmodels", "conform", "poe", "--chain", str(chain), "--samples",
                            "1", "--property", "completeness", "--json", str(tmp_path / "r.json"),
                            "--junitxml", str(tmp_path / "j.xml"), "--markdown", str(md)]
    assert prov["inputs"] == [{"option": "--chain", "path": str(chain), "sha256": digest,
                               "size": chain.stat().st_size}]
    assert prov["model"] == ["poe"] and prov["kinmodels_version"]
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", prov["date"])
    suite = _junit_suite(tmp_path / "j.xml")
    props = {p.get("name"): p.get("value") for p in suite.find("properties")}
    assert props["provenance.command"] == prov["command"]
    assert props["provenance.input.0.sha256"] == digest
    assert props["provenance.date"] == prov["date"]
    text = md.read_text()
    assert f"Measured by `{prov['command']}` (kinmodels {prov['kinmodels_version']}, " \
           f"{prov['date']}; models: poe" in text
    assert f"- `{chain}` (--chain, SHA-256 `{digest}`" in text
