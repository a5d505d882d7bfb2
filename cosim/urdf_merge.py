"""Fixed-joint links merged into their parents: the same rigid bodies with fewer DART body nodes.

Why: DART's recursions (the mass matrix, forward dynamics, the contact impulses of every DART
step) visit every body node, welded or not.  The HRP-4 has 55 links, 30 of them on ``fixed``
joints (wrist and hand links, 8 finger links per hand, the ankle frames); merging those into
the link they are welded to leaves 27 body nodes and the same dynamics: a set of rigidly joined
links is one rigid body.  Its mass, centre of mass and rotational inertia are the combined
ones (below); its visual and collision shapes keep their poses.  Only the kept links (the
sole frames, the torso, whatever the caller names) stay separate bodies.

Math (all in the parent link's frame P; a welded child C at the joint's pose T_PC = (R, p)):

    m   = m_P + m_C                                   [kg]
    c   = (m_P c_P + m_C (R c_C + p)) / m              [m]   combined centre of mass
    I_c = sum_k R_k I_k R_k^T + m_k (|d_k|^2 E - d_k d_k^T),  d_k = c_k - c   [kg m^2]

with I_k the inertia about c_k in the link's inertial frame, R_k that frame's rotation in P
(the parallel-axis theorem; E the identity).  A visual, collision or child joint origin T_Cx of
C becomes T_PC T_Cx on P.  URDF ``rpy`` is the fixed-axis roll-pitch-yaw R = Rz(y) Ry(p) Rx(r).

The result is a URDF string (``xml.etree``), parsed by DART as the original file would be
(mesh paths resolve against the original file's URI, see ``cosim.hrp4_world``).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable

import numpy as np

__all__ = ["merge_fixed_links", "rpy_to_matrix", "matrix_to_rpy"]


def rpy_to_matrix(rpy: tuple[float, float, float]) -> np.ndarray:
    """URDF roll-pitch-yaw [rad] to a rotation matrix, R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])  # fmt: skip


def matrix_to_rpy(R: np.ndarray) -> tuple[float, float, float]:
    """The URDF roll-pitch-yaw [rad] of a rotation matrix (pitch in [-pi/2, pi/2]).

    The yaw first, atan2(R_10, R_00); then, from Rz(yaw)^T R = Ry(pitch) Rx(roll), the pitch as
    atan2(-R_20, cos(pitch)) and the roll from that matrix's middle row.  Unlike asin(-R_20) and
    roll = atan2(R_21, R_22), this keeps the round trip at round-off next to the gimbal lock
    (|pitch| -> pi/2, where roll and yaw only matter through their difference or sum: there the
    yaw is whatever the tiny entries say, 0 at the lock itself, and the roll absorbs the rest)."""
    yaw = math.atan2(float(R[1, 0]), float(R[0, 0]))
    c, s = math.cos(yaw), math.sin(yaw)
    cp = c * float(R[0, 0]) + s * float(R[1, 0])  # Rz(-yaw) R: (0, 0) = cos(pitch) >= 0
    pitch = math.atan2(-float(R[2, 0]), cp)
    roll = math.atan2(s * float(R[0, 2]) - c * float(R[1, 2]), c * float(R[1, 1]) - s * float(R[0, 1]))
    return roll, pitch, yaw


def _vec(text: str | None) -> np.ndarray:
    return np.zeros(3) if text is None else np.array([float(v) for v in text.split()], dtype=float)


def _origin(el: ET.Element | None) -> np.ndarray:
    """The (4, 4) pose of an element's ``<origin>`` (identity when it has none)."""
    T = np.eye(4)
    o = None if el is None else el.find("origin")
    if o is not None:
        T[:3, :3] = rpy_to_matrix(tuple(_vec(o.get("rpy"))))
        T[:3, 3] = _vec(o.get("xyz"))
    return T


def _set_origin(el: ET.Element, T: np.ndarray) -> None:
    o = el.find("origin")
    if o is None:
        o = ET.Element("origin")
        el.insert(0, o)
    o.set("xyz", " ".join(repr(float(v)) for v in T[:3, 3]))
    o.set("rpy", " ".join(repr(float(v)) for v in matrix_to_rpy(T[:3, :3])))


