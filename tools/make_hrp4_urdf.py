#!/usr/bin/env python3
"""Regenerate ``cosim/models/hrp4.urdf`` from a reference HRP-4 description.

The project ships its own HRP-4 model so that nothing at run time depends on the
reference folder (``../shared/reference/hrp4``, not available to users).  This
script reads the reference URDF and writes a new one with

* the same kinematic tree (links, joints, joint types, origins, axes, limits);
* the same inertial data (mass [kg], CoM [m], inertia [kg m^2]) for every link,
  including the two artificial 1 kg sole links ``l_sole`` / ``r_sole``;
* the same two sole collision boxes (0.25 x 0.13 x 0.05 m), the only collision
  shapes of the model;
* primitive visual shapes instead of the ``.dae`` meshes: one box per link,
  centred at the link CoM, whose size is that of the solid box with the link's
  mass and principal moments (clipped to [1, 30] cm), and the sole box itself
  for the sole links.  Visuals play no role in the simulation.

``mimic`` tags are dropped: in the reference they only appear on ``fixed``
finger joints, where they have no effect.

Usage::

    python tools/make_hrp4_urdf.py [--reference PATH] [--output PATH]

Run it from the repository root; the defaults are ``../shared/reference/hrp4/
urdf/hrp4.urdf`` and ``cosim/models/hrp4.urdf``.  The output is committed.
"""

from __future__ import annotations

import argparse
import math
import xml.etree.ElementTree as ET
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DEFAULT_REFERENCE = REPO / ".." / "shared" / "reference" / "hrp4" / "urdf" / "hrp4.urdf"
DEFAULT_OUTPUT = REPO / "cosim" / "models" / "hrp4.urdf"

SOLE_LINKS = ("l_sole", "r_sole")
MIN_VISUAL = 0.01  # [m]
MAX_VISUAL = 0.30  # [m]


def _fmt(values: list[float]) -> str:
    """Space-separated floats, printed with ``repr`` (exact round trip)."""
    return " ".join(repr(float(v)) for v in values)


def _floats(text: str | None, n: int) -> list[float]:
    if text is None:
        return [0.0] * n
    vals = [float(v) for v in text.split()]
    if len(vals) != n:
        raise ValueError(f"expected {n} numbers, got {text!r}")
    return vals


def equivalent_box(mass: float, ixx: float, iyy: float, izz: float) -> list[float]:
    """Side lengths [m] of the homogeneous box with this mass [kg] and diagonal inertia [kg m^2].

    For a box a x b x c: ixx = m (b^2 + c^2) / 12 etc., so a^2 = 6 (iyy + izz - ixx) / m.
    Each side is clipped to [MIN_VISUAL, MAX_VISUAL] and rounded to 1 mm.
    """
    sq = [6.0 * (iyy + izz - ixx) / mass, 6.0 * (ixx + izz - iyy) / mass, 6.0 * (ixx + iyy - izz) / mass]
    return [round(min(MAX_VISUAL, max(MIN_VISUAL, math.sqrt(max(s, 0.0)))), 3) for s in sq]


def _origin(parent: ET.Element, xyz: list[float], rpy: list[float]) -> None:
    ET.SubElement(parent, "origin", xyz=_fmt(xyz), rpy=_fmt(rpy))


def convert_link(ref: ET.Element) -> ET.Element:
    """A link with the reference inertial/collision data and a primitive visual."""
    name = ref.attrib["name"]
    out = ET.Element("link", name=name)
    inertial = ref.find("inertial")
    if inertial is None:
        return out
    org = inertial.find("origin")
    com = _floats(org.get("xyz") if org is not None else None, 3)
    com_rpy = _floats(org.get("rpy") if org is not None else None, 3)
    mass = float(inertial.find("mass").attrib["value"])
    ia = inertial.find("inertia").attrib
    inertia = {k: float(ia[k]) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}

    oi = ET.SubElement(out, "inertial")
    _origin(oi, com, com_rpy)
    ET.SubElement(oi, "mass", value=repr(mass))
    ET.SubElement(oi, "inertia", **{k: repr(v) for k, v in inertia.items()})

    collisions = ref.findall("collision")
    if name in SOLE_LINKS and collisions:
        box = collisions[0].find("geometry/box")
        corg = collisions[0].find("origin")
        vis_size = _floats(box.attrib["size"], 3)
        vis_xyz = _floats(corg.get("xyz") if corg is not None else None, 3)
    else:
        vis_size = equivalent_box(mass, inertia["ixx"], inertia["iyy"], inertia["izz"])
        vis_xyz = com
    vis = ET.SubElement(out, "visual")
    _origin(vis, vis_xyz, [0.0, 0.0, 0.0])
    ET.SubElement(ET.SubElement(vis, "geometry"), "box", size=_fmt(vis_size))
    ET.SubElement(vis, "material", name="grey")

    for col in collisions:
        box = col.find("geometry/box")
        if box is None:
            raise ValueError(f"link {name}: only box collision shapes are supported")
        corg = col.find("origin")
        oc = ET.SubElement(out, "collision")
        _origin(oc, _floats(corg.get("xyz") if corg is not None else None, 3),
                _floats(corg.get("rpy") if corg is not None else None, 3))
        ET.SubElement(ET.SubElement(oc, "geometry"), "box", size=_fmt(_floats(box.attrib["size"], 3)))
    return out


def convert_joint(ref: ET.Element) -> ET.Element:
    """A joint with the reference type, parent/child, origin, axis and limits (no mimic)."""
    out = ET.Element("joint", name=ref.attrib["name"], type=ref.attrib["type"])
    org = ref.find("origin")
    _origin(out, _floats(org.get("xyz") if org is not None else None, 3),
            _floats(org.get("rpy") if org is not None else None, 3))
    ET.SubElement(out, "parent", link=ref.find("parent").attrib["link"])
    ET.SubElement(out, "child", link=ref.find("child").attrib["link"])
    axis = ref.find("axis")
    if axis is not None:
        ET.SubElement(out, "axis", xyz=_fmt(_floats(axis.get("xyz"), 3)))
    lim = ref.find("limit")
    if lim is not None:
        ET.SubElement(out, "limit", **{k: repr(float(v)) for k, v in lim.attrib.items()})
    return out


def convert(reference: Path) -> ET.Element:
    root = ET.parse(reference).getroot()
    robot = ET.Element("robot", name="hrp4")
    mat = ET.SubElement(robot, "material", name="grey")
    ET.SubElement(mat, "color", rgba="0.7 0.7 0.75 1")
    for link in root.findall("link"):
        robot.append(convert_link(link))
    for joint in root.findall("joint"):
        robot.append(convert_joint(joint))
    return robot


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reference", type=Path, default=DEFAULT_REFERENCE)
    ap.add_argument("--output", type=Path, default=DEFAULT_OUTPUT)
    args = ap.parse_args()
    if not args.reference.is_file():
        raise SystemExit(f"reference URDF not found: {args.reference} (pass --reference PATH)")
    robot = convert(args.reference)
    ET.indent(robot, space="  ")
    header = (
        "<?xml version=\"1.0\"?>\n"
        "<!-- HRP-4 model of the nonconvex-ismpc project, generated by tools/make_hrp4_urdf.py.\n"
        "     Kinematics, joint limits and inertial data follow a public HRP-4 description;\n"
        "     visuals are primitive boxes; the only collision shapes are the two sole boxes. -->\n"
    )
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(header + ET.tostring(robot, encoding="unicode") + "\n")
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
