"""What a URDF's XML says before a parser in C++ sees it: its joints, and that its links form a
tree.

urdfdom (the parser under Pinocchio) trusts the file's kinematic tree: a link that is the child
of two joints (a fixed joint from ``ee_link`` back to ``base_link``, say) makes it walk a cycle
and crash the process with a segmentation fault. :func:`scan_urdf_xml` refuses such a file with a
:class:`~kinmodels.errors.URDFError` naming the links and joints at fault, first.

A URDF's ``<link>`` and ``<joint>`` elements are children of ``<robot>`` (the URDF
specification, wiki.ros.org/urdf/XML); a ``<joint>`` elsewhere (inside ``<transmission>``) only
names a joint and is not part of the tree.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from xml.parsers import expat
from pathlib import Path

from kinmodels.errors import InputFileError, URDFError

__all__ = ["scan_urdf_xml", "check_urdf_tree", "check_urdf_file"]


def _refuse_declared_entities(path: Path) -> None:
    """An entity declared in the DOCTYPE (``<!ENTITY nm "two">``, a name ``j&nm;``) is
    expanded by Python's XML parser and kept as written by urdfdom: the same joint would have
    two names, one here and one in Pinocchio's model."""
    declared = []
    parser = expat.ParserCreate()
    parser.EntityDeclHandler = lambda name, *rest: declared.append(name)
    try:
        with open(path, "rb") as f:
            parser.ParseFile(f)
    except (expat.ExpatError, OSError):
        return  # ET.parse reports it, with its line and column
    if declared:
        raise URDFError(f"{path}: declares the entity {declared[0]!r} in its DOCTYPE: the URDF "
                        f"parser under Pinocchio (urdfdom) does not expand declared entities, "
                        f"so a name holding &{declared[0]}; would read differently there and "
                        "here; write its text in place of the entity")


def scan_urdf_xml(path: Path) -> dict[str, dict]:
    """Joint name -> ``{"type": str, "mimic": bool}`` of the URDF at ``path``.

    Raises :class:`~kinmodels.errors.URDFError` naming the file: unreadable, not well-formed
    (with its line and column), not a ``<robot>``, or links that are not a tree
    (:func:`check_urdf_tree`).
    """
    _refuse_declared_entities(path)
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        line, col = exc.position
        raise URDFError(f"{path}: not well-formed XML: line {line}, column {col}: {exc}") from None
    except OSError as exc:
        raise URDFError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if root.tag != "robot":
        raise URDFError(f"{path}: not a URDF file: root element is <{root.tag}>, not <robot>")
    links = [el.get("name") for el in root.findall("link")]
    edges = []
    for el in root.findall("joint"):
        parent, child = el.find("parent"), el.find("child")
        edges.append((el.get("name"), None if parent is None else parent.get("link"),
                      None if child is None else child.get("link")))
    check_urdf_tree(links, edges, path)
    joints = {}
    for el in root.iter("joint"):
        name = el.get("name")
        if name is None or el.get("type") is None:
            continue  # e.g. <transmission><joint name=...>: not a kinematic joint
        joints[name] = {"type": el.get("type"), "mimic": el.find("mimic") is not None}
    return joints


def check_urdf_tree(links: list, joints: list[tuple], path) -> None:
    """Raise :class:`~kinmodels.errors.URDFError` unless ``links`` (names) and ``joints``
    (``(name, parent link, child link)`` triples) form one tree: every link and joint named,
    no name twice, every joint between two declared links, each link the child of at most one
    joint, and exactly one root from which every link is reached (which also rules out cycles).
    ``path`` names the file in the messages."""
    def listing(names):
        return ", ".join(repr(n) for n in sorted(names))

    if not links:
        raise URDFError(f"{path}: the robot declares no <link>")
    if None in links:
        raise URDFError(f"{path}: a <link> has no name")
    twice = {n for n in links if links.count(n) > 1}
    if twice:
        raise URDFError(f"{path}: link names used twice: {listing(twice)}")
    declared = set(links)
    parent_of: dict[str, str] = {}
    children: dict[str, list[str]] = {}
    names = [j[0] for j in joints]
    if None in names:
        raise URDFError(f"{path}: a <joint> has no name")
    twice = {n for n in names if names.count(n) > 1}
    if twice:
        raise URDFError(f"{path}: joint names used twice: {listing(twice)}")
    for name, parent, child in joints:
        for role, link in (("parent", parent), ("child", child)):
            if link is None:
                raise URDFError(f"{path}: joint {name!r} has no <{role} link=...>")
            if link not in declared:
                raise URDFError(f"{path}: joint {name!r} names {role} link {link!r}, which "
                                "the file does not declare")
        if child in parent_of:
            raise URDFError(
                f"{path}: link {child!r} is the child of two joints, {parent_of[child]!r} and "
                f"{name!r}: a URDF's links form a tree, each link with at most one parent "
                "joint (a closed loop cannot be written in URDF)")
        parent_of[child] = name
        children.setdefault(parent, []).append(child)
    roots = declared - set(parent_of)
    if len(roots) != 1:
        detail = (f"links {listing(roots)} have no parent joint" if roots
                  else "every link has a parent joint (the joints close a loop)")
        raise URDFError(f"{path}: a URDF has one root link; {detail}")
    reached, todo = set(roots), list(roots)
    while todo:
        for child in children.get(todo.pop(), ()):
            if child not in reached:
                reached.add(child)
                todo.append(child)
    if reached != declared:
        raise URDFError(f"{path}: links {listing(declared - reached)} are not reached from the "
                        f"root {next(iter(roots))!r}: their joints close a loop")


def check_urdf_file(path: Path) -> None:
    """Raise :class:`~kinmodels.errors.URDFError` unless ``path`` is a regular file of at
    most :data:`~kinmodels.io.input_files.SMALL_INPUT_BYTES`, saying what it is instead
    (missing, a FIFO, a device, a folder, too large: a robot's URDF is kilobytes to a few
    megabytes)."""
    from kinmodels.io.input_files import check_input_file

    try:
        check_input_file(path, "URDF file")
    except InputFileError as exc:
        raise URDFError(f"{path}: {exc.reason}") from None
