"""Tests of the DART HRP-4 plant (cosim/plant.py) and its whole-body controller.

Run from the repository root: ``python -m pytest tests/test_plant.py``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

dart = pytest.importorskip("dartpy")

from cosim.plant import (  # noqa: E402
    PAPER_OBSTACLE_SIZE,
    HRP4Plant,
    Measurement,
    PlantConfig,
    TaskReferences,
    default_urdf_path,
)
from cosim.id_wbc import IDGains  # noqa: E402
from cosim.wbc import WBCGains, rotz, so3_log  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
REFERENCE = REPO / ".." / "shared" / "reference" / "hrp4"
G = 9.81


# --------------------------------------------------------------------------- helpers
def min_jerk(s: float) -> tuple[float, float, float]:
    """Minimum-jerk profile on [0, 1]: value, first and second derivative (per unit s)."""
    s = min(max(s, 0.0), 1.0)
    return (
        10 * s**3 - 15 * s**4 + 6 * s**5,
        30 * s**2 - 60 * s**3 + 30 * s**4,
        60 * s - 180 * s**2 + 120 * s**3,
    )


def refs_with(base: TaskReferences, **changes) -> TaskReferences:
    d = {k: getattr(base, k) for k in TaskReferences.__dataclass_fields__}
    d.update(changes)
    return TaskReferences(**d)


def scripted_step(
    plant: HRP4Plant,
    dx: float = 0.1,
    dy: float = 0.0,
    lift: float = 0.03,
    t_shift: float = 1.5,
    t_swing: float = 1.0,
    stop_on: str | None = None,
) -> list[Measurement]:
    """Quasi-static step of the right foot by (dx, dy): CoM over the left foot, swing, CoM back.

    References are for the end of each control period, like the IS-MPC's.
    Stops early on a fall or on an event of kind ``stop_on``.
    """
    T = plant.config.control_period
    m0 = plant.measure()
    base = TaskReferences.standing(m0)
    c0 = m0.com_pos.copy()
    c_left = np.array([m0.lfoot_pos[0], m0.lfoot_pos[1] - 0.01, c0[2]])
    r0 = m0.rfoot_pos.copy()
    r1 = r0 + np.array([dx, dy, 0.0])
    out = []

    def com_move(a: np.ndarray, b: np.ndarray, dur: float, t: float):
        s, ds, dds = min_jerk(t / dur)
        return a + (b - a) * s, (b - a) * ds / dur, (b - a) * dds / dur**2

    k = 0
    phases = [("shift", t_shift), ("swing", t_swing), ("back", t_shift)]
    for name, dur in phases:
        for i in range(int(round(dur / T))):
            t = (i + 1) * T
            rf, rv = (r0 if name == "shift" else r1), np.zeros(3)
            if name == "shift":
                c, cv, ca = com_move(c0, c_left, dur, t)
            elif name == "back":
                c_end = np.array([0.5 * (m0.lfoot_pos[0] + r1[0]), 0.5 * (m0.lfoot_pos[1] + r1[1]), c0[2]])
                c, cv, ca = com_move(c_left, c_end, dur, t)
            else:
                c, cv, ca = c_left, np.zeros(3), np.zeros(3)
                s, ds, _ = min_jerk(t / dur)
                h = lift * math.sin(math.pi * s)
                hv = lift * math.pi * math.cos(math.pi * s) * ds / dur
                rf = r0 + (r1 - r0) * s + np.array([0.0, 0.0, h])
                rv = (r1 - r0) * ds / dur + np.array([0.0, 0.0, hv])
            refs = refs_with(base, com_pos=c, com_vel=cv, com_acc=ca, rfoot_pos=rf, rfoot_vel=rv)
            out.append(plant.step(refs))
            k += 1
            if plant.fallen or (stop_on and any(e.kind == stop_on for e in plant.events)):
                return out
    return out


def stand(plant: HRP4Plant, seconds: float, refs: TaskReferences | None = None) -> Measurement:
    refs = refs or TaskReferences.standing(plant.measure())
    m = plant.measure()
    for _ in range(int(round(seconds / plant.config.control_period))):
        m = plant.step(refs)
    return m


@pytest.fixture(scope="module")
def standing_run():
    """A plant that stood for 5 s, with the initial measurement."""
    plant = HRP4Plant()
    m0 = plant.measure()
    m = stand(plant, 5.0, TaskReferences.standing(m0))
    return plant, m0, m


# --------------------------------------------------------------------------- model
def test_model_is_package_data_and_loads():
    path = default_urdf_path()
    assert path.is_file() and path.parent.name == "models"
    assert "/shared/" not in path.resolve().as_posix()
    text = path.read_text()
    assert ".dae" not in text and "<mesh" not in text, "primitive visuals only"
    assert text.count("<collision>") == 2
    skel = dart.utils.DartLoader().parseSkeleton(str(path))
    assert skel.getNumDofs() == 30
    assert skel.getBodyNode("l_sole") is not None and skel.getBodyNode("r_sole") is not None


def test_initial_pose_soles_on_ground():
    plant = HRP4Plant()
    m = plant.measure()
    assert abs(m.lfoot_pos[2]) < 1e-9 and abs(m.rfoot_pos[2]) < 1e-9
    assert m.contact_left and m.contact_right
    skel = plant.skeleton
    for name, deg in {"L_KNEE_P": 50, "R_HIP_P": -25, "R_HIP_R": -3, "L_ANKLE_R": -3, "R_ELBOW_P": -25}.items():
        assert skel.getDof(name).getPosition() == pytest.approx(math.radians(deg))
    assert 0.70 < m.com_pos[2] < 0.75
    np.testing.assert_allclose(m.zmp, m.com_pos[:2])


@pytest.mark.skipif(not REFERENCE.is_dir(), reason=f"reference HRP-4 description not found at {REFERENCE}")
def test_model_matches_reference_description():
    loader = dart.utils.DartLoader()
    ref = loader.parseSkeleton(str((REFERENCE / "urdf" / "hrp4.urdf").resolve()))
    assert ref is not None
    plant = HRP4Plant(PlantConfig(merge_fixed_links=False))  # the file as shipped (merging: test_urdf_merge)
    ours = plant.skeleton
    names = [ours.getDof(i).getName() for i in range(ours.getNumDofs())]
    assert names == [ref.getDof(i).getName() for i in range(ref.getNumDofs())]
    assert ours.getNumBodyNodes() == ref.getNumBodyNodes()
    assert abs(ours.getMass() - ref.getMass()) / ref.getMass() < 0.005
    for lim in ("getPositionLowerLimits", "getPositionUpperLimits", "getVelocityUpperLimits", "getForceUpperLimits"):
        np.testing.assert_allclose(getattr(ours, lim)()[6:], getattr(ref, lim)()[6:], err_msg=lim)
    ref.setPositions(ours.getPositions())  # same pose, same base placement
    assert np.linalg.norm(ours.getCOM() - ref.getCOM()) < 0.005
    for sole in ("l_sole", "r_sole"):
        To = ours.getBodyNode(sole).getWorldTransform()
        Tr = ref.getBodyNode(sole).getWorldTransform()
        assert np.linalg.norm(To.translation() - Tr.translation()) < 0.001
        assert np.linalg.norm(so3_log(To.rotation() @ Tr.rotation().T)) < 1e-3
    # joint axes, body by body
    for i in range(1, ours.getNumJoints()):
        jo, jr = ours.getJoint(i), ref.getJoint(ours.getJoint(i).getName())
        assert jr is not None and type(jo) is type(jr)
        if isinstance(jo, dart.dynamics.RevoluteJoint):
            np.testing.assert_allclose(jo.getAxis(), jr.getAxis())


# --------------------------------------------------------------------------- standing
def test_stands_5s_without_drift(standing_run):
    plant, m0, m = standing_run
    assert not plant.fallen and plant.events == []
    assert np.linalg.norm(m.com_pos - m0.com_pos) < 0.003
    assert np.linalg.norm(m.com_vel) < 1e-3
    assert m.contact_left and m.contact_right
    assert m.time == pytest.approx(5.0)


def test_zmp_matches_com_projection_standing(standing_run):
    plant, _, m = standing_run
    err = float(np.linalg.norm(m.zmp - m.com_pos[:2]))
    print(f"standing ZMP - CoM projection: {err * 1e3:.4f} mm")
    assert err < 0.005
    # the ground reaction force carries the weight (sign of contact.force handled)
    grf = plant.ground_reaction_force
    assert grf[2] == pytest.approx(plant.mass * G, rel=0.01)


def test_zmp_follows_lateral_com_shift():
    """Quasi-static shift of the CoM over the left foot: the ZMP (from contact forces) follows it."""
    plant = HRP4Plant()
    ms = scripted_step(plant, dx=0.0, lift=0.0, t_shift=1.5, t_swing=0.2)
    m = ms[int(round(1.7 / 0.01))]  # end of the shift + 0.2 s hold
    assert not plant.fallen
    assert abs(m.zmp[1] - m.com_pos[1]) < 0.01
    assert m.zmp[1] > 0.07  # really over the left foot


# --------------------------------------------------------------------------- push / fall
def test_push_changes_momentum_by_impulse():
    """m dv = F T + contact impulse + m g T: the push is applied for exactly its duration.

    The feet are on the ground, so friction takes up part of the push: the test
    compares the momentum change with the impulses of every external force.
    """
    plant = HRP4Plant()
    refs = TaskReferences.standing(plant.measure())
    stand(plant, 0.5, refs)
    F = np.array([60.0, 40.0, 0.0])
    duration = 0.05
    v0 = plant.measure().com_vel.copy()
    plant.apply_push(F, duration, body="torso")
    contact_impulse = np.zeros(3)
    n = 10
    v_end_of_push = v0
    for k in range(n):
        plant.step(refs)
        contact_impulse += plant.ground_reaction_force * plant.config.control_period
        if k == int(round(duration / plant.config.control_period)) - 1:
            v_end_of_push = plant.measure().com_vel.copy()
    v1 = plant.measure().com_vel
    M = plant.mass
    push_impulse = M * (v1 - v0) - contact_impulse - M * np.array([0, 0, -G]) * n * plant.config.control_period
    ratio = float(push_impulse @ F / (F @ F * duration))
    raw_ratio = float((v_end_of_push - v0) @ F / (F @ F * duration / M))
    print(f"push: impulse ratio {ratio:.5f}, raw CoM velocity ratio (friction included) {raw_ratio:.3f}")
    assert ratio == pytest.approx(1.0, abs=0.15)
    assert np.linalg.norm(np.cross(push_impulse, F)) / (F @ F * duration) < 0.15
    assert raw_ratio > 0.0  # the robot does move with the push


def test_large_push_without_control_is_a_fall():
    plant = HRP4Plant(PlantConfig(control_enabled=False))
    refs = TaskReferences.standing(plant.measure())
    stand(plant, 0.2, refs)
    plant.apply_push((250.0, 0.0, 0.0), 0.2, body="torso")
    for _ in range(300):
        plant.step(refs)
        if plant.fallen:
            break
    assert plant.fallen
    falls = [e for e in plant.events if e.kind == "fall"]
    assert len(falls) == 1 and falls[0].time > 0.2
    assert "tilt" in falls[0].detail or "height" in falls[0].detail


def test_a_robot_thrown_faster_than_fall_com_speed_has_fallen():
    plant = HRP4Plant(PlantConfig(fall_com_speed=0.3))
    refs = TaskReferences.standing(plant.measure())
    stand(plant, 0.1, refs)
    assert not plant.fallen
    plant.apply_push((0.0, 600.0, 0.0), 0.05, body="body")  # 30 N s on 40 kg: about 0.75 m/s
    for _ in range(20):
        plant.step(refs)
    falls = [e for e in plant.events if e.kind == "fall"]
    assert plant.fallen and len(falls) == 1 and "CoM speed" in falls[0].detail


def test_apply_push_rejects_bad_input():
    plant = HRP4Plant()
    with pytest.raises(ValueError, match="body"):
        plant.apply_push((10, 0, 0), 0.1, body="no_such_body")
    with pytest.raises(ValueError, match="duration"):
        plant.apply_push((10, 0, 0), 0.0)
    with pytest.raises(ValueError, match="finite"):
        plant.apply_push((math.nan, 0, 0), 0.1)


# --------------------------------------------------------------------------- save / restore
def _trajectory(plant: HRP4Plant, refs: TaskReferences, n: int) -> np.ndarray:
    rows = []
    for _ in range(n):
        m = plant.step(refs)
        rows.append(np.r_[m.time, m.com_pos, m.com_vel, m.zmp, m.lfoot_pos, m.rfoot_pos, m.base_pos, m.base_rpy])
    return np.array(rows)


def test_save_restore_bit_identical_with_pending_push():
    plant = HRP4Plant()
    refs = TaskReferences.standing(plant.measure())
    stand(plant, 0.3, refs)
    plant.apply_push((40.0, -30.0, 0.0), 0.1)
    plant.step(refs)  # the push is half-way when the state is saved
    s = plant.save_state()
    q = plant.skeleton.getPositions().copy()
    a = _trajectory(plant, refs, 60)
    events_a = plant.events
    plant.restore_state(s)
    np.testing.assert_array_equal(plant.skeleton.getPositions(), q)
    b = _trajectory(plant, refs, 60)
    assert np.array_equal(a, b), "replay after restore_state must be bit-identical"
    assert plant.events == events_a


def test_runs_are_deterministic():
    def run() -> np.ndarray:
        plant = HRP4Plant()
        refs = TaskReferences.standing(plant.measure())
        plant.apply_push((30.0, 20.0, 0.0), 0.05)
        return _trajectory(plant, refs, 40)

    assert np.array_equal(run(), run())


# --------------------------------------------------------------------------- references
def test_bad_references_are_rejected_before_dart():
    plant = HRP4Plant()
    good = TaskReferences.standing(plant.measure())
    t0 = plant.time
    q0 = plant.skeleton.getPositions().copy()
    with pytest.raises(ValueError, match="com_pos"):
        TaskReferences(**{**good.__dict__, "com_pos": [0.0, math.nan, 0.7]})
    bad = refs_with(good)
    bad.lfoot_pos = np.array([0.0, math.inf, 0.0])  # mutated after construction
    with pytest.raises(ValueError, match="lfoot_pos"):
        plant.step(bad)
    with pytest.raises(ValueError, match="max_reference_offset"):
        plant.step(refs_with(good, com_pos=[100.0, 0.0, 0.7]))
    with pytest.raises(ValueError, match="max_reference_velocity"):
        plant.step(refs_with(good, rfoot_vel=[0.0, 0.0, 1e3]))
    with pytest.raises(ValueError, match="max_reference_acceleration"):
        plant.step(refs_with(good, com_acc=[1e4, 0.0, 0.0]))
    with pytest.raises(ValueError, match="yaw"):
        plant.step(refs_with(good, torso_yaw=1e9))
    with pytest.raises(ValueError, match="shape"):
        TaskReferences(**{**good.__dict__, "com_vel": [0.0, 0.0]})
    with pytest.raises(ValueError):
        plant.step("not references")  # type: ignore[arg-type]
    assert plant.time == t0
    np.testing.assert_array_equal(plant.skeleton.getPositions(), q0)


def test_config_validation():
    with pytest.raises(ValueError, match="multiple"):
        PlantConfig(control_period=0.01, internal_dt=0.003)
    with pytest.raises(ValueError, match="fall_tilt_deg"):
        PlantConfig(fall_tilt_deg=-1.0)
    for bad in (-1e-6, 0.0201, math.nan, True):
        with pytest.raises(ValueError, match="touchdown_press"):
            PlantConfig(touchdown_press=bad)
    assert PlantConfig(touchdown_press=0.0).touchdown_press == 0.0 and PlantConfig(touchdown_press=0.02)
    with pytest.raises(ValueError, match="k_com"):
        WBCGains(k_com=math.nan)
    with pytest.raises(ValueError, match="urdf_path"):
        HRP4Plant(PlantConfig(urdf_path="/no/such/robot.urdf"))
    with pytest.raises(ValueError, match="no joint"):
        HRP4Plant(PlantConfig(initial_pose_deg={"NO_SUCH_JOINT": 3.0}))


def test_so3_log_roundtrip():
    for yaw in (0.0, 0.3, -2.0, 3.1):
        np.testing.assert_allclose(so3_log(rotz(yaw)), [0.0, 0.0, yaw], atol=1e-9)


# --------------------------------------------------------------------------- stepping, events
def test_scripted_step_moves_the_foot():
    plant = HRP4Plant()
    m0 = plant.measure()
    ms = scripted_step(plant, dx=0.1)
    m = ms[-1]
    assert not plant.fallen
    assert any(not x.contact_right and x.contact_left for x in ms), "single support expected"
    np.testing.assert_allclose(m.rfoot_pos, m0.rfoot_pos + [0.1, 0.0, 0.0], atol=0.005)
    np.testing.assert_allclose(m.lfoot_pos, m0.lfoot_pos, atol=0.002)
    assert m.contact_left and m.contact_right
    # the ZMP stays where it was when the right foot lifted off (no jump to the origin)
    assert all(np.linalg.norm(x.zmp) > 0.02 for x in ms if x.contact_left and not x.contact_right)


def _single_support_push_tilt(ankle_torque_limit: bool, force) -> tuple[float, float, bool, bool]:
    """CoM over the left foot, right foot lifted 3 cm, push on the torso; (max left sole tilt
    [deg], max horizontal CoM displacement [m], single support kept, fallen) over 0.3 s."""
    plant = HRP4Plant(PlantConfig(controller="velocity", ankle_torque_limit=ankle_torque_limit))
    m0 = plant.measure()
    c0 = m0.com_pos.copy()
    cl = np.array([m0.lfoot_pos[0], m0.lfoot_pos[1] - 0.01, c0[2]])
    r0 = m0.rfoot_pos.copy()
    z = np.zeros(3)

    def refs(c, cv, ca, rf, rv):
        return TaskReferences(com_pos=c, com_vel=cv, com_acc=ca, lfoot_pos=m0.lfoot_pos, lfoot_vel=z, lfoot_yaw=0.0,
                              rfoot_pos=rf, rfoot_vel=rv, rfoot_yaw=0.0, torso_yaw=0.0)  # fmt: skip

    for i in range(150):
        s, ds, dds = min_jerk((i + 1) / 150)
        plant.step(refs(c0 + (cl - c0) * s, (cl - c0) * ds / 1.5, (cl - c0) * dds / 1.5**2, r0, z))
    for i in range(50):
        s, ds, _ = min_jerk((i + 1) / 50)
        plant.step(refs(cl, z, z, r0 + [0.0, 0.0, 0.03 * s], [0.0, 0.0, 0.03 * ds / 0.5]))
    m = plant.measure()
    assert m.contact_left and not m.contact_right
    c1 = m.com_pos.copy()
    plant.apply_push(force, 0.1)
    hold = refs(cl, z, z, r0 + [0.0, 0.0, 0.03], z)
    tilt, moved, single = 0.0, 0.0, True
    for _ in range(30):
        m = plant.step(hold)
        R = plant.skeleton.getBodyNode("l_sole").getWorldTransform().rotation()
        tilt = max(tilt, math.degrees(math.acos(min(1.0, float(R[2, 2])))))
        moved = max(moved, float(np.linalg.norm(m.com_pos[:2] - c1[:2])))
        single &= m.contact_left and not m.contact_right
    return tilt, moved, single, plant.fallen


def test_stance_sole_stays_flat_under_push_with_ankle_torque_limits():
    """Half the paper's push in single support: with unlimited ankle torque the whole robot
    pivots on the stance sole's edge (the sole tilts by degrees); with the CoP-based ankle
    torque limits (the default) the ankle yields, the sole stays flat and the CoM moves."""
    push = (50.0, 67.5, 0.0)
    tilt_rigid, _, _, _ = _single_support_push_tilt(False, push)
    tilt, moved, single, fallen = _single_support_push_tilt(True, push)
    assert tilt_rigid > 2.0, "the unlimited-torque plant should tip the stance sole"
    assert tilt < 1.0, f"stance sole tilted {tilt:.2f} deg"
    assert moved > 0.005, "the push should move the CoM"
    assert single and not fallen


def test_ankle_torque_limit_config():
    assert PlantConfig().ankle_torque_limit
    for bad in (0.0, 1.5, -0.1, True):
        with pytest.raises(ValueError, match="ankle_cop_margin"):
            PlantConfig(ankle_cop_margin=bad)
    with pytest.raises(ValueError, match="ankle_torque_limit"):
        PlantConfig(ankle_torque_limit=1)
    plant = HRP4Plant(PlantConfig(controller="velocity", ankle_torque_limit=False))
    assert plant.skeleton.getJoint("L_ANKLE_P").getActuatorType() == dart.dynamics.ActuatorType.VELOCITY
    velocity = HRP4Plant(PlantConfig(controller="velocity"))
    assert velocity.skeleton.getJoint("L_ANKLE_P").getActuatorType() == dart.dynamics.ActuatorType.SERVO
    assert HRP4Plant().skeleton.getJoint("L_ANKLE_P").getActuatorType() == dart.dynamics.ActuatorType.FORCE


def test_obstacle_contact_event():
    plant0 = HRP4Plant()
    target = plant0.measure().rfoot_pos + np.array([0.1, 0.0, 0.0])
    plant = HRP4Plant(obstacles=[((target[0] + 0.05, target[1]), PAPER_OBSTACLE_SIZE)])
    scripted_step(plant, dx=0.1, lift=0.03, stop_on="obstacle_contact")
    ev = [e for e in plant.events if e.kind == "obstacle_contact"]
    assert ev, f"expected an obstacle contact, events: {plant.events}"
    assert ev[0].detail.startswith("right")
    assert abs(ev[0].position[0] - (target[0] + 0.05)) < 0.03


def test_sole_sole_contact_event():
    plant = HRP4Plant()
    m0 = plant.measure()
    # swing the right foot towards the left one until the sole boxes touch
    ms = scripted_step(plant, dx=0.0, dy=m0.lfoot_pos[1] - m0.rfoot_pos[1] - 0.1, lift=0.02)
    ev = [e for e in plant.events if e.kind == "sole_sole_contact"]
    assert ev, f"expected a sole-sole contact, events: {plant.events}"
    assert ev[0].time > 1.5
    assert len(ev) == 1, "one contact episode"
    assert not plant.fallen and len(ms) == 400


# --------------------------------------------------------------------------- walking with ismpc_core
def test_walks_10s_on_ismpc_references():
    """Closed loop: the IS-MPC gets the measured CoM position / velocity every 10 ms.

    ``zmp=None``: the MPC uses its own predicted ZMP (see the report / module notes:
    the measured multi-body ZMP differs from the LIP one by a few cm).
    """
    ismpc = pytest.importorskip("ismpc_core")
    plant = HRP4Plant()
    m = plant.measure()
    params = ismpc.ISMPCParams(com_height=float(m.com_pos[2]))
    plan = ismpc.FootstepPlan.from_walk(
        params, stride_x=0.2, stride_y=0.0, n_steps=12, first_swing="right",
        left_foot=tuple(m.lfoot_pos[:2]), right_foot=tuple(m.rfoot_pos[:2]),
    )  # fmt: skip
    mpc = ismpc.ISMPC(params, plan)
    com_err = 0.0
    single_support = 0
    for _ in range(1000):
        out = mpc.step(m.com_pos, m.com_vel, None)
        refs = TaskReferences.from_mpc_output(out)
        m = plant.step(refs)
        assert not plant.fallen, f"fell at t = {m.time:.2f} s: {plant.events}"
        com_err = max(com_err, float(np.linalg.norm(m.com_pos - refs.com_pos)))
        single_support += m.contact_left != m.contact_right
    print(f"walk: x = {m.com_pos[0]:.3f} m, max CoM tracking error {com_err * 1e3:.2f} mm")
    assert m.time == pytest.approx(10.0)
    assert m.com_pos[0] > 1.2, "the robot should have walked forward"
    assert com_err < 0.005
    assert single_support > 300
    assert not [e for e in plant.events if e.kind == "sole_sole_contact"]


# --------------------------------------------------------------------------- torque controller (cosim.id_wbc)
def _torque_plant(**kw) -> HRP4Plant:
    return HRP4Plant(PlantConfig(controller="torque", **kw))


def test_torque_config():
    assert PlantConfig().controller == "torque"
    assert PlantConfig().internal_dt == 0.005
    assert PlantConfig(controller="torque").internal_dt == 0.005
    assert PlantConfig(controller="torque", internal_dt=0.002).steps_per_period == 5
    with pytest.raises(ValueError, match="controller"):
        PlantConfig(controller="Torque")
    with pytest.raises(ValueError, match="qp_every"):
        IDGains(qp_every=0)
    with pytest.raises(ValueError, match="cop_margin"):
        IDGains(cop_margin=1.5)
    with pytest.raises(ValueError, match="id_gains"):
        PlantConfig(controller="torque", id_gains=WBCGains())
    plant = _torque_plant()
    joints = [plant.skeleton.getJoint(i) for i in range(1, plant.skeleton.getNumJoints())]
    assert {j.getActuatorType() for j in joints if j.getNumDofs()} == {dart.dynamics.ActuatorType.FORCE}


def test_centroidal_momentum_matrix_matches_body_sum():
    """A_L qd (from the mass matrix) = sum_i I_i w_i + m_i (c_i - c) x v_i, at a random state."""
    plant = _torque_plant()
    skel = plant.skeleton
    rng = np.random.default_rng(1)
    skel.setPositions(skel.getPositions() + 0.2 * rng.standard_normal(skel.getNumDofs()))
    skel.setVelocities(rng.standard_normal(skel.getNumDofs()))
    c = skel.getCOM()
    L = np.zeros(3)
    for i in range(skel.getNumBodyNodes()):
        bn = skel.getBodyNode(i)
        R = bn.getWorldTransform().rotation()
        L += R @ bn.getInertia().getMoment() @ R.T @ bn.getAngularVelocity()
        L += bn.getMass() * np.cross(bn.getCOM() - c, bn.getCOMLinearVelocity())
    np.testing.assert_allclose(plant.controller.whole_body.angular_momentum(), L, atol=1e-9)
    # the fast path (world-twist free joint, checked at construction) and the general form agree
    idc = plant.controller.whole_body
    assert idc._world_twist
    args = (skel.getMassMatrix(), skel.getVelocities(), c, skel.getRootBodyNode().getWorldTransform())
    np.testing.assert_allclose(idc._angular_momentum_general(*args), L, atol=1e-9)
    np.testing.assert_allclose(idc._angular_momentum(*args), idc._angular_momentum_general(*args), atol=1e-12)
    np.testing.assert_allclose(idc.centroidal_momentum_matrix() @ skel.getVelocities(), L, atol=1e-9)


def test_cheaper_dart_overloads_give_the_same_numbers():
    """The controllers use Frame.getTransform() for world transforms and the Jacobian overloads
    without a (zero) offset argument (cheaper bindings): the same numbers."""
    plant = _torque_plant()
    skel = plant.skeleton
    rng = np.random.default_rng(3)
    skel.setPositions(skel.getPositions() + 0.2 * rng.standard_normal(skel.getNumDofs()))
    skel.setVelocities(rng.standard_normal(skel.getNumDofs()))
    world, zero = dart.dynamics.Frame.World(), np.zeros(3)
    for i in range(skel.getNumBodyNodes()):
        bn = skel.getBodyNode(i)
        np.testing.assert_array_equal(bn.getTransform().matrix(), bn.getWorldTransform().matrix())
    for sole in (plant.hrp4.lsole, plant.hrp4.rsole):
        np.testing.assert_array_equal(skel.getWorldJacobian(sole), skel.getWorldJacobian(sole, zero))
        np.testing.assert_array_equal(
            skel.getJacobianClassicDeriv(sole, world), skel.getJacobianClassicDeriv(sole, zero, world)
        )


def test_world_twist_check_rejects_other_conventions():
    """The fast angular momentum is used only for a free joint whose J_rel is blockdiag(R^T, R^T)."""
    from cosim.centroidal import root_velocities_are_world_twist

    plant = _torque_plant()
    root = plant.skeleton.getRootJoint()
    assert root_velocities_are_world_twist(root)
    assert not root_velocities_are_world_twist(plant.skeleton.getJoint(1))  # a revolute joint
    # a child transform that is not the identity: J_rel is then no longer blockdiag(R^T, R^T)
    T = dart.math.Isometry3()
    T.set_translation(np.array([0.1, 0.0, 0.0]))
    T0 = root.getTransformFromChildBodyNode()
    root.setTransformFromChildBodyNode(T)
    try:
        assert not root_velocities_are_world_twist(root)
    finally:
        root.setTransformFromChildBodyNode(T0)
    assert root_velocities_are_world_twist(root)


def test_torque_stands_still_zmp_under_com():
    plant = _torque_plant()
    m0 = plant.measure()
    refs = TaskReferences.standing(m0)
    for _ in range(100):
        m = plant.step(refs)
        assert plant.controller.last_solution.exitflag in (1, 2)
    assert not plant.fallen and plant.events == []
    assert np.linalg.norm(m.com_pos - m0.com_pos) < 1e-4
    assert np.linalg.norm(m.com_vel) < 1e-4
    assert np.linalg.norm(m.zmp - m.com_pos[:2]) < 0.002
    assert m.contact_left and m.contact_right
    assert plant.ground_reaction_force[2] == pytest.approx(plant.mass * G, rel=0.01)
    assert plant.controller.last_solution.forces.shape == (8, 3)


def test_torque_contact_forces_in_friction_pyramid():
    """A lateral push on a robot with little friction: the QP's forces stay in the pyramid."""
    mu = 0.4
    plant = _torque_plant(friction=mu)
    refs = TaskReferences.standing(plant.measure())
    plant.step(refs)
    plant.apply_push((0.0, 80.0, 0.0), 0.1, body="torso")
    worst = -math.inf
    tangential = 0.0
    for _ in range(60):
        plant.step(refs)
        f = plant.controller.last_solution.forces
        assert np.all(f[:, 2] >= -1e-6)
        worst = max(worst, float(np.max(np.abs(f[:, :2]) - mu * f[:, 2:3])))
        tangential = max(tangential, float(np.max(np.abs(f[:, :2]) / np.maximum(f[:, 2:3], 1e-9))))
    print(f"friction: max |f_t| - mu f_z = {worst:.2e} N, max |f_t| / f_z = {tangential:.3f} (mu = {mu})")
    assert worst < 1e-6
    assert tangential > 0.05  # the push does load the friction
    assert not plant.fallen


