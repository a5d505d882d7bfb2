"""A self-contained, animated 3D replay of a co-simulation run: ``robot.html`` (meshcat).

The page is meshcat's viewer (its JavaScript, ``meshcat/viewer/dist/main.min.js``,
ships inside the meshcat wheel and is inlined) and the scene as meshcat
commands (msgpack, base64), applied in order when the page loads. It needs no
server and no network: the scene is encoded here with meshcat's own command
and geometry classes instead of going through ``Visualizer.static_html()``,
which would start meshcat's ZMQ/websocket server process only to hand the
same commands back (and applies them through asynchronous ``fetch`` calls
whose order the page does not guarantee).

What it shows, one animation frame per recorded frame (``cosim.pose_log``):

- the HRP-4's bodies at their recorded poses (the URDF's visual boxes, left
  limbs tinted red and right ones blue);
- the ground, the obstacle boxes, and the footsteps as they land (where the
  plant's sole is at touch-down, ``Footstep.measured``), coloured by the kind of
  the sub-region the QP placed them in (``Footstep.region_kind``);
- the decomposition of the first footstep's region at the support foot
  (K1, K2, K3, K1f/b/l/r, pieces), coloured by kind, the selected sub-region
  outlined: the FMU outputs carry only the selected sub-region (index and
  kind) and its F^k, not the polygons, so the polygons are recomputed by the
  library (``cosim.summary.mpc_view``: ``ISMPC.prepare`` at that log row, from
  the logged CoM, feet references, landed footsteps and obstacles);
- F^k of the sub-region in the QP, from the FMU outputs ``feas_*``: a magenta
  rectangle on the ground (red while no sub-region is feasible,
  ``selected_region`` = 0);
- the DCM (``dcm_x/y``, the generator's, from the state measured at the start of
  the frame's step, 10 ms before the pose: the point F^k is checked against),
  the measured ZMP (after the step) and the reference ZMP as points;
- each push as a red arrow at the pushed body's CoM while it acts;
- meshcat's animation controls (Animations > default: play, pause, reset,
  time scrubber in simulated seconds, time scale).

Times in the animation are simulated seconds (clips at 1 "fps" with keys in
seconds). Floats are sent in single precision (about 0.1 um at 1 m). The camera
follows the robot (the whole scene moves under it, see ``build_scene``).
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ismpc_core import KIND_CODES

from .pose_log import RecordedPoses

#: colour of each sub-region kind (KIND_CODES), 0xRRGGBB
KIND_COLOURS: dict[str, int] = {
    "K1": 0x2CA02C, "K2": 0xFF7F0E, "K3": 0xD62728, "K1f": 0x1F77B4, "K1b": 0x9467BD,
    "K1l": 0x17BECF, "K1r": 0xBCBD22, "piece": 0x8C564B, "none": 0x7F7F7F,
}  # fmt: skip
KIND_NAMES: dict[int, str] = {v: k for k, v in KIND_CODES.items()}

MISSING_HINT = "the 3D replay (--viewer html) needs meshcat: pip install -e '.[viewer]' (or pip install 'meshcat>=0.3.2')"

#: heights of the flat items above the ground [m] (stacked so they do not z-fight)
Z_FOOTSTEP, Z_REGION, Z_SELECTED, Z_FK, Z_POINTS = 0.001, 0.002, 0.003, 0.004, 0.01
#: the scene's root: it moves so that the camera, orbiting the origin, follows the robot
ROOT = "/replay"
CAMERA_OFFSET = (1.1, -1.4, 1.5)  # camera from the followed point, world axes [m]: front-right, above
CAMERA_HEIGHT = 0.35  # the followed point's height above the ground [m]
CAMERA_SMOOTH_S = 1.0  # window of the moving average of the pelvis' x, y that the camera follows [s]


class ViewerUnavailable(ImportError):
    """meshcat (the optional extra ``[viewer]``) is not installed; the message says what to install."""


def require_meshcat() -> Any:
    """Import meshcat (and its msgpack), or raise ViewerUnavailable with the install hint."""
    try:
        import meshcat
        import umsgpack  # noqa: F401  (meshcat's own dependency: the command encoding)
    except ImportError as e:
        raise ViewerUnavailable(MISSING_HINT) from e
    return meshcat


def viewer_js_path() -> Path:
    """meshcat's bundled viewer (three.js, msgpack, dat.gui), as shipped in the wheel."""
    meshcat = require_meshcat()
    p = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    if not p.is_file():
        raise ViewerUnavailable(f"{p} is missing from the meshcat installation; reinstall it ({MISSING_HINT})")
    return p


