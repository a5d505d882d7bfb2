"""Issue 16: the self-contained 3D replay of a run (``--viewer html``: cosim.pose_log + cosim.viewer).

One short DART co-simulation (3 s, an obstacle and a push) is recorded by the
PoseRecorder and, in parallel, by an observer that reads every body's world
transform from the plant itself at every step; the page built from the
recorder is decoded back into meshcat's commands and checked against the run.
Where Chromium is installed, the page is opened headless (swiftshader WebGL)
and its canvas is checked to draw and to change with the animation's time.
"""

from __future__ import annotations

import base64
import io
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

pytest.importorskip("meshcat", reason="the [viewer] extra (meshcat) is not installed")
import umsgpack  # noqa: E402  (meshcat's dependency)

from cosim.cli import main as cli_main  # noqa: E402
from ismpc_core import KIND_CODES  # noqa: E402
from cosim.hrp4_world import HRP4World  # noqa: E402
from cosim.master import run_cosim  # noqa: E402
from cosim.plant_config import PlantConfig  # noqa: E402
from cosim.pose_log import PoseRecorder  # noqa: E402
from cosim.scenario import load_scenario  # noqa: E402
from cosim.viewer import KIND_COLOURS, KIND_NAMES, ROOT, _quat_xyzw, _visibility, decompositions, viewer_js_path, write_replay  # noqa: E402,E501

REPO = Path(__file__).resolve().parents[1]

SCENARIO = """
name = "viewer_walk"
duration = 3.0
mode = "nonconvex"
[walk]
stride_x = 0.2
n_steps = 4
first_swing = "left"
[[obstacle]]
at_footstep = 2
size = [0.04, 0.07, 0.01]
[[push]]
time = 2.0
force = [20.0, 30.0, 0.0]
duration = 0.1
"""


class PlantTruth:
    """Every body's world transform, read from the plant at every step (what the replay must show)."""

    def __init__(self) -> None:
        self.times: list[float] = []
        self.transforms: list[np.ndarray] = []

    def step_finished(self, t, plant, measurement, outputs) -> None:
        sk = plant.skeleton
        self.times.append(t)
        self.transforms.append(np.array([sk.getBodyNode(i).getWorldTransform().matrix()
                                         for i in range(sk.getNumBodyNodes())]))


@pytest.fixture(scope="module")
def replay(tmp_path_factory):
    path = tmp_path_factory.mktemp("viewer") / "viewer_walk.toml"
    path.write_text(SCENARIO)
    rec, truth = PoseRecorder(), PlantTruth()
    run = run_cosim(load_scenario(str(path)), observers=(rec, truth))
    poses = rec.poses()
    page = write_replay(run, poses, path.parent / "robot.html")
    html = page.read_text()
    return {"run": run, "rec": rec, "poses": poses, "truth": truth, "page": page, "html": html,
            "commands": commands(html)}


def commands(html: str) -> list[dict]:
    """The page's meshcat commands, decoded as the viewer decodes them."""
    m = re.search(r"var replay_commands = (\[.*?\]);\n", html, re.S)
    assert m, "the page carries no replay commands"
    return [umsgpack.unpackb(base64.b64decode(c)) for c in json.loads(m.group(1))]


def objects(cmds: list[dict]) -> dict[str, dict]:
    return {c["path"]: c["object"] for c in cmds if c["type"] == "set_object"}


def _array(x) -> np.ndarray:
    if isinstance(x, umsgpack.Ext):  # a typed array, as the page's decoder makes it
        assert x.type == 0x17, "Float32Array"
        return np.frombuffer(x.data, dtype=np.float32).astype(float)
    return np.asarray(x)


def clips(cmds: list[dict]) -> dict[str, dict]:
    """clips[path][track name] = keys [{"time", "value"}], from the three.js clip JSON of the animation."""
    anims = [c for c in cmds if c["type"] == "set_animation"]
    assert len(anims) == 1, "one animation"
    out: dict[str, dict] = {}
    for a in anims[0]["animations"]:
        assert a["clip"]["fps"] == 1  # key times are simulated seconds
        out[a["path"]] = {}
        for t in a["clip"]["tracks"]:
            times, values = _array(t["times"]), _array(t["values"])
            values = values.reshape(len(times), -1) if t["type"] != "boolean" else values
            out[a["path"]][t["name"]] = [{"time": float(tt), "value": v.tolist() if hasattr(v, "tolist") else v}
                                         for tt, v in zip(times, values)]
    return out