def test_torque_push_changes_momentum_by_impulse():
    """Under torque control, m dv = push impulse + contact impulse + m g t, and the robot recovers."""
    plant = _torque_plant()
    refs = TaskReferences.standing(plant.measure())
    for _ in range(20):
        plant.step(refs)
    F = np.array([40.0, 60.0, 0.0])
    duration = 0.05
    T = plant.config.control_period
    v0 = plant.measure().com_vel.copy()
    plant.apply_push(F, duration, body="torso")
    contact_impulse = np.zeros(3)
    n = 10
    for _ in range(n):
        plant.step(refs)
        contact_impulse += plant.ground_reaction_force * T
    M = plant.mass
    push_impulse = M * (plant.measure().com_vel - v0) - contact_impulse - M * np.array([0, 0, -G]) * n * T
    ratio = float(push_impulse @ F / (F @ F * duration))
    print(f"torque push: impulse ratio {ratio:.5f}")
    assert ratio == pytest.approx(1.0, abs=0.02)
    assert np.linalg.norm(np.cross(push_impulse, F)) / (F @ F * duration) < 0.02
    for _ in range(150):
        m = plant.step(refs)
    assert not plant.fallen
    assert np.linalg.norm(m.com_vel) < 0.02


def test_torque_save_restore_bit_identical():
    plant = _torque_plant()
    refs = TaskReferences.standing(plant.measure())
    plant.step(refs)
    plant.apply_push((30.0, -40.0, 0.0), 0.1)
    plant.step(refs)
    s = plant.save_state()
    assert len(s.controller.memory) == 11  # feet velocities (6), yaws (3), the feet landing flags (2)
    a = _trajectory(plant, refs, 30)
    plant.restore_state(s)
    b = _trajectory(plant, refs, 30)
    assert np.array_equal(a, b)