class StaticScene:
    """meshcat commands collected in order, written as one HTML page that needs nothing else."""

    def __init__(self) -> None:
        mc = require_meshcat()
        self._mc = mc
        self._commands: list[bytes] = []

    def _path(self, path: str):
        return self._mc.path.Path(tuple(p for p in path.split("/") if p))

    def _send(self, command: Any) -> None:
        import umsgpack

        self._commands.append(umsgpack.packb(command.lower(), force_float_precision="single"))

    def set_object(self, path: str, geometry: Any, material: Any = None) -> None:
        self._send(self._mc.commands.SetObject(geometry, material, self._path(path)))

    def set_transform(self, path: str, matrix: np.ndarray) -> None:
        self._send(self._mc.commands.SetTransform(np.asarray(matrix, dtype=float), self._path(path)))

    def set_property(self, path: str, key: str, value: Any) -> None:
        self._send(self._mc.commands.SetProperty(key, value, self._path(path)))

    def set_animation(self, tracks: dict[str, list[tuple[str, str, Sequence[float], Sequence[Any]]]],
                      play: bool = True) -> None:
        """``tracks[path]`` = [(property, three.js type, times [s], values)], one clip per path.

        Tracks go out as three.js's own clip JSON with flat ``times`` and ``values`` (the form
        ``THREE.KeyframeTrack.parse`` takes besides meshcat's list of ``{time, value}`` keys), numbers
        as Float32Array extensions (how meshcat sends geometry): packing 55 bodies x 400 frames key by
        key in pure-Python msgpack took seconds, and the page decodes typed arrays without parsing."""
        import umsgpack

        def f32(x: Any) -> Any:
            return umsgpack.Ext(0x17, np.ascontiguousarray(np.asarray(x, dtype=np.float32).ravel()).tobytes())

        animations = []
        for path, props in tracks.items():
            lowered = []
            for prop, jstype, times, values in props:
                vals = [bool(v) for v in values] if jstype == "boolean" else f32(values)
                lowered.append({"name": "." + prop, "type": jstype, "times": f32(times), "values": vals})
            animations.append({"path": self._path(path).lower(),
                               "clip": {"fps": 1, "name": "default", "tracks": lowered}})  # times in seconds
        self._commands.append(umsgpack.packb(
            {"type": "set_animation", "animations": animations,
             "options": {"play": bool(play), "repetitions": 1}, "path": ""}, force_float_precision="single"))

    @property
    def commands(self) -> list[bytes]:
        """The encoded commands (msgpack), in the order the page applies them."""
        return list(self._commands)

    def html(self, title: str, overlay: str = "") -> str:
        """The page: meshcat's viewer inlined, the commands as base64, applied synchronously in order."""
        js = viewer_js_path().read_text(encoding="utf-8")
        if "</script" in js.lower():  # it would close the inline script early
            raise ViewerUnavailable(f"{viewer_js_path()} cannot be inlined (contains '</script'); use meshcat 0.3.2")
        cmds = json.dumps([base64.b64encode(c).decode("ascii") for c in self._commands])
        return _PAGE.format(title=html.escape(title), js=js, commands=cmds, overlay=overlay)


_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#replay-legend {{ position: absolute; left: 8px; top: 8px; padding: 6px 9px; background: rgba(255,255,255,0.85);
  font: 12px sans-serif; color: #222; border-radius: 4px; pointer-events: none; max-width: 42vw; }}