def _inertial(link: ET.Element) -> tuple[float, np.ndarray, np.ndarray]:
    """A link's (mass [kg], centre of mass in the link frame [m], inertia about it in link axes).

    A link without ``<inertial>`` is what DART's URDF loader makes of it: 1 kg, unit moments of
    inertia, centred at the link origin (so that merging does not change the robot DART loads)."""
    el = link.find("inertial")
    if el is None:
        return 1.0, np.zeros(3), np.eye(3)
    m_el = el.find("mass")
    m = float(m_el.get("value", "0")) if m_el is not None else 0.0
    T = _origin(el)
    i = el.find("inertia")
    g = (lambda k: float(i.get(k, "0"))) if i is not None else (lambda k: 0.0)
    inertia = np.array([[g("ixx"), g("ixy"), g("ixz")], [g("ixy"), g("iyy"), g("iyz")], [g("ixz"), g("iyz"), g("izz")]])
    R = T[:3, :3]
    return m, T[:3, 3].copy(), R @ inertia @ R.T


def _write_inertial(link: ET.Element, m: float, c: np.ndarray, inertia: np.ndarray) -> None:
    old = link.find("inertial")
    if old is not None:
        link.remove(old)
    # (written also for a zero mass: a link without <inertial> would be 1 kg to DART)
    el = ET.Element("inertial")
    ET.SubElement(el, "origin", xyz=" ".join(repr(float(v)) for v in c), rpy="0.0 0.0 0.0")
    ET.SubElement(el, "mass", value=repr(float(m)))
    keys = {"ixx": (0, 0), "ixy": (0, 1), "ixz": (0, 2), "iyy": (1, 1), "iyz": (1, 2), "izz": (2, 2)}
    ET.SubElement(el, "inertia", {k: repr(float(inertia[ij])) for k, ij in keys.items()})
    link.insert(0, el)


def _combined(parts: list[tuple[float, np.ndarray, np.ndarray]]) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of mass and inertia about it of rigidly joined parts (module docstring)."""
    m = sum(p[0] for p in parts)
    if m <= 0.0:  # massless parts: no centre of mass to speak of, no inertia
        return 0.0, np.zeros(3), np.zeros((3, 3))
    c = sum(p[0] * p[1] for p in parts) / m
    inertia = np.zeros((3, 3))
    for mk, ck, Ik in parts:
        d = ck - c
        inertia += Ik + mk * (float(d @ d) * np.eye(3) - np.outer(d, d))
    return m, c, inertia


def merge_fixed_links(urdf: str, keep: Iterable[str] = ()) -> tuple[str, dict[str, str]]:
    """Merge every link on a ``fixed`` joint into its parent, except the links in ``keep``.

    Returns the new URDF text and, for each merged link, the name of the link it is now part of.
    Chains of welded links collapse into the first moving (or kept) link above them.

    Raises:
        ValueError: if ``urdf`` is not a URDF robot (or not XML), a joint lacks its parent or child
            link, or a link in ``keep`` does not exist.
    """
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError as e:
        raise ValueError(f"not a URDF robot description ({e})") from None
    if root.tag != "robot":
        raise ValueError(f"not a URDF robot description (root element <{root.tag}>)")
    links = {el.get("name"): el for el in root.findall("link")}
    keep = set(keep)
    unknown = sorted(keep - set(links))
    if unknown:
        raise ValueError(f"links to keep {unknown} are not in the URDF (its links: {', '.join(links)})")
    joints = root.findall("joint")
    for j in joints:
        for end in ("parent", "child"):
            el = j.find(end)
            if el is None or el.get("link") not in links:
                raise ValueError(f"joint {j.get('name')!r}: its {end} link "
                                 f"{None if el is None else el.get('link')!r} is not a link of the URDF")
    merged: dict[str, str] = {}
    while True:
        joint = next((j for j in joints if j.get("type") == "fixed" and j.find("child").get("link") not in keep), None)
        if joint is None:
            break
        parent_name, child_name = joint.find("parent").get("link"), joint.find("child").get("link")
        parent, child = links[parent_name], links[child_name]
        T_pc = _origin(joint)
        # the child's inertia, expressed in the parent's frame, combined with the parent's
        mc, cc, Ic = _inertial(child)
        R, p = T_pc[:3, :3], T_pc[:3, 3]
        _write_inertial(parent, *_combined([_inertial(parent), (mc, R @ cc + p, R @ Ic @ R.T)]))
        # the child's shapes move onto the parent, at the same place
        for tag in ("visual", "collision"):
            for el in child.findall(tag):
                _set_origin(el, T_pc @ _origin(el))
                parent.append(el)
        # the child's own children hang from the parent now
        for j in joints:
            if j.find("parent").get("link") == child_name:
                j.find("parent").set("link", parent_name)
                _set_origin(j, T_pc @ _origin(j))
        root.remove(joint)
        joints.remove(joint)
        root.remove(child)
        del links[child_name]
        merged[child_name] = parent_name
        for name, into in merged.items():  # an earlier merge into this child goes to the parent too
            if into == child_name:
                merged[name] = parent_name
    return ET.tostring(root, encoding="unicode"), merged
