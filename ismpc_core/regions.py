"""Convex sub-regions of the kinematic admissible region (paper Sect. III-D, IV-A).

A :class:`ConvexRegion` is a convex polygon of allowed *displacements*
``Delta = f^1 - f^0`` of the first predicted footstep from the support foot, in
metres, expressed in the support-foot frame (x forward, y left). It carries the
paper's priority ``p(K_nu)`` and a kind label (K1, K2, K3, K1f, K1b, K1l, K1r,
or a generic piece name).

Regions are written for a *left* support foot (the swing foot is the right one,
so K-bar lies at y = -ell); :meth:`ConvexRegion.mirrored` gives the region for a
right support foot (y -> -y).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

#: Integer codes of the region kinds (FMU output ``selected_region_kind``).
KIND_CODES: dict[str, int] = {
    "none": 0,
    "K1": 1,
    "K2": 2,
    "K3": 3,
    "K1f": 4,
    "K1b": 5,
    "K1l": 6,
    "K1r": 7,
    "piece": 8,
}


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (Andrew's monotone chain) of 2-D points, no repeats."""
    pts = np.unique(np.asarray(points, dtype=float).reshape(-1, 2), axis=0)
    if len(pts) <= 2:
        return pts

    def cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[np.ndarray] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-15:
            lower.pop()
        lower.append(p)
    upper: list[np.ndarray] = []
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-15:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def halfspaces(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(A, b) with unit-norm rows such that the CCW polygon is {p : A p <= b}."""
    v = np.asarray(vertices, dtype=float)
    e = np.roll(v, -1, axis=0) - v
    normals = np.column_stack([e[:, 1], -e[:, 0]])  # outward for CCW order
    norms = np.linalg.norm(normals, axis=1)
    keep = norms > 1e-14
    normals = normals[keep] / norms[keep, None]
    b = np.einsum("ij,ij->i", normals, v[keep])
    return normals, b


def signed_margin(vertices: np.ndarray, p: np.ndarray) -> float:
    """Signed distance from ``p`` to the boundary of the convex polygon, positive inside [m].

    Inside, this is the paper's "minimum distance to the boundary" (Sect. IV-C);
    outside it is negative (minus the largest violated half-plane distance, a
    lower bound on the Euclidean distance that is exact for boxes near an edge).
    """
    A, b = halfspaces(vertices)
    return float(np.min(b - A @ np.asarray(p, dtype=float)))


# a box's unit outward normals, in the order (and with the signed zeros) ``halfspaces`` gives them for its
# vertices (x0, y0), (x1, y0), (x1, y1), (x0, y1): the closed form of the general constructor
_BOX_NORMALS = np.array([[0.0, -1.0], [1.0, -0.0], [0.0, 1.0], [-1.0, -0.0]])
_BOX_NORMALS.flags.writeable = False


def _readonly(*arrays: np.ndarray) -> None:
    for a in arrays:
        a.flags.writeable = False


@dataclass(frozen=True, eq=False)
class ConvexRegion:
    """A convex polygon of footstep displacements with a priority and a kind.

    ``vertices``: (n, 2) array, counter-clockwise, metres, support-foot frame.
    """

    vertices: np.ndarray
    kind: str = "K1"
    priority: int = 1
    _A: np.ndarray = field(init=False, repr=False, compare=False)
    _b: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices, dtype=float).reshape(-1, 2)
        if not np.all(np.isfinite(v)):
            raise ValueError(f"ConvexRegion {self.kind}: vertices must be finite")
        hull = convex_hull(v)
        if len(hull) < 3:
            raise ValueError(f"ConvexRegion {self.kind}: needs at least 3 non-collinear vertices")
        object.__setattr__(self, "vertices", hull)
        A, b = halfspaces(hull)
        object.__setattr__(self, "_A", A)
        object.__setattr__(self, "_b", b)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ConvexRegion):
            return NotImplemented
        return (self.kind, self.priority) == (other.kind, other.priority) and np.array_equal(
            self.vertices, other.vertices)

    def __hash__(self) -> int:
        return hash((self.kind, self.priority, self.vertices.tobytes()))

    def __getattr__(self, name: str):
        """Lazy vertices / half-planes of a box made by :meth:`box` (only called when missing).

        Read-only, like the box itself: regions are shared (e.g. kept by the MPC for a whole step).
        """
        d = self.__dict__
        if name in ("vertices", "_A", "_b") and "bounds" in d:
            x0, x1, y0, y1 = d["bounds"]
            d["vertices"] = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
            d["_A"] = _BOX_NORMALS
            d["_b"] = np.array([-y0, x1, y1, -x0])
            _readonly(d["vertices"], d["_b"])
            return d[name]
        raise AttributeError(name)

    @classmethod
    def _from_arrays(cls, vertices: np.ndarray, A: np.ndarray, b: np.ndarray, kind: str,
                     priority: int) -> "ConvexRegion":
        """A region from vertices and half-planes already in the constructor's form (no hull recomputation)."""
        r = object.__new__(cls)
        for name, value in (("vertices", vertices), ("kind", kind), ("priority", priority), ("_A", A), ("_b", b)):
            object.__setattr__(r, name, value)
        return r

    # -- constructors ------------------------------------------------------
    @classmethod
    def box(
        cls, x_min: float, x_max: float, y_min: float, y_max: float, kind: str = "K1", priority: int = 1
    ) -> "ConvexRegion":
        if not (x_max > x_min and y_max > y_min):
            raise ValueError(
                f"ConvexRegion.box {kind}: need x_min < x_max and y_min < y_max, got "
                f"x [{x_min}, {x_max}], y [{y_min}, {y_max}]"
            )
        if not all(math.isfinite(v) for v in (x_min, x_max, y_min, y_max)):
            raise ValueError(f"ConvexRegion.box {kind}: bounds must be finite")
        # the one fast path for boxes: vertices and half-planes in closed form (those of the general
        # constructor), made on first use (__getattr__), since the MPC mostly needs only the bounds
        r = object.__new__(cls)
        r.__dict__.update(kind=kind, priority=priority, is_box=True,
                          bounds=(float(x_min), float(x_max), float(y_min), float(y_max)))
        return r

    @classmethod
    def centered_box(
        cls, cx: float, cy: float, size_x: float, size_y: float, kind: str = "K1", priority: int = 1
    ) -> "ConvexRegion":
        return cls.box(cx - size_x / 2, cx + size_x / 2, cy - size_y / 2, cy + size_y / 2, kind, priority)

    # -- geometry ----------------------------------------------------------
    @property
    def A(self) -> np.ndarray:
        """Unit outward normals, (m, 2): region = {p : A p <= b}."""
        return self._A

    @property
    def b(self) -> np.ndarray:
        return self._b

    @cached_property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) [m]."""
        v = self.vertices
        return float(v[:, 0].min()), float(v[:, 0].max()), float(v[:, 1].min()), float(v[:, 1].max())

    @cached_property
    def is_box(self) -> bool:
        """True for an axis-aligned rectangle (x and y decouple in the QP)."""
        if len(self.vertices) != 4:
            return False
        return bool(np.all(np.min(np.abs(self._A), axis=1) < 1e-12))

    @property
    def area(self) -> float:
        x, y = self.vertices[:, 0], self.vertices[:, 1]
        return float(0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))

    @property
    def centroid(self) -> np.ndarray:
        return self.vertices.mean(axis=0)

    def contains(self, p: np.ndarray, tol: float = 1e-9) -> bool:
        return bool(np.all(self._A @ np.asarray(p, dtype=float) <= self._b + tol))

    def margin(self, p: np.ndarray) -> float:
        """Signed distance of ``p`` to the boundary, positive inside [m]."""
        return float(np.min(self._b - self._A @ np.asarray(p, dtype=float)))

    def mirrored(self) -> "ConvexRegion":
        """Region for the other support foot: y -> -y."""
        return ConvexRegion(self.vertices * np.array([1.0, -1.0]), self.kind, self.priority)

    def clipped(self, x_min: float, x_max: float, y_min: float, y_max: float,
                min_size: float = 0.0) -> "ConvexRegion | None":
        """Intersection with an axis-aligned box (for box regions); None if thinner than ``min_size``."""
        if not self.is_box:
            raise ValueError(f"ConvexRegion {self.kind}: clipped() needs a box region")
        x0, x1, y0, y1 = self.bounds
        x0, x1, y0, y1 = max(x0, x_min), min(x1, x_max), max(y0, y_min), min(y1, y_max)
        if x1 - x0 < max(min_size, 1e-12) or y1 - y0 < max(min_size, 1e-12):
            return None
        if (x0, x1, y0, y1) == self.bounds:
            return self
        return ConvexRegion.box(x0, x1, y0, y1, self.kind, self.priority)

    def translated(self, offset: np.ndarray) -> "ConvexRegion":
        """The same region moved by ``offset`` [m] (no hull recomputation)."""
        off = np.asarray(offset, dtype=float)
        return ConvexRegion._from_arrays(self.vertices + off, self._A, self._b + self._A @ off, self.kind,
                                         self.priority)

    def transformed(self, origin: np.ndarray, yaw: float) -> "ConvexRegion":
        """Vertices mapped by p -> origin + R(yaw) p (e.g. support frame -> world)."""
        if self.is_box:
            return self._transformed_box(origin, yaw)
        c, s = np.cos(yaw), np.sin(yaw)
        R = np.array([[c, -s], [s, c]])
        return ConvexRegion(self.vertices @ R.T + np.asarray(origin, float), self.kind, self.priority)

    def _transformed_box(self, origin: np.ndarray, yaw: float) -> "ConvexRegion":
        """``transformed`` of a box in closed form: the rotated corners and normals, started where the
        general constructor's hull starts (the lexicographic minimum), on Python floats."""
        x0, x1, y0, y1 = self.bounds
        ox, oy = (float(o) for o in np.asarray(origin, dtype=float).reshape(2))
        c, s = math.cos(yaw), math.sin(yaw)
        v = [(c * x - s * y + ox, s * x + c * y + oy) for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))]
        n = [(s, -c), (c, s), (-s, c), (-c, -s)]  # R(yaw) times the box normals (0,-1), (1,0), (0,1), (-1,0)
        k = min(range(4), key=lambda i: v[i])
        v, n = v[k:] + v[:k], n[k:] + n[:k]
        va, A = np.array(v), np.array(n)
        b = np.array([nx * px + ny * py for (nx, ny), (px, py) in zip(n, v)])
        _readonly(va, A, b)
        return ConvexRegion._from_arrays(va, A, b, self.kind, self.priority)

    @property
    def kind_code(self) -> int:
        return KIND_CODES.get(self.kind, KIND_CODES["piece"])