def test_torque_control_disabled_holds_posture():
    plant = _torque_plant(control_enabled=False)
    refs = TaskReferences.standing(plant.measure())
    q0 = plant.skeleton.getPositions()[6:].copy()
    for _ in range(20):
        plant.step(refs)
    assert np.max(np.abs(plant.skeleton.getPositions()[6:] - q0)) < 1e-6


def _reach_above(plant: HRP4Plant, dz: float, periods: int) -> float:
    """Ask for the CoM dz [m] above the standing pose (beyond the legs' reach); return the largest
    joint-limit excess seen [rad] (the run stops early if DART diverges)."""
    import dataclasses

    refs = TaskReferences.standing(plant.measure())
    refs = dataclasses.replace(refs, com_pos=refs.com_pos + np.array([0.0, 0.0, dz]))
    worst = 0.0
    for _ in range(periods):
        try:
            plant.step(refs)
        except (RuntimeError, ValueError):  # DART diverged, or the robot tumbled away from the references
            break
        worst = max(worst, plant.joint_limit_violation()[0])
    return worst


def test_torque_controller_keeps_the_joints_within_their_limits():
    """A CoM reference 0.12 m above the knees-bent pose asks for straighter-than-straight knees
    (URDF knee limit 0.012 rad): with the QP's joint-limit bounds the knees stop at the limit (up to
    the bounds' small overshoot) and the robot stays up; without them they hyperextend."""
    plant = _torque_plant()
    worst = _reach_above(plant, 0.12, 150)
    print(f"joint limits enforced: max excess {worst:.4f} rad")
    assert worst < 0.03
    assert not plant.fallen and plant.controller.last_solution.joint_limits
    assert plant.measure().com_pos[2] > plant.initial_measurement.com_pos[2] + 0.08  # it did rise
    free = _torque_plant(id_gains=IDGains(joint_limit_horizon=0.0))
    assert _reach_above(free, 0.12, 150) > 0.1