def material_colour(obj: dict) -> int:
    return obj["materials"][0]["color"]


# -------------------------------------------------------------------------------- recording


def test_recorded_poses_are_the_plants_at_those_instants(replay):
    """The replay's body poses equal the plant's bodies' world transforms at the recorded instants."""
    poses, truth = replay["poses"], replay["truth"]
    assert len(poses) >= 90  # 3 s at about 30 fps
    for f, (t, k) in enumerate(zip(poses.times, poses.samples)):
        assert truth.times[k] == t
        np.testing.assert_allclose(poses.transforms[f], truth.transforms[k], rtol=0, atol=1e-12)


def test_frames_at_about_30_fps_of_simulated_time(replay):
    """A frame every frame_dt (0.03 s: every 3rd 10 ms sample), from the first step to the end."""
    poses, run = replay["poses"], replay["run"]
    h = run.params.sampling_time
    np.testing.assert_allclose(np.diff(poses.times), 3 * h, atol=1e-9)
    assert poses.times[0] == pytest.approx(h) and poses.times[-1] > run.scenario.duration - 3 * h


@pytest.fixture(scope="module")
def plant():
    from cosim.plant import HRP4Plant

    return HRP4Plant()


class _M:
    zmp = np.zeros(2)


@given(ratio=st.one_of(st.sampled_from([1.0, 1.0 + 1e-9, 2.0, 2.0 - 1e-9, 2.0 + 1e-5, 2.0 - 1e-5, 3.0, 7.5, 0.5]),
                       st.floats(0.1, 8.0)))
def test_frame_spacing_is_the_first_sample_at_least_frame_dt_later(plant, ratio):
    """Frames are taken at the first step and then at the first step ending at least frame_dt after
    the last frame (1 ns of slack for the clock's rounding): ceil(frame_dt / h) samples apart, one
    when frame_dt < h; sampled at and around integer ratios, where the rounding decides."""
    from fmu_src.nonconvex_ismpc_fmu_ports import OUTPUTS

    h = 0.01
    d = ratio - round(ratio)
    assume(abs(d) < 1e-8 or abs(d) > 1e-6)  # not within the slack's width of a multiple of h
    expected = max(1, round(ratio) if abs(d) < 1e-8 else int(np.ceil(ratio)))
    rec = PoseRecorder(frame_dt=ratio * h)
    out = dict.fromkeys((p.name for p in OUTPUTS), 0.0)
    for k in range(1, 60):
        rec.step_finished(k * h, plant, _M(), out)
    times = rec.poses().times
    assert times[0] == pytest.approx(h)
    assert set(np.round(np.diff(times) / h).astype(int).tolist()) == {expected}


def test_frame_dt_must_be_positive():
    for bad in (0.0, -0.03, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="frame_dt"):
            PoseRecorder(frame_dt=bad)


# -------------------------------------------------------------------------------- the page


def test_page_is_self_contained(replay):
    """No http(s):// script or asset: the only scripts are inline (meshcat's bundle, byte for byte the
    wheel's, and the scene), no element loads a URL, and the page's own text names no http(s) URL."""
    html = replay["html"]
    bundle = viewer_js_path().read_text(encoding="utf-8")
    assert bundle in html
    own = html.replace(bundle, "")
    assert not re.search(r"https?://", own, re.I)
    assert not re.search(r"<script[^>]*\bsrc\s*=", html, re.I)
    assert not re.search(r"<(link|img|iframe|source|video|audio|embed|object)\b", own, re.I)
    assert not re.search(r"url\(|@import", own, re.I)
    # the bundle's own loads: meshcat fetches only what the scene commands give it, which here are none
    kinds = {c["type"] for c in commands(html)}
    assert kinds <= {"set_object", "set_transform", "set_property", "set_animation"}


