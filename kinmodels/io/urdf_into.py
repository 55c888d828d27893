"""A calibrated chain written into the robot's own URDF: only the calibrated joints' origins
change (and, where needed, one fixed joint to the tip, or one added tool link).

The URDF's joint ``i`` on the path from the root link to the tip places its child link frame
``C_i = P_i O_i`` (``P_i`` the parent link's frame, ``O_i`` the joint's ``<origin>``) and turns
it about ``a_i`` (its ``<axis>``, in ``C_i``) through ``C_i``'s origin. A calibrated chain
states, in the root frame at zero readings, each joint's unit axis ``u_i`` and a point ``r_i``
on it, and the tool pose ``T0``. The URDF reproduces the chain exactly when every ``C_i`` at
zero maps ``a_i`` to ``u_i`` and has its origin on the line ``(u_i, r_i)``, and the tip sits at
``T0`` (the product of exponentials of the lines, applied to the zero pose). What is left free
(a turn about the axis and a slide along it) is chosen nearest to the nominal ``C_i``: the
smallest rotation taking the nominal world axis onto ``u_i``, and the nominal origin's
projection onto the line (a prismatic joint keeps its nominal origin: a direction has no
line). The new ``<origin>`` is then ``P_i'^-1 C_i'`` with ``P_i'`` the parent's calibrated
frame, ``<axis>`` is kept as written, and fixed joints between moving ones are kept. The tool
goes into the fixed joint whose child is the tip, or, when the tip is a moving joint's own
child link, into a fixed joint to a new link.

Everything else stays as written: names, types, limits, mimic and safety tags, visuals,
collisions, inertials, materials, extension tags, other joints and links, comments (the XML
declaration and the comments around the root element are kept as text). Pure numpy and
ElementTree; the tests read the result back with Pinocchio.
"""

from __future__ import annotations

import io
import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from xml.parsers import expat

import numpy as np

from kinmodels.errors import ArgumentTypeError, URDFError
from kinmodels.io.urdf_frames import (
    axis_of,
    exact_rpy,
    kinematic_joints,
    number_triple,
    origin_of,
    parse_triple,
    path_to_tip,
    rigid_transform,
    urdf_zero_frames,
)
from kinmodels.io.urdf_out import urdf_from_chain
from kinmodels.kinematics.chain import Chain, check_transform

#: An element's start tag: its name, then attributes with quoted values.
_START_TAG = re.compile(rb"""<[^\s/>]+(?:\s+[^\s=/>]+\s*=\s*(?:"[^"]*"|'[^']*'))*\s*>""")

#: URDF joint types that move, with the chain kind each is.
MOVING = {"revolute": "R", "continuous": "R", "prismatic": "P"}

#: Largest difference between the written URDF (its numbers parsed back) and the chain, as a
#: fraction of the chain's characteristic length L and in rad: the numbers are written with
#: ``repr`` (exact doubles) and the rpy angles are refined to round-off, so what is left is
#: the rounding of a few products of transforms (~1e-15); 1e-12 leaves three orders of margin
#: and is three orders inside the 1e-9 m the calibrated URDF must reproduce.
WRITTEN_TOLERANCE = 1e-12
#: A joint's new origin within this of its written one (rotation entries; translation in units
#: of L) is left as written: recovering an unchanged origin through the chain's frames rounds
#: it by ~1e-16 (``0.09464999999999996`` for ``0.09465``), which rewriting would put in the
#: file; a calibration that moves an origin moves it by more than 1e-9.
UNCHANGED_TOLERANCE = 1e-13


@dataclass(frozen=True)
class CalibratedURDF:
    """What :func:`calibrated_urdf` wrote: the URDF ``text``; ``tip`` the link whose pose is
    the chain's tool pose (the named tip, or the added tool link); ``changed`` the names of the
    joints whose origins changed; ``added`` the joints and links added, by name."""

    text: str
    tip: str
    changed: tuple[str, ...]
    added: tuple[str, ...]


