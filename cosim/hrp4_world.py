"""The DART world of the plant: ground, obstacle boxes, the robot, its sole geometry and the pushes on it.

@system HRP4World
    parameters: PlantConfig (URDF, initial pose, friction, ground size, DART step), obstacle boxes
    state: WorldState (joint positions and velocities, world time, pending pushes)

A headless ``dart.simulation.World`` holds a static ground box (top face at z = 0), the robot and
optional static obstacle boxes standing on the ground.  The robot starts in
``PlantConfig.initial_pose_deg`` with its lowest sole point at z = 0, base at the world origin in
x, y.  Only the sole frames may have collision shapes, and they must be boxes (mesh collisions are
slow and jittery); ``box_corners`` is the one place their corners are computed (the contact points
of the torque controller, the ankle geometry of the velocity controller, the initial height).

The robot's self-collision is off in the physics: both soles are moved by joint-controlled legs of
the same skeleton, so the contact solver could only push the base (which moves both feet alike)
and a deep sole-sole penetration makes DART diverge.  The two sole collision groups are kept for
*detecting* sole-sole contact (``cosim.sensing``).

Pushes are external forces re-applied before every DART step (``setExtForce`` replaces instead of
adding): ``world.step(False)`` is used for every step, since ``world.step()`` (reset = True) clears
the commands and the external forces after each step and would leave the second step of a period
without command, so the world clears them itself when the last push has ended.  It is the only one
that sets them, so the clearing is skipped while none are set.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import dartpy as dart
import numpy as np

from cosim.plant_config import ObstacleSpec, PlantConfig
from cosim.plant_signals import vec
from cosim.urdf_merge import merge_fixed_links

__all__ = ["GROUND", "OBSTACLE", "SOLE", "HRP4World", "Push", "WorldState", "box_corners", "default_urdf_path"]

#: roles of the collision shapes: (GROUND, None), (OBSTACLE, index), (SOLE, "left" / "right")
GROUND = "ground"
OBSTACLE = "obstacle"
SOLE = "sole"

# signs of a box's 8 corners (x, y, z); the first four rows with z = -1 are the bottom face
_CORNER_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
_BOTTOM_SIGNS = _CORNER_SIGNS[_CORNER_SIGNS[:, 2] < 0.0]


def parse_urdf(path: Path, merge: bool, keep: Sequence[str] = ()) -> tuple[Any, dict[str, str]]:
    """DART's skeleton of a URDF file (None if DART cannot parse it) and, with ``merge``, its welded
    links merged into their parents except ``keep`` (``cosim.urdf_merge``; the merged link -> body map).

    Raises:
        ValueError: from ``merge_fixed_links`` (not a URDF, a joint without its links, unknown ``keep``).
    """
    loader = dart.utils.DartLoader()
    if not merge:
        return loader.parseSkeleton(str(path)), {}
    text, merged = merge_fixed_links(path.read_text(encoding="utf-8"), keep)
    # meshes resolve against the file's own path (createFromPath: a file URI would be percent-encoded,
    # which DART's resource retriever does not decode)
    return loader.parseSkeletonString(text, dart.common.Uri.createFromPath(str(path))), merged


def default_urdf_path() -> Path:
    """The HRP-4 model shipped with the package (``cosim/models/hrp4.urdf``)."""
    return Path(str(resources.files("cosim") / "models" / "hrp4.urdf"))


def box_corners(node, transform, bottom_only: bool = True) -> np.ndarray:
    """Corners of a box collision shape, mapped by ``transform`` (c R^T + t): (4, 3) or (8, 3) [m].

    ``transform`` is the box's transform into the wanted frame, e.g. ``node.getRelativeTransform()``
    for its body frame or ``node.getWorldTransform()``; the bottom face (box z = -half) by default.
    """
    shape = node.getShape()
    if not isinstance(shape, dart.dynamics.BoxShape):
        raise ValueError(f"sole collision shape {node.getName()!r} must be a box")
    half = 0.5 * np.asarray(shape.getSize())
    corners = (_BOTTOM_SIGNS if bottom_only else _CORNER_SIGNS) * half
    return corners @ transform.rotation().T + transform.translation()


def check_obstacle(i: int, spec: ObstacleSpec) -> tuple[np.ndarray, np.ndarray]:
    """Obstacle ``i`` as (centre (2,), size (3,)) [m], or a ValueError naming what is wrong."""
    try:
        center, size = spec
    except (TypeError, ValueError) as exc:
        raise ValueError(f"obstacles[{i}]: expected ((x, y), (sx, sy, sz)), got {spec!r}") from exc
    c = vec(f"obstacles[{i}] centre", center, 2)
    s = vec(f"obstacles[{i}] size", size, 3)
    if np.any(s <= 0.0):
        raise ValueError(f"obstacles[{i}] size: must be > 0, got {s.tolist()}")
    return c, s


@dataclass
class Push:
    """An external force [N] (world frame) at a body's CoM, for ``remaining_steps`` more DART steps."""

    body: str
    force: np.ndarray
    remaining_steps: int