def test_one_frame_per_recorded_instant(replay):
    """Every body is animated with one key per recorded frame, at the recorded (simulated) times."""
    poses, cl = replay["poses"], clips(replay["commands"])
    for name in poses.body_names:
        tracks = cl[f"{ROOT}/robot/{name}"]
        for prop in (".position", ".quaternion"):
            keys = tracks[prop]
            assert len(keys) == len(poses)
            np.testing.assert_allclose([k["time"] for k in keys], poses.times, rtol=1e-6)
        values = np.array([k["value"] for k in tracks[".position"]])
        np.testing.assert_allclose(values, poses.transforms[:, poses.body_index(name), :3, 3], atol=1e-6)


def test_scene_has_the_obstacles_footsteps_and_regions(replay):
    run, poses = replay["run"], replay["poses"]
    cmds = replay["commands"]
    objs, cl = objects(cmds), clips(cmds)
    # obstacles: boxes of the scenario's size
    assert len(run.obstacles) == 1
    box = objs[f"{ROOT}/obstacles/0"]["geometries"][0]
    assert [box["width"], box["height"], box["depth"]] == pytest.approx(run.obstacles[0][1])
    # footsteps: one per landed step, coloured by the kind of its sub-region, visible from touch-down
    assert len(run.footsteps) >= 2
    for i, fs in enumerate(run.footsteps):
        assert material_colour(objs[f"{ROOT}/footsteps/{i}"]) == KIND_COLOURS[KIND_NAMES[fs.region_kind]]
        keys = cl[f"{ROOT}/footsteps/{i}"][".visible"]
        on = [k["time"] for k in keys if k["value"]]
        assert on and min(on) == pytest.approx(poses.times[np.argmax(poses.times >= fs.t - 1e-9)], rel=1e-6)
    # the decomposition: K1 and, around the obstacle, the cut sub-regions
    kinds = {p.rsplit("/", 1)[1].rsplit("_", 1)[0] for p in objs if p.startswith(f"{ROOT}/decomposition/")}
    assert "K1" in kinds and kinds & {"K1f", "K1b", "K1l", "K1r", "piece"}
    assert {f"{ROOT}/fk/feasible", f"{ROOT}/dcm/point", f"{ROOT}/zmp/point"} <= set(objs)


def test_drawn_decomposition_is_the_fmus(replay):
    """The polygons (recomputed by the library) are the FMU's: as many sub-regions as its region_count,
    and the one it selected has the kind it reports."""
    run, poses = replay["run"], replay["poses"]
    distinct, which = decompositions(run, poses.samples)
    count = run.log.array("region_count")
    sel = poses.outputs["selected_region"].astype(int)
    kind = poses.outputs["selected_region_kind"].astype(int)
    checked = 0
    for f, d in enumerate(which):
        if d < 0:
            continue
        regions = distinct[d][1]
        assert len(regions) == count[poses.samples[f]]
        if sel[f] > 0:
            assert KIND_CODES.get(regions[sel[f] - 1].kind, KIND_CODES["piece"]) == kind[f]
            checked += 1
    assert checked > len(poses) // 2


def test_push_arrow_only_while_the_push_acts(replay):
    run, poses = replay["run"], replay["poses"]
    cl = clips(replay["commands"])
    (push,) = run.scenario.pushes
    keys = cl[f"{ROOT}/pushes/0"][".visible"]
    t_keys = np.array([k["time"] for k in keys])
    state = np.array([keys[max(0, np.searchsorted(t_keys, t + 1e-6) - 1)]["value"] for t in poses.times])
    h = run.params.sampling_time
    acts = (poses.times > push.time + 1e-9) & (poses.times - h < push.time + push.duration - 1e-9)
    assert acts.sum() >= 3 and np.array_equal(state, acts)


@given(st.lists(st.booleans(), min_size=1, max_size=60))
def test_visibility_track_holds_each_frames_value(on):
    """The compressed visibility track (keys where it changes, and at both ends) gives every frame its value."""
    times = 0.03 * np.arange(1, len(on) + 1)
    _, _, kt, kv = _visibility(times, np.array(on))
    assert kt[0] == times[0] and kt[-1] == times[-1]
    got = [kv[int(np.searchsorted(kt, t, side="right")) - 1] for t in times]
    assert got == list(on)


def _matrix(q):  # three.js (x, y, z, w) -> rotation matrix
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