def test_velocity_controller_keeps_the_joints_within_their_limits():
    """The same reach with the velocity-level controller: its clipped commands stop the knees at
    their limit (the velocity servo lands within a few mrad of it)."""
    plant = HRP4Plant(PlantConfig(controller="velocity"))
    worst = _reach_above(plant, 0.12, 150)
    print(f"velocity controller: max excess {worst:.4f} rad")
    assert worst < 0.01
    assert not plant.fallen
    assert plant.measure().com_pos[2] > plant.initial_measurement.com_pos[2] + 0.05


def _lift_hold_lower_refs(m0: Measurement, T: float) -> list[TaskReferences]:
    """CoM over the left foot (1.5 s), right foot up 3 cm (0.5 s), held up at rest (0.3 s), down (0.5 s), rest."""
    base = TaskReferences.standing(m0)
    c0 = m0.com_pos.copy()
    c_left = np.array([m0.lfoot_pos[0], m0.lfoot_pos[1] - 0.01, c0[2]])
    # lowered 3 mm below the ground, so that it lands rather than hovering just above it
    r0, up, down = m0.rfoot_pos.copy(), np.array([0.0, 0.0, 0.03]), np.array([0.0, 0.0, -0.033])
    out = []
    for name, dur in (("shift", 1.5), ("lift", 0.5), ("hold", 0.3), ("lower", 0.5), ("rest", 0.2)):
        for i in range(int(round(dur / T))):
            s, ds, dds = min_jerk((i + 1) * T / dur)
            c, cv, ca, rf, rv = c_left, np.zeros(3), np.zeros(3), r0 + up + down, np.zeros(3)
            if name == "shift":
                c, cv, ca, rf = c0 + (c_left - c0) * s, (c_left - c0) * ds / dur, (c_left - c0) * dds / dur**2, r0
            elif name == "lift":
                rf, rv = r0 + up * s, up * ds / dur
            elif name == "hold":
                rf = r0 + up
            elif name == "lower":
                rf, rv = r0 + up + down * s, down * ds / dur
            out.append(refs_with(base, com_pos=c, com_vel=cv, com_acc=ca, rfoot_pos=rf, rfoot_vel=rv))
    return out