#replay-legend .sw {{ display: inline-block; width: 10px; height: 10px; margin: 0 3px 0 8px; vertical-align: middle; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="replay-legend">{overlay}</div>
<script>
{js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var replay_commands = {commands};
for (var i = 0; i < replay_commands.length; i++) {{
  var s = atob(replay_commands[i]);
  var b = new Uint8Array(s.length);
  for (var j = 0; j < s.length; j++) {{ b[j] = s.charCodeAt(j); }}
  viewer.handle_command_bytearray(b);
}}
var replay_ready = true;
</script>
</body>
</html>
"""


# ---------------------------------------------------------------------------------------------- scene

def _rgb(rgba: Sequence[float]) -> int:
    r, g, b = (int(round(255 * min(max(c, 0.0), 1.0))) for c in rgba[:3])
    return (r << 16) | (g << 8) | b


def _side_tint(body: str, rgba: Sequence[float]) -> int:
    """The URDF's colour, tinted red on the left limbs and blue on the right ones (as the plots draw
    the left and right feet), so that a crossing step reads at a glance (HRP-4 link names: L_*, R_*)."""
    r, g, b = (float(c) for c in rgba[:3])
    if body.startswith("L_"):
        r, g, b = min(1.0, r + 0.2), 0.8 * g, 0.8 * b
    elif body.startswith("R_"):
        r, g, b = 0.8 * r, 0.85 * g, min(1.0, b + 0.2)
    return _rgb((r, g, b))


def _translation(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def _quat_xyzw(R: np.ndarray) -> np.ndarray:
    """three.js quaternions (x, y, z, w), w >= 0, of rotation matrices (..., 3, 3) -> (..., 4).

    Shepperd's method: each matrix uses the largest of 1 + trace and 1 + 2 R_ii - trace, so the
    square root never takes a value near zero (rotations by about 180 degrees included)."""
    R = np.asarray(R, dtype=float)
    m = R.reshape(-1, 3, 3)
    d = np.stack([m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]], axis=1)
    tr = d.sum(axis=1)
    cand = np.column_stack([1.0 + 2.0 * d - tr[:, None], 1.0 + tr])  # 4 |q_x|^2, 4 |q_y|^2, 4 |q_z|^2, 4 |q_w|^2
    i = np.argmax(cand, axis=1)
    s = 2.0 * np.sqrt(cand[np.arange(len(m)), i])  # 4 |q_i|
    q = np.empty((len(m), 4))
    w = (m[:, 2, 1] - m[:, 1, 2], m[:, 0, 2] - m[:, 2, 0], m[:, 1, 0] - m[:, 0, 1])  # 4 w q_x, 4 w q_y, 4 w q_z
    xy, xz, yz = m[:, 0, 1] + m[:, 1, 0], m[:, 0, 2] + m[:, 2, 0], m[:, 1, 2] + m[:, 2, 1]  # 4 q_x q_y, ...
    rows = {0: (None, xy, xz, w[0]), 1: (xy, None, yz, w[1]), 2: (xz, yz, None, w[2]), 3: (w[0], w[1], w[2], None)}
    for k, terms in rows.items():
        sel = i == k
        for j, t in enumerate(terms):
            q[sel, j] = 0.25 * s[sel] if t is None else t[sel] / s[sel]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q *= np.where(q[:, 3:] < 0.0, -1.0, 1.0)
    return q.reshape(R.shape[:-2] + (4,))


def _polygon(mc: Any, vertices: np.ndarray, z: float) -> Any:
    """A flat polygon (convex, counter-clockwise, (n, 2) [m]) at height z, fan-triangulated."""
    n = len(vertices)
    v = np.column_stack([vertices, np.full(n, z)])
    faces = np.array([[0, i, i + 1] for i in range(1, n - 1)])
    return mc.geometry.TriangularMeshGeometry(v, faces)


def _outline(mc: Any, vertices: np.ndarray, z: float, colour: int) -> Any:
    v = np.column_stack([vertices, np.full(len(vertices), z)])
    v = np.vstack([v, v[:1]]).T.astype(np.float32)  # closed loop, (3, n + 1)
    return mc.geometry.Line(mc.geometry.PointsGeometry(v), mc.geometry.LineBasicMaterial(color=colour))


def _visibility(times: np.ndarray, on: np.ndarray) -> tuple[str, str, list[float], list[bool]]:
    """A visibility track with keys at the first frame and where it changes only (a boolean track
    holds its value until the next key), so the 100-odd decompositions of a run stay small."""
    on = np.asarray(on, dtype=bool)
    change = np.concatenate([[True], on[1:] != on[:-1]])
    change[-1] = True  # a key at the last frame: every clip lasts the whole run (scrubbing, looping)
    keep = np.flatnonzero(change)
    return ("visible", "boolean", times[keep].tolist(), on[keep].tolist())


def decompositions(run: Any, samples: np.ndarray) -> tuple[list[tuple[np.ndarray, list[Any]]], np.ndarray]:
    """The decomposition of the first footstep's region at every frame's log row, deduplicated.

    Returns the distinct ones, each (stance (2,) [m], regions (ConvexRegion, support frame)),
    and for every frame the index of its decomposition (-1: no footstep to place, none drawn).
    Recomputed by the library from the log (``cosim.summary.mpc_view``), since the FMU outputs
    carry the selected sub-region and its F^k but not the polygons.
    """
    from ismpc_core import ISMPC

    from .summary import mpc_view

    mpc = ISMPC(run.params, run.plan, mode=run.mode)  # one for all frames (mpc_view resets its state)
    distinct: list[tuple[np.ndarray, list[Any]]] = []
    keys: dict[bytes, int] = {}
    which = np.full(len(samples), -1, dtype=int)
    cache: dict[int, int] = {}
    for f, k in enumerate(samples):
        k = int(min(k, len(run.log) - 1))
        if k in cache:
            which[f] = cache[k]
            continue
        it = mpc_view(run, k, mpc)
        if it.regions:
            key = np.round(np.concatenate([it.stance] + [r.vertices.ravel() for r in it.regions]), 5).tobytes()
            key += "|".join(r.kind for r in it.regions).encode()
            if key not in keys:
                keys[key] = len(distinct)
                distinct.append((np.asarray(it.stance, dtype=float), list(it.regions)))
            which[f] = keys[key]
        cache[k] = int(which[f])
    return distinct, which


def build_scene(run: Any, poses: RecordedPoses) -> StaticScene:
    """The replay of ``run`` (a CosimRun) from the frames recorded during it."""
    if len(poses) == 0:
        raise ValueError("build_scene: no recorded frame")
    sc = StaticScene()
    mc = sc._mc
    G, Mat = mc.geometry, mc.geometry.MeshLambertMaterial
    times = poses.times
    tracks: dict[str, list[tuple[str, str, Sequence[float], Sequence[Any]]]] = {}
    p = run.params

    # ground (with a 0.25 m grid: the motion cue, since the camera follows the robot) and obstacles
    base_x = poses.transforms[:, 0, 0, 3]
    x_lo = np.floor(4.0 * (min(0.0, float(base_x.min())) - 1.0)) / 4.0
    x_hi = np.ceil(4.0 * (float(base_x.max()) + 1.0)) / 4.0
    sc.set_object(ROOT + "/ground", G.Box([x_hi - x_lo, 2.0, 0.01]), Mat(color=0xD9D9D9))
    sc.set_transform(ROOT + "/ground", _translation(0.5 * (x_lo + x_hi), 0.0, -0.005))
    sc.set_object(ROOT + "/ground_grid", _grid(mc, x_lo, x_hi, -1.0, 1.0, 0.25, 0.0003))
    for i, ((cx, cy), (sx, sy, sz)) in enumerate(run.obstacles):
        sc.set_object(f"{ROOT}/obstacles/{i}", G.Box([sx, sy, sz]), Mat(color=0x404040))
        sc.set_transform(f"{ROOT}/obstacles/{i}", _translation(cx, cy, 0.5 * sz))

    # the robot: one animated group per body, its visual shapes as children at their offsets
    for b, name in enumerate(poses.body_names):
        T = poses.transforms[:, b]
        tracks[f"{ROOT}/robot/{name}"] = [
            ("position", "vector3", times, T[:, :3, 3]),
            ("quaternion", "quaternion", times, _quat_xyzw(T[:, :3, :3])),
        ]
    for j, s in enumerate(poses.shapes):
        geom = {"box": lambda: G.Box(list(s.size)), "sphere": lambda: G.Sphere(s.size[0])}.get(s.kind)
        offset = s.offset
        if s.kind == "cylinder":  # three.js cylinders run along y, DART's along z
            geom = lambda: G.Cylinder(s.size[1], s.size[0])  # noqa: E731
            offset = offset @ np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], dtype=float)
        path = f"{ROOT}/robot/{s.body}/shape{j}"
        sc.set_object(path, geom(), Mat(color=_side_tint(s.body, s.rgba), opacity=float(s.rgba[3])))
        sc.set_transform(path, offset)

    # footsteps as they land, coloured by the kind of the sub-region the QP placed them in
    for i, fs in enumerate(run.footsteps):
        kind = KIND_NAMES.get(fs.region_kind, "none")
        path = f"{ROOT}/footsteps/{i}"
        sc.set_object(path, G.Box([p.foot_length, p.foot_width, 0.002]), Mat(color=KIND_COLOURS[kind], opacity=0.8))
        sc.set_transform(path, _translation(fs.measured[0], fs.measured[1], Z_FOOTSTEP))
        tracks[path] = [_visibility(times, times >= fs.t - 1e-9)]

    # the decomposition at the support foot, the selected sub-region outlined
    distinct, which = decompositions(run, poses.samples)
    selected = poses.outputs["selected_region"].astype(int)
    for d, (stance, regions) in enumerate(distinct):
        on = which == d
        for i, r in enumerate(regions):
            v = np.asarray(r.vertices, dtype=float) + stance
            colour = KIND_COLOURS.get(r.kind, KIND_COLOURS["piece"])
            path = f"{ROOT}/decomposition/{d}/{r.kind}_{i}"
            sc.set_object(path, _polygon(mc, v, Z_REGION), Mat(color=colour, opacity=0.3))
            tracks[path] = [_visibility(times, on)]
            chosen = on & (selected == i + 1)
            if not chosen.any():
                continue
            path = f"{ROOT}/decomposition/{d}/selected_{i}"
            sc.set_object(path, _polygon(mc, v, Z_SELECTED), Mat(color=colour, opacity=0.55))
            tracks[path] = [_visibility(times, chosen)]
            path = f"{ROOT}/decomposition/{d}/outline_{i}"
            sc.set_object(path, _outline(mc, v, Z_SELECTED, 0x000000))
            tracks[path] = [_visibility(times, chosen)]

    # F^k of the sub-region in the QP (FMU outputs), a unit square scaled to the bounds
    o = poses.outputs
    lo = np.column_stack([o["feas_xu_min"], o["feas_yu_min"]])
    hi = np.column_stack([o["feas_xu_max"], o["feas_yu_max"]])
    centre = 0.5 * (lo + hi)
    size = np.maximum(hi - lo, 1e-4)
    tracks[ROOT + "/fk"] = [
        ("position", "vector3", times, np.column_stack([centre, np.full(len(times), Z_FK)])),
        ("scale", "vector3", times, np.column_stack([size, np.ones(len(times))])),
    ]
    feasible = selected > 0
    sc.set_object(ROOT + "/fk/feasible", G.Box([1.0, 1.0, 0.001]), Mat(color=0xE377C2, opacity=0.6))
    sc.set_object(ROOT + "/fk/infeasible", G.Box([1.0, 1.0, 0.001]), Mat(color=0xFF0000, opacity=0.6))
    tracks[ROOT + "/fk/feasible"] = [_visibility(times, feasible)]
    tracks[ROOT + "/fk/infeasible"] = [_visibility(times, ~feasible)]

    # DCM and ZMP points
    for path, xy, colour, radius in (
        (ROOT + "/dcm", np.column_stack([o["dcm_x"], o["dcm_y"]]), 0x00A000, 0.015),
        (ROOT + "/zmp", poses.zmp, 0x0000FF, 0.012),
        (ROOT + "/zmp_ref", np.column_stack([o["zmp_ref_x"], o["zmp_ref_y"]]), 0x00BFFF, 0.008),
    ):
        sc.set_object(path + "/point", G.Sphere(radius), Mat(color=colour))
        tracks[path] = [("position", "vector3", times, np.column_stack([xy, np.full(len(times), Z_POINTS)]))]

    # pushes: an arrow from the pushed body's CoM along the force, while the push acts on the step of the frame
    h = p.sampling_time
    for i, pu in enumerate(run.scenario.pushes):
        f = np.asarray(pu.force, dtype=float)
        mag = float(np.linalg.norm(f))
        if mag == 0.0:
            continue
        u = f / mag
        length = float(np.clip(0.002 * mag, 0.1, 0.5))  # 2 mm per N
        head = 0.06
        acting = (times > pu.time + 1e-9) & (times - h < pu.time + pu.duration - 1e-9)
        base = poses.com_of(pu.body)
        tracks[f"{ROOT}/pushes/{i}"] = [("position", "vector3", times, base), _visibility(times, acting)]
        R = _rotation_y_to(u)
        sc.set_transform(f"{ROOT}/pushes/{i}/arrow", np.block([[R, np.zeros((3, 1))], [np.zeros((1, 3)), np.ones((1, 1))]]))
        sc.set_object(f"{ROOT}/pushes/{i}/arrow/shaft", G.Cylinder(length, 0.012), Mat(color=0xE00000))
        sc.set_transform(f"{ROOT}/pushes/{i}/arrow/shaft", _translation(0.0, 0.5 * length, 0.0))
        sc.set_object(f"{ROOT}/pushes/{i}/arrow/head", G.Cylinder(head, radiusTop=0.0, radiusBottom=0.03),
                      Mat(color=0xE00000))
        sc.set_transform(f"{ROOT}/pushes/{i}/arrow/head", _translation(0.0, length + 0.5 * head, 0.0))

    # the camera follows the robot: the scene (ROOT) moves back by the pelvis' x, y (averaged over
    # CAMERA_SMOOTH_S) and down by CAMERA_HEIGHT, and the camera orbits the origin (meshcat's orbit
    # controls look at a fixed world point, so moving the camera itself would keep it aimed at x = 0)
    follow_x = _moving_average(times, base_x, CAMERA_SMOOTH_S)
    follow_y = _moving_average(times, poses.transforms[:, 0, 1, 3], CAMERA_SMOOTH_S)
    tracks[ROOT] = [("position", "vector3", times,
                     np.column_stack([-follow_x, -follow_y, np.full(len(times), -CAMERA_HEIGHT)]))]
    sc.set_property("/Grid", "visible", False)
    sc.set_property("/Axes", "visible", False)
    x, y, z = CAMERA_OFFSET  # meshcat's camera sits in a y-up frame: (x, z, -y)
    sc.set_property("/Cameras/default/rotated/<object>", "position", [x, z, -y])
    sc.set_animation(tracks, play=True)
    return sc


def _moving_average(t: np.ndarray, x: np.ndarray, window_s: float) -> np.ndarray:
    """Centred moving average of x(t) over ``window_s`` (shorter at the ends)."""
    c = np.concatenate([[0.0], np.cumsum(x)])
    lo = np.searchsorted(t, t - 0.5 * window_s, side="left")
    hi = np.searchsorted(t, t + 0.5 * window_s, side="right")
    return (c[hi] - c[lo]) / (hi - lo)


def _grid(mc: Any, x_lo: float, x_hi: float, y_lo: float, y_hi: float, step: float, z: float) -> Any:
    """Grid lines on the ground every ``step`` [m]."""
    segs = [((x, y_lo), (x, y_hi)) for x in np.arange(x_lo, x_hi + 1e-9, step)]
    segs += [((x_lo, y), (x_hi, y)) for y in np.arange(y_lo, y_hi + 1e-9, step)]
    pts = np.array([[a[0], a[1], z] for seg in segs for a in seg], dtype=np.float32).T
    return mc.geometry.LineSegments(mc.geometry.PointsGeometry(pts), mc.geometry.LineBasicMaterial(color=0xA0A0A0))


def _rotation_y_to(u: np.ndarray) -> np.ndarray:
    """A rotation that takes the y axis to the unit vector u (three.js arrows are along y)."""
    y = np.array([0.0, 1.0, 0.0])
    c = float(np.dot(y, u))
    if c < -1.0 + 1e-9:
        return np.diag([1.0, -1.0, -1.0])
    v = np.cross(y, u)
    K = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + K + K @ K / (1.0 + c)


def legend_html(run: Any) -> str:
    """The overlay: the run and what the colours and symbols mean."""
    from .summary import variant_label

    def sw(colour: int, label: str) -> str:
        return f'<span class="sw" style="background:#{colour:06x}"></span>{html.escape(label)}'

    outcome = f"fell at {run.fall_time:.2f} s" if run.fell else ("completed" if run.completed else "stopped")
    kinds = " ".join(sw(KIND_COLOURS[k], k) for k in ("K1", "K2", "K3", "K1f", "K1b", "K1l", "K1r", "piece"))
    return (f"<b>{html.escape(run.scenario.name)}</b> ({html.escape(variant_label(run.mode, run.scenario.params))},"
            f" {html.escape(str(run.extra.get('controller', '')))} plant): {outcome}<br>"
            f"sub-regions / footsteps by kind:{kinds}<br>"
            f"{sw(0xE377C2, 'F^k of the selected sub-region')}{sw(0xFF0000, 'F^k, none feasible')}"
            f"{sw(0x00A000, 'DCM')}{sw(0x0000FF, 'ZMP')}{sw(0x00BFFF, 'ZMP ref')}{sw(0xE00000, 'push')}<br>"
            "robot: left limbs reddish, right limbs bluish; "
            "play / pause / scrub: Animations &gt; default (top right); time in simulated s")


def write_replay(run: Any, poses: RecordedPoses, path: str | Path) -> Path:
    """Write the replay of ``run`` to ``path`` (e.g. ``out/.../robot.html``); return the path."""
    from .summary import variant_label

    scene = build_scene(run, poses)
    title = f"{run.scenario.name} ({variant_label(run.mode, run.scenario.params)})"
    path = Path(path)
    path.write_text(scene.html(title, legend_html(run)), encoding="utf-8")
    return path