@given(axis=st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda a: np.linalg.norm(a) > 1e-3),
       angle=st.one_of(st.sampled_from([0.0, 1e-9, np.pi, np.pi - 1e-9, -np.pi]), st.floats(-np.pi, np.pi)))
def test_quaternion_gives_back_the_rotation(axis, angle):
    """Body orientations survive the conversion, including at 0 and 180 degrees (trace -1)."""
    a = np.asarray(axis) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    R = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K
    q = _quat_xyzw(R)
    assert q[3] >= 0.0
    np.testing.assert_allclose(_matrix(q), R, atol=1e-9)
    np.testing.assert_allclose(_quat_xyzw(np.stack([R, R.T])), [q, _quat_xyzw(R.T)])  # batched = one by one


# -------------------------------------------------------------------------------- the CLI


def test_cli_run_writes_robot_html_next_to_summary(tmp_path):
    sc = tmp_path / "tiny.toml"
    sc.write_text(SCENARIO.replace("duration = 3.0", "duration = 0.6"))
    out = tmp_path / "out"
    assert cli_main(["run", str(sc), "--no-plots", "--viewer", "html", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert Path(summary["replay"]) == out / "robot.html"
    bodies = HRP4World(PlantConfig()).skeleton.getNumBodyNodes()  # 27: welded links are merged
    assert len(clips(commands((out / "robot.html").read_text()))) > bodies  # a clip per body, and the markers'


def test_cli_compare_writes_one_robot_html_per_variant(tmp_path):
    sc = tmp_path / "tiny.toml"
    sc.write_text(SCENARIO.replace("duration = 3.0", "duration = 0.3"))
    out = tmp_path / "cmp"
    assert cli_main(["compare", str(sc), "--variants", "standard,nonconvex", "--no-plots", "--viewer", "html",
                     "--out", str(out)]) == 0
    for variant in ("standard", "nonconvex"):
        assert (out / variant / "summary.json").is_file() and (out / variant / "robot.html").is_file()
        assert json.loads((out / variant / "summary.json").read_text())["variant"] == variant


def test_cli_viewer_without_meshcat_exits_3_and_names_the_extra(tmp_path, monkeypatch, capsys):
    for name in [m for m in sys.modules if m == "meshcat" or m.startswith("meshcat.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "meshcat", None)  # import meshcat -> ImportError
    out = tmp_path / "out"
    assert cli_main(["run", "obstacle", "--viewer", "html", "--out", str(out)]) == 3
    err = capsys.readouterr().err
    assert "[viewer]" in err and "meshcat" in err
    assert not out.exists()  # refused before simulating


# -------------------------------------------------------------------------------- in a browser


def test_page_renders_in_headless_chromium_and_moves(replay):
    """The canvas draws (not blank) and changes between two instants of the animation; the page
    requests nothing but itself (and data: URIs)."""
    sys.path.insert(0, str(REPO / "tools"))
    try:
        from render_replay import HeadlessChromium, find_chromium
    finally:
        sys.path.remove(str(REPO / "tools"))
    if find_chromium() is None:
        pytest.skip("Chromium is not installed (apt-get install chromium)")
    pytest.importorskip("websocket", reason="websocket-client (the test extra) is not installed")
    from PIL import Image

    with HeadlessChromium(640, 400, timeout_s=60) as chrome:
        chrome.open(replay["page"])
        assert chrome.duration() == pytest.approx(replay["poses"].times[-1], rel=1e-6)
        chrome.seek(0.5)
        a = np.asarray(Image.open(io.BytesIO(chrome.canvas_png())).convert("RGB"), dtype=float)
        chrome.seek(2.5)
        b = np.asarray(Image.open(io.BytesIO(chrome.canvas_png())).convert("RGB"), dtype=float)
        outside = [u for u in chrome.requests if not u.startswith(("file:", "data:", "about:", "blob:"))]
        errors = chrome.console_errors
    assert a.shape[0] >= 300 and a.shape[1] >= 600
    for img in (a, b):
        assert img.std() > 10.0  # not one colour
        assert len(np.unique(img.reshape(-1, 3), axis=0)) > 200
    assert np.abs(a - b).mean(axis=2).__gt__(30).mean() > 0.01  # >1 % of the pixels changed clearly
    assert outside == [] and errors == []