def _turn_onto(w: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The smallest rotation ``(3, 3)`` taking unit ``w`` onto unit ``u``."""
    axis = np.cross(w, u)
    s, c = float(np.linalg.norm(axis)), float(np.dot(w, u))
    if s < 1e-15 and c > 0:
        return np.eye(3)
    if s < 1e-15:  # opposite: a half turn about any perpendicular
        axis = np.cross(w, [1.0, 0, 0] if abs(w[0]) < 0.9 else [0, 1.0, 0])
        s = float(np.linalg.norm(axis))
    k = axis / s  # Rodrigues, of angle atan2(s, c)
    hat = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    angle = math.atan2(s, c)
    return np.eye(3) + math.sin(angle) * hat + (1 - math.cos(angle)) * hat @ hat


class _Document:
    """A URDF parsed with its comments, and the text around the root element kept as is."""

    def __init__(self, text: str, source: str):
        data = text.encode("utf-8")
        marks: dict[str, int] = {}
        depth = [0]
        scanner = expat.ParserCreate()

        def start(*_):
            if depth[0] == 0 and "start" not in marks:
                marks["start"] = scanner.CurrentByteIndex
            depth[0] += 1

        def end(*_):
            depth[0] -= 1
            if depth[0] == 0:
                marks["end"] = scanner.CurrentByteIndex

        scanner.StartElementHandler, scanner.EndElementHandler = start, end
        try:
            scanner.Parse(data, True)
            namespaces = [ns for _, ns in ET.iterparse(io.BytesIO(data), events=("start-ns",))]
            builder = ET.TreeBuilder(insert_comments=True, insert_pis=True)
            parser = ET.XMLParser(target=builder)
            parser.feed(text)
            self.root = parser.close()
        except (expat.ExpatError, ET.ParseError) as exc:
            raise URDFError(f"{source}: not well-formed XML: {exc}") from None
        if self.root.tag != "robot":
            raise URDFError(f"{source}: not a URDF: the root element is <{self.root.tag}>")
        for prefix, uri in namespaces:
            ET.register_namespace(prefix, uri)
        close = data.index(b">", marks["end"]) + 1
        tag = _START_TAG.match(data, marks["start"])
        self.prolog = data[:marks["start"]].decode("utf-8")
        self.epilog = data[close:].decode("utf-8")
        # the root's start tag as written: ElementTree drops namespace declarations no element
        # uses (xmlns:xacro), and nothing here changes the root's attributes
        self.start_tag = tag.group().decode("utf-8") if tag else None
        self.source = source

    def text(self) -> str:
        body = ET.tostring(self.root, encoding="unicode")
        if self.start_tag is not None:
            body = self.start_tag + body[body.index(">") + 1:]
        return self.prolog + body + self.epilog


def calibrated_urdf(urdf_text: str, chain: Chain, tip: str, *, source: str = "<urdf>",
                    world_link: str | None = None, frame=None,
                    tool_link: str | None = None) -> CalibratedURDF:
    """The URDF ``urdf_text`` with ``chain`` (its base the URDF's root link, its tool the link
    ``tip``) written into the origins of the joints from the root to ``tip`` (see the module).

    ``chain``'s joints are the moving joints of that path in order (their names need not be
    the URDF's: a fit's chain is named ``j1...``); kinds must agree. ``world_link``: add a
    link of that name and a fixed joint ``<world_link>_joint`` from it to the root link, of
    origin ``frame`` ``(4, 4)`` (the robot's base in that frame, default the identity).
    ``tool_link``: the link added when the tip is a moving joint's own child and the tool is
    not at its frame (default ``<tip>_calibrated``). Raises
    :class:`~kinmodels.errors.URDFError` naming ``source``.
    """
    if not isinstance(chain, Chain):
        raise ArgumentTypeError(f"calibrated_urdf expects a Chain, got {type(chain).__name__}")
    doc = _Document(urdf_text, source)
    root = doc.root
    path, tip = path_to_tip(root, tip, source)
    moving = [el for el in path if el.get("type") != "fixed"]
    for el in moving:
        if el.get("type") not in MOVING:
            raise URDFError(f"{source}: joint {el.get('name')!r} on the path to {tip!r} is "
                            f"{el.get('type')!r}; a serial chain takes revolute, continuous and "
                            "prismatic joints")
        if el.find("mimic") is not None:
            raise URDFError(f"{source}: joint {el.get('name')!r} on the path to {tip!r} is a "
                            "mimic joint; a serial chain takes independent joints only")
    kinds = "".join(MOVING[el.get("type")] for el in moving)
    if kinds != chain.structure:
        raise URDFError(f"{source}: the path to {tip!r} has joints {kinds!r} "
                        f"({[el.get('name') for el in moving]}); the chain has "
                        f"{chain.structure!r}")
    link_names = {el.get("name") for el in root.findall("link")}
    joint_names = {el.get("name") for el in kinematic_joints(root)}
    added: list[str] = []

    nominal = np.eye(4)  # the current link's frame, nominal and calibrated, at zero
    current = np.eye(4)
    k = 0
    origins: dict[int, np.ndarray] = {}
    last_moving = max(i for i, el in enumerate(path) if el.get("type") != "fixed")
    for i, el in enumerate(path):
        o = origin_of(el)
        child = nominal @ o
        if el.get("type") == "fixed":
            new = current @ o
            if i == len(path) - 1 and i > last_moving:  # the joint to the tip takes the tool
                new = np.array(chain.tool)
                origins[i] = np.linalg.solve(current, new)
        else:
            joint = chain.joints[k]
            rot = _turn_onto(child[:3, :3] @ axis_of(el), joint.axis) @ child[:3, :3]
            if joint.kind == "R":
                offset = child[:3, 3] - joint.point
                place = joint.point + joint.axis * float(np.dot(joint.axis, offset))
            else:
                place = child[:3, 3]
            new = rigid_transform(rot, place)
            origins[i] = np.linalg.solve(current, new)
            k += 1
        nominal, current = child, new
    length = chain.characteristic_length()
    changed = []
    for i in sorted(origins):
        if _moved(origin_of(path[i]), origins[i], length):
            _set_origin(path[i], origins[i])
            changed.append(path[i].get("name"))
    changed = tuple(changed)
    tip_link = tip
    placement = np.linalg.solve(current, np.array(chain.tool))
    if path[-1].get("type") != "fixed" and _moved(np.eye(4), placement, length):
        # the tip is a moving joint's own link, and the tool is not at its frame
        tip_link = tool_link or f"{tip}_calibrated"
        _add_fixed(root, tip, tip_link, placement, link_names, joint_names, source)
        added += [tip_link, f"{tip_link}_joint"]
    _check_written(doc.text(), chain, tip_link, source)
    if world_link is not None:
        base = path[0].find("parent").get("link") if path else tip
        placement = np.eye(4) if frame is None else check_transform(frame, "frame")
        _add_fixed(root, world_link, base, placement,
                   link_names, joint_names, source, new_parent=True)
        added += [world_link, f"{world_link}_joint"]
    return CalibratedURDF(doc.text(), tip_link, changed, tuple(added))


def _moved(before: np.ndarray, after: np.ndarray, length: float) -> bool:
    """Whether origin ``after`` ``(4, 4)`` differs from ``before`` by more than
    :data:`UNCHANGED_TOLERANCE` (rotation entries; translation in units of ``length``)."""
    worst = max(float(np.max(np.abs(after[:3, :3] - before[:3, :3]))),
                float(np.max(np.abs(after[:3, 3] - before[:3, 3]))) / length)
    return not worst <= UNCHANGED_TOLERANCE


def _set_origin(joint: ET.Element, rel: np.ndarray) -> None:
    el = joint.find("origin")
    if el is None:
        el = ET.Element("origin")
        el.tail = joint.text
        joint.insert(0, el)
    near = parse_triple(el.get("rpy"), (0, 0, 0), f"joint {joint.get('name')!r} origin rpy")
    el.set("xyz", number_triple(rel[:3, 3]))
    el.set("rpy", number_triple(exact_rpy(rel[:3, :3], near=near)))


def _add_fixed(root, parent: str, child: str, placement, link_names, joint_names, source,
               new_parent: bool = False) -> None:
    """Append a fixed joint ``parent -> child`` of origin ``placement``, and the new link
    (the parent when ``new_parent``, else the child)."""
    link = parent if new_parent else child
    joint = f"{link}_joint"
    if link in link_names or joint in joint_names:
        raise URDFError(f"{source}: cannot add the link {link!r} and joint {joint!r}: the URDF "
                        "already has one of that name")
    indent = (root.text or "\n  ")
    last = root[-1] if len(root) else None
    tail = last.tail if last is not None else "\n"
    new_link = ET.Element("link", name=link)
    el = ET.Element("joint", name=joint, type="fixed")
    rel = np.asarray(placement, dtype=float)
    for tag, attrs in (("origin", {"xyz": number_triple(rel[:3, 3]),
                                   "rpy": number_triple(exact_rpy(rel[:3, :3]))}),
                       ("parent", {"link": parent}), ("child", {"link": child})):
        sub = ET.SubElement(el, tag, attrs)
        sub.tail = indent + "  "
    el.text = indent + "  "
    el[-1].tail = indent
    if last is not None:
        last.tail = indent
    new_link.tail, el.tail = indent, tail
    root.extend([new_link, el])
    link_names.add(link)
    joint_names.add(joint)


def _check_written(text: str, chain: Chain, tip: str, source: str) -> None:
    lines, pose = urdf_zero_frames(text, tip)
    length = chain.characteristic_length()
    worst = float(np.max(np.abs(pose[:3, :3] - chain.tool[:3, :3])))
    worst = max(worst, float(np.max(np.abs(pose[:3, 3] - chain.tool[:3, 3]))) / length)
    for (kind, axis, point), joint in zip(lines, chain.joints):
        worst = max(worst, float(np.max(np.abs(axis - joint.axis))))
        if kind != "prismatic":
            off = np.cross(point - joint.point, joint.axis)  # distance from the chain's line
            worst = max(worst, float(np.linalg.norm(off)) / length)
    if not worst <= WRITTEN_TOLERANCE:
        raise URDFError(f"{source}: the written URDF misses the chain by {worst:.3g} "
                        f"(L or rad; tolerance {WRITTEN_TOLERANCE:g})")


def calibration_urdf(chain: Chain, *, name: str, urdf_text: str | None = None,
                     tip: str | None = None, nominal: Chain | None = None, limits=None,
                     source: str = "<urdf>", world_link: str | None = None,
                     frame=None) -> CalibratedURDF:
    """The calibrated robot ``chain`` as a URDF: written into ``urdf_text`` (the nominal
    robot's URDF, its chain ending at ``tip``) by :func:`calibrated_urdf`; or, without one,
    into the URDF :func:`~kinmodels.io.urdf_out.urdf_from_chain` makes of ``nominal`` (its
    joint names, ``limits`` ``(n, 2)`` and the effort and velocity its joints state; default
    ``chain`` itself), named ``name``. ``world_link``/``frame`` as for
    :func:`calibrated_urdf`."""
    if urdf_text is None:
        base = chain if nominal is None else nominal
        if base.n != chain.n:
            raise URDFError(f"the nominal robot has {base.n} joints, the calibrated "
                            f"{chain.n}")
        urdf_text = urdf_from_chain(base, name=name, limits=limits)
        tip = "tool"
    elif tip is None:
        raise URDFError(f"{source}: writing into a URDF needs the tip link ending the chain")
    return calibrated_urdf(urdf_text, chain, tip, source=source, world_link=world_link,
                           frame=frame)