@dataclass(frozen=True)
class WorldState:
    """What of the world evolves: joint positions and velocities (n,), world time [s], pending pushes."""

    positions: np.ndarray
    velocities: np.ndarray
    time: float
    pushes: tuple[tuple[str, tuple[float, float, float], int], ...]


class HRP4World:
    """The DART world and the robot in it (module docstring); built once, from the config.

    Attributes (read only): ``world``, ``skeleton``, ``lsole``, ``rsole``, ``torso``, ``base`` (the
    body nodes), ``mass`` [kg], ``shape_roles`` (collision shape name -> role), ``sole_groups``
    (left, right collision groups), ``obstacles`` (centre, size) [m].
    """

    def __init__(self, config: PlantConfig, obstacles: Sequence[ObstacleSpec] = ()) -> None:
        self.config = config
        self.obstacles = [check_obstacle(i, o) for i, o in enumerate(obstacles)]
        self.world = dart.simulation.World()
        self.world.setTimeStep(config.internal_dt)
        self.world.setGravity(np.array([0.0, 0.0, -9.81]))
        self.shape_roles: dict[str, tuple[str, Any]] = {}
        s = config.ground_size
        self._static_box(GROUND, np.array([s, s, 1.0]), np.array([0.0, 0.0, -0.5]), (GROUND, None))
        for i, (c, size) in enumerate(self.obstacles):
            self._static_box(f"obstacle_{i}", size, np.array([c[0], c[1], 0.5 * size[2]]), (OBSTACLE, i))
        self.skeleton = self._load_robot()
        self.world.addSkeleton(self.skeleton)
        self.sole_groups = self._sole_groups()
        self.mass = float(self.skeleton.getMass())
        self._pose_robot()
        self._joint_actuator = "velocity"
        self._pushes: list[Push] = []
        self._ext_forces = False  # the world has set external forces since it last cleared them

    # ------------------------------------------------------------------ construction
    def _static_box(self, name: str, size: np.ndarray, center: np.ndarray, role: tuple[str, Any]) -> None:
        skel = dart.dynamics.Skeleton(name)
        joint, body = skel.createWeldJointAndBodyNodePair()
        body.setName(name)
        T = dart.math.Isometry3()
        T.set_translation(np.asarray(center, dtype=float))
        joint.setTransformFromParentBodyNode(T)
        node = body.createShapeNode(dart.dynamics.BoxShape(np.asarray(size, dtype=float)))
        node.setName(f"{name}_box")
        node.createVisualAspect()
        node.createCollisionAspect()
        node.createDynamicsAspect().setFrictionCoeff(self.config.friction)
        self.shape_roles[node.getName()] = role
        self.world.addSkeleton(skel)

    def _load_robot(self):
        """Parse and check the URDF: floating root, the named soles and torso, only the soles collide."""
        cfg = self.config
        path = Path(cfg.urdf_path) if cfg.urdf_path is not None else default_urdf_path()
        path = path.expanduser().resolve()
        if not path.is_file():
            raise ValueError(f"PlantConfig.urdf_path: no such file {path}")
        if cfg.merge_fixed_links:
            try:
                links = {el.get("name") for el in ET.fromstring(path.read_text(encoding="utf-8")).findall("link")}
            except ET.ParseError as e:
                raise ValueError(f"PlantConfig.urdf_path: {path} is not XML ({e})") from None
            missing = [n for n in (*cfg.sole_bodies, cfg.torso_body) if n not in links]
            if missing:
                raise ValueError(self._missing_bodies(path, missing))
        try:
            skel, self.merged_links = parse_urdf(path, cfg.merge_fixed_links,
                                                 (*cfg.sole_bodies, cfg.torso_body, *cfg.keep_links))
        except ValueError as e:
            raise ValueError(f"{path}: {e} (see PlantConfig.keep_links, or merge_fixed_links=False)") from None
        if skel is None:
            raise ValueError(f"PlantConfig.urdf_path: DART could not parse {path} (see the messages above)")
        if not isinstance(skel.getRootJoint(), dart.dynamics.FreeJoint):
            raise ValueError(f"{path}: the root joint must be floating (got {type(skel.getRootJoint()).__name__})")
        names = {skel.getBodyNode(i).getName() for i in range(skel.getNumBodyNodes())}
        missing = [n for n in (*cfg.sole_bodies, cfg.torso_body) if n not in names]
        if missing:
            raise ValueError(self._missing_bodies(path, missing))
        self.lsole = skel.getBodyNode(cfg.sole_bodies[0])
        self.rsole = skel.getBodyNode(cfg.sole_bodies[1])
        self.torso = skel.getBodyNode(cfg.torso_body)
        self.base = skel.getRootBodyNode()
        side = {cfg.sole_bodies[0]: "left", cfg.sole_bodies[1]: "right"}
        self._sole_boxes: list[tuple[Any, Any]] = []
        for i in range(skel.getNumBodyNodes()):
            bn = skel.getBodyNode(i)
            for sn in bn.getShapeNodes():
                if not sn.hasCollisionAspect():
                    continue
                if bn.getName() not in side:
                    raise ValueError(
                        f"{path}: body {bn.getName()!r} has a collision shape; only the sole frames "
                        f"{cfg.sole_bodies} may collide (mesh collisions are slow and jittery)"
                    )
                (sn.getDynamicsAspect() or sn.createDynamicsAspect()).setFrictionCoeff(cfg.friction)
                self.shape_roles[sn.getName()] = (SOLE, side[bn.getName()])
                self._sole_boxes.append((bn, sn))
        if {r[1] for r in self.shape_roles.values() if r[0] == SOLE} != {"left", "right"}:
            raise ValueError(f"{path}: both sole frames {cfg.sole_bodies} need a collision shape")
        for j in range(1, skel.getNumJoints()):
            joint = skel.getJoint(j)
            if joint.getNumDofs() > 0:
                joint.setActuatorType(dart.dynamics.ActuatorType.VELOCITY)
        return skel

    @staticmethod
    def _missing_bodies(path: Path, missing: list[str]) -> str:
        return (f"{path}: bodies {missing} not found; set PlantConfig.sole_bodies / torso_body "
                f"to the names of the sole frames and the torso of this robot")

    def _sole_groups(self) -> tuple[Any, Any]:
        """Collision groups of the left / right sole boxes (for contact detection only, see above)."""
        detector = self.world.getConstraintSolver().getCollisionDetector()
        groups = {}
        for side in ("left", "right"):
            g = detector.createCollisionGroup()
            for _bn, sn in self._sole_boxes:
                if self.shape_roles[sn.getName()][1] == side:
                    g.addShapeFrame(sn)
            groups[side] = g
        return groups["left"], groups["right"]

    def _pose_robot(self) -> None:
        """Initial joint angles, then lift the base so that the lowest sole point is at z = 0."""
        skel = self.skeleton
        q = np.zeros(skel.getNumDofs())
        for name, deg in self.config.initial_pose_deg.items():
            try:
                dof = skel.getDof(name)
            except Exception:  # pragma: no cover - pybind may raise instead of returning None
                dof = None
            if dof is None:
                raise ValueError(f"PlantConfig.initial_pose_deg: the robot has no joint {name!r}")
            q[dof.getIndexInSkeleton()] = math.radians(deg)
        skel.setPositions(q)
        skel.setVelocities(np.zeros_like(q))
        zmin = min(float(np.min(box_corners(sn, sn.getWorldTransform(), False)[:, 2])) for _bn, sn in self._sole_boxes)
        q[5] -= zmin
        skel.setPositions(q)

    # ------------------------------------------------------------------ geometry
    def sole_box(self, sole):
        """The collision box (shape node) of a sole body."""
        return next(sn for bn, sn in self._sole_boxes if bn.getName() == sole.getName())

    def sole_corners(self, sole) -> np.ndarray:
        """The 4 bottom corners of a sole's collision box, in the sole body frame (4, 3) [m]."""
        box = self.sole_box(sole)
        return box_corners(box, box.getRelativeTransform())

    def foot_points(self, at_sole_centre: bool) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """(left, right) sole-frame offsets [m] of the points the feet are measured and referenced
        at: the centre of the sole box's bottom face (``PlantConfig.feet_at_sole_centre``), or the
        frame's origin (zeros)."""
        if not at_sole_centre:
            return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        l, r = (self.sole_corners(s).mean(axis=0) for s in (self.lsole, self.rsole))
        return (float(l[0]), float(l[1]), 0.0), (float(r[0]), float(r[1]), 0.0)

    def set_joint_actuators(self, kind: str) -> None:
        """All actuated joints FORCE ("force", torque control) or VELOCITY ("velocity")."""
        if kind == self._joint_actuator:
            return
        t = dart.dynamics.ActuatorType.FORCE if kind == "force" else dart.dynamics.ActuatorType.VELOCITY
        for j in range(1, self.skeleton.getNumJoints()):
            joint = self.skeleton.getJoint(j)
            if joint.getNumDofs() > 0:
                joint.setActuatorType(t)
        self._joint_actuator = kind

    # ------------------------------------------------------------------ pushes
    def add_push(self, body: str, force: np.ndarray, steps: int) -> None:
        """Push ``body`` with ``force`` [N] for the next ``steps`` DART steps (pushes add up)."""
        self._pushes.append(Push(body, force, steps))

    def clear_external_forces(self) -> None:
        """Clear the robot's external forces, if the world set any (none are set otherwise)."""
        if self._ext_forces:
            self.skeleton.clearExternalForces()
            self._ext_forces = False

    def apply_pushes(self) -> None:
        """Set this DART step's external forces: the sum of the active pushes per body."""
        self.clear_external_forces()
        if not self._pushes:
            return
        total: dict[str, np.ndarray] = {}
        for p in self._pushes:
            total[p.body] = total.get(p.body, np.zeros(3)) + p.force
            p.remaining_steps -= 1
        for name, f in total.items():
            bn = self.skeleton.getBodyNode(name)
            bn.setExtForce(f, bn.getLocalCOM(), False, True)
            self._ext_forces = True
        self._pushes = [p for p in self._pushes if p.remaining_steps > 0]

    # ------------------------------------------------------------------ state
    def save(self) -> WorldState:
        skel = self.skeleton
        return WorldState(
            positions=skel.getPositions().copy(),
            velocities=skel.getVelocities().copy(),
            time=float(self.world.getTime()),
            pushes=tuple((p.body, tuple(float(x) for x in p.force), p.remaining_steps) for p in self._pushes),
        )

    def restore(self, s: WorldState) -> None:
        skel = self.skeleton
        if np.shape(s.positions) != (skel.getNumDofs(),):
            raise ValueError("restore_state: the state comes from a robot with a different number of DoFs")
        skel.clearExternalForces()
        self._ext_forces = False
        skel.resetCommands()
        skel.setPositions(np.array(s.positions, dtype=float))
        skel.setVelocities(np.array(s.velocities, dtype=float))
        self.world.setTime(float(s.time))
        self._pushes = [Push(b, np.array(f, dtype=float), int(n)) for b, f, n in s.pushes]