def test_torque_restore_in_single_support_after_push_replays_bit_identically():
    """The plant's state is its parts' states, the stance-foot choice included: saved in single support
    with the swing foot held at rest in the air and a push under way, N periods across the touch-down,
    restored, the same N periods give bit-identical measurements.  (The QP's contacts are the feet at
    rest that touched in the last DART step: a restore that kept the touch-down's contacts would make
    the lifted foot a support in the first QP.)"""
    plant = _torque_plant()
    refs = _lift_hold_lower_refs(plant.measure(), plant.config.control_period)
    hold_start, n_hold = 200, 30
    for r in refs[: hold_start + 10]:
        plant.step(r)
    plant.apply_push((15.0, 10.0, 0.0), 0.1)
    for r in refs[hold_start + 10 : hold_start + n_hold // 2]:
        plant.step(r)
    s = plant.save_state()
    assert s.sensing.touching == (True, False), "saved in single support"
    assert s.world.pushes, "with the push still under way"
    tail = refs[hold_start + n_hold // 2 :]
    a = _trajectory_of(plant, tail)
    assert plant.sensing.touching == (True, True), "the run crosses the touch-down"
    assert not plant.fallen
    plant.restore_state(s)
    assert plant.save_state().controller == s.controller, "the controller's memory (landing flags included) restored"
    assert s.controller.memory[9:11] == (0.0, 1.0), "saved with the right foot swung and not landed"
    b = _trajectory_of(plant, tail)
    assert np.array_equal(a, b), "replay after restore_state must be bit-identical"


def _trajectory_of(plant: HRP4Plant, refs: list[TaskReferences]) -> np.ndarray:
    rows = []
    for r in refs:
        m = plant.step(r)
        rows.append(np.r_[m.time, m.com_pos, m.com_vel, m.zmp, m.lfoot_pos, m.rfoot_pos, m.base_pos, m.base_rpy,
                          m.contact_left, m.contact_right])
    return np.array(rows)
