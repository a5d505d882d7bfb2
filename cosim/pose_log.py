"""The robot's poses recorded during a co-simulation, for the 3D replay (``cosim.viewer``).

:class:`PoseRecorder` is an observer of :func:`cosim.master.run_cosim`
(``observers=(recorder,)``): once every ``frame_dt`` of simulated time (0.03 s
by default, about 30 frames per simulated second) it keeps the skeleton's
generalized positions q (floating base + joints) and the few signals the
replay draws (DCM, measured and reference ZMP, the selected sub-region, the
F^k bounds). Why q and not the bodies' world transforms: reading the 55 world
transforms of the unmerged HRP-4 through dartpy costs about 0.9 ms (27 bodies since welded
links are merged, ``cosim.urdf_merge``: still a large share of a sample's wall time),
while ``getPositions`` costs about 2 us; the transforms are a function of q
alone, so :meth:`PoseRecorder.poses` computes them after the run by forward
kinematics on a kinematic clone of the plant's skeleton (taken at the first
step, same URDF, same joints). That replays the recorded configurations, it
does not re-run the simulation: the clone has no world, contacts or dynamics.

The geometry (each body's visual shapes: type, size, offset in the body frame,
colour) is read once from the skeleton, i.e. from the project's URDF
(``cosim/models/hrp4.urdf``: boxes).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

#: the FMU outputs (docs/fmu.md) the replay shows, recorded at each frame
FRAME_OUTPUTS: tuple[str, ...] = (
    "dcm_x", "dcm_y", "zmp_ref_x", "zmp_ref_y", "support_foot", "step_index", "phase",
    "selected_region", "selected_region_kind", "used_region_kind", "qp_status", "fallback_qp",
    "feas_xu_min", "feas_xu_max", "feas_yu_min", "feas_yu_max",
)  # fmt: skip


@dataclass(frozen=True)
class VisualShape:
    """One visual shape of a robot body (from the skeleton's shape nodes).

    kind: "box" (size = edge lengths), "sphere" (size[0] = radius) or
    "cylinder" (size = radius, height, 0; axis along the shape's z) [m];
    offset: (4, 4) pose of the shape in its body's frame; rgba: colour in [0, 1].
    """

    body: str
    kind: str
    size: tuple[float, float, float]
    offset: np.ndarray
    rgba: tuple[float, float, float, float]


@dataclass
class RecordedPoses:
    """The replay's data: one entry per recorded frame.

    times: simulated time at the end of the step of each frame [s] (F,);
    samples: the log row (``CosimRun.log``) of that step, i.e. the MPC iteration
    whose outputs the frame shows (F,); body_names (B,); transforms: world pose of
    each body (F, B, 4, 4) [m]; local_com: each body's CoM in its own frame (B, 3) [m];
    shapes: the visual geometry; outputs: FRAME_OUTPUTS by name (F,) each;
    zmp: the plant's measured ZMP after the step (F, 2) [m].
    """

    times: np.ndarray
    samples: np.ndarray
    body_names: list[str]
    transforms: np.ndarray
    local_com: np.ndarray
    shapes: list[VisualShape]
    outputs: dict[str, np.ndarray]
    zmp: np.ndarray

    def __len__(self) -> int:
        return len(self.times)

    def body_index(self, name: str) -> int:
        try:
            return self.body_names.index(name)
        except ValueError:
            raise KeyError(f"the robot has no body {name!r} (bodies: {', '.join(self.body_names)})") from None

    def com_of(self, name: str) -> np.ndarray:
        """World position of body ``name``'s CoM at every frame (F, 3) [m]."""
        i = self.body_index(name)
        T = self.transforms[:, i]
        return T[:, :3, :3] @ self.local_com[i] + T[:, :3, 3]


def visual_shapes(skeleton: Any) -> list[VisualShape]:
    """The visual shapes of every body of a dartpy skeleton (boxes, spheres, cylinders).

    Raises:
        ValueError: a visual shape of another type (e.g. a mesh): the replay draws primitives
            only; give the URDF box visuals (``tools/make_hrp4_urdf.py`` does).
    """
    out: list[VisualShape] = []
    for i in range(skeleton.getNumBodyNodes()):
        bn = skeleton.getBodyNode(i)
        for sn in bn.getShapeNodes():
            if not sn.hasVisualAspect():
                continue
            shape = sn.getShape()
            kind = type(shape).__name__
            if kind == "BoxShape":
                size = tuple(float(v) for v in shape.getSize())
                k = "box"
            elif kind == "SphereShape":
                size, k = (float(shape.getRadius()), 0.0, 0.0), "sphere"
            elif kind == "CylinderShape":
                size, k = (float(shape.getRadius()), float(shape.getHeight()), 0.0), "cylinder"
            else:
                raise ValueError(f"body {bn.getName()!r}: visual shape {kind} is not drawn by the replay "
                                 f"(boxes, spheres and cylinders are); use primitive visuals in the URDF")
            rgba = tuple(float(c) for c in sn.getVisualAspect().getRGBA())
            out.append(VisualShape(bn.getName(), k, size, np.array(sn.getRelativeTransform().matrix()), rgba))
    return out


class PoseRecorder:
    """Observer of ``run_cosim`` that records a frame every ``frame_dt`` seconds of simulated time.

    A frame is taken at the first step and then at the first step that ends at least
    ``frame_dt`` after the last frame (0.03 s = every 3rd sample at the default 10 ms).
    ``run``: the CosimRun, once the run has finished.
    """

    def __init__(self, frame_dt: float = 0.03) -> None:
        if not (frame_dt > 0.0 and np.isfinite(frame_dt)):
            raise ValueError(f"PoseRecorder frame_dt: must be a finite time > 0 [s], got {frame_dt!r}")
        self.frame_dt = float(frame_dt)
        self._times: list[float] = []
        self._samples: list[int] = []
        self._q: list[np.ndarray] = []
        self._outputs: list[tuple[float, ...]] = []
        self._zmp: list[tuple[float, float]] = []
        self._calls = 0
        self._clone: Any = None
        self._shapes: list[VisualShape] = []
        self.run: Any = None

    def step_finished(self, t: float, plant: Any, measurement: Any, outputs: dict[str, float]) -> None:
        sample = self._calls
        self._calls += 1
        if self._times and t < self._times[-1] + self.frame_dt - 1e-9:
            return
        skel = plant.skeleton
        if self._clone is None:  # once: a kinematic copy for the forward kinematics after the run
            self._clone = skel.clone()
            self._shapes = visual_shapes(skel)
        self._times.append(float(t))
        self._samples.append(sample)
        self._q.append(skel.getPositions())
        self._outputs.append(tuple(outputs[k] for k in FRAME_OUTPUTS))
        self._zmp.append((float(measurement.zmp[0]), float(measurement.zmp[1])))

    def finished(self, run: Any) -> None:
        self.run = run

    def __len__(self) -> int:
        return len(self._times)

    def positions(self) -> np.ndarray:
        """The recorded generalized positions q (F, n_dofs) [m, rad]."""
        return np.array(self._q)

    def poses(self) -> RecordedPoses:
        """The frames, with every body's world transform from the recorded q (forward kinematics)."""
        if not self._times:
            raise ValueError("PoseRecorder: no frame recorded (pass it to run_cosim(observers=...) and run)")
        clone = self._clone
        bodies = [clone.getBodyNode(i) for i in range(clone.getNumBodyNodes())]
        T = np.empty((len(self._q), len(bodies), 4, 4))
        for f, q in enumerate(self._q):
            clone.setPositions(q)
            for b, bn in enumerate(bodies):
                T[f, b] = bn.getWorldTransform().matrix()
        outs = np.array(self._outputs, dtype=float).reshape(len(self._times), len(FRAME_OUTPUTS))
        return RecordedPoses(
            times=np.array(self._times), samples=np.array(self._samples, dtype=int),
            body_names=[bn.getName() for bn in bodies], transforms=T,
            local_com=np.array([bn.getLocalCOM() for bn in bodies], dtype=float),
            shapes=list(self._shapes),
            outputs={k: outs[:, i] for i, k in enumerate(FRAME_OUTPUTS)},
            zmp=np.array(self._zmp, dtype=float),
        )  # fmt: skip
