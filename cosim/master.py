"""The co-simulation master: the gait-generator FMU (fmpy) against the DART HRP-4 plant.

Every ``sampling_time`` (the FMU's communication step, 0.01 s):

1. pushes that start now are handed to the plant;
2. the plant's measurement at ``t_k`` goes to the FMU inputs (``com_*``,
   ``zmp_*``), with the detected obstacles (``obstacleN_*``);
3. ``doStep(t_k, h)``: the FMU returns the references for ``t_k + h``;
4. the plant advances one period tracking them (whole-body control + DART).

Signals are exchanged by the FMU's variable names, read from its model description
(docs/fmu.md).

ZMP feedback (``zmp_feedback``): the measured CoM position and velocity always
close the loop (the DCM, hence every feasibility check, comes from the
plant). The ZMP input can be the plant's measurement (``"measured"``), or the
generator's own previous ZMP reference (``"reference"``, the default). The
HRP-4's measured ZMP (from contact forces) departs from the generator's
reference by 2-3 cm rms with spikes of over 10 cm at contact changes with the
velocity plant, and by 6 cm rms with the torque plant (its CoP departs from
the LIP's ZMP by the angular-momentum rate its QP lets the body take), while the
moving ZMP box is only +-4 cm: fed back as the initial ZMP of the horizon it
drives the QP out of its feasibility region within seconds of walking (a
plain walk falls at 2.4 s with the torque plant), so the default keeps it out
of the loop (the measured ZMP is still logged and plotted).

CoM feedback gain (``com_feedback_gain``, default 1 = the measured CoM
position and velocity): with ``g < 1`` the generator gets
``ref + g (measured - ref)`` (its own previous reference corrected by a
fraction of the tracking error), so the stiff whole-body controller keeps
resisting a push instead of following it. Measured with the velocity plant on
push_recovery with the paper's push scaled by s: g = 1 survives s = 0.5 and
falls from 0.6; g = 0.2 survives s = 0.8 and falls from 0.85, in both modes.

Separate pieces, as in fmpy's own master: the scenario resolved once for the robot
(:func:`cosim.resolve.resolve`), the loop's :class:`LoopSettings`, the stepping loop
(:func:`run_cosim`, which only exchanges signals) and the observers that record the run
(:mod:`cosim.observers`: the log, the touch-downs, the joint limits, and any the caller adds).
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

from ismpc_core import FootstepPlan, ISMPCParams

from .fmu_host import FMUComponent, FMUParameterError, ensure_fmu
from .id_wbc import IDGains
from .observers import Footstep, FootstepLog, JointLimitMonitor, Observer, Recorder
from .plant import HRP4Plant, Measurement, PlantConfig, PlantEvent, TaskReferences
from .resolve import ObstacleSpec, ResolvedScenario, resolve
from .scenario import Scenario

#: builds the plant of a run: ``(config, obstacles) -> plant`` with HRP4Plant's public API
PlantFactory = Callable[[PlantConfig, Sequence[ObstacleSpec]], Any]


class CosimError(RuntimeError):
    """The run could not go on for a reason the user can fix; the message says which."""


@dataclass
class CosimRun:
    """Everything a run produced (plots and the summary are computed from it)."""

    scenario: Scenario
    mode: str
    params: ISMPCParams
    plan: FootstepPlan
    obstacles: list[ObstacleSpec]
    log: Recorder
    events: list[PlantEvent]
    footsteps: list[Footstep]
    completed: bool
    fell: bool
    fall_time: float | None
    wall_s: float  # wall time of the stepping loop [s]
    setup_s: float  # building the plant, loading and initialising the FMU [s]
    fmu_s: float  # wall time inside doStep [s]
    plant_s: float  # wall time inside the plant [s]
    fmu_path: Path
    extra: dict[str, Any] = field(default_factory=dict)
    resolved: ResolvedScenario | None = None


@dataclass(frozen=True)
class LoopSettings:
    """How the loop runs: its length and step, the feedback it gives the FMU, when it stops."""

    duration_s: float  # simulated time [s]
    sampling_time_s: float  # the FMU's communication step = one MPC sample [s]
    zmp_feedback: str = "reference"  # "reference" (the previous ZMP reference) or "measured"
    com_feedback_gain: float = 1.0  # g in ref + g (measured - ref) for the CoM position and velocity
    stop_on_fall: bool = True
    fall_grace_s: float = 0.5  # simulated time after a fall before stopping [s]

    def __post_init__(self) -> None:
        if self.zmp_feedback not in ("reference", "measured"):
            raise ValueError(f"zmp_feedback: must be 'reference' or 'measured', got {self.zmp_feedback!r}")

    @property
    def samples(self) -> int:
        return int(round(self.duration_s / self.sampling_time_s))


def plant_config_of(settings: dict[str, Any]) -> PlantConfig:
    """PlantConfig from a scenario's ``[plant]`` table (``qp_every`` goes into the torque gains)."""
    kw = dict(settings)
    if "qp_every" in kw:
        kw["id_gains"] = IDGains(qp_every=int(kw.pop("qp_every")))
    return PlantConfig(**kw)


def measurement_inputs(m: Measurement) -> dict[str, float]:
    # tolist: the same values as Python floats, cheaper than indexing the arrays element by element
    cx, cy, cz = m.com_pos.tolist()
    vx, vy, vz = m.com_vel.tolist()
    zx, zy = m.zmp.tolist()
    return {
        "com_x": cx, "com_y": cy, "com_z": cz,
        "com_vx": vx, "com_vy": vy, "com_vz": vz,
        "zmp_x": zx, "zmp_y": zy,
    }  # fmt: skip


def feedback(m: Measurement, prev: dict[str, float] | None, settings: LoopSettings) -> dict[str, float]:
    """The FMU's measured-state inputs of a sample: the plant's measurement, with the ZMP and the
    CoM shaped as ``settings`` say (see the module docstring) once there is a previous sample."""
    inputs = measurement_inputs(m)
    if prev is None:
        return inputs
    if settings.zmp_feedback == "reference":
        inputs["zmp_x"], inputs["zmp_y"] = prev["zmp_ref_x"], prev["zmp_ref_y"]
    g = settings.com_feedback_gain
    if g != 1.0:
        for a in ("x", "y", "vx", "vy"):
            inputs[f"com_{a}"] = prev[f"com_ref_{a}"] + g * (inputs[f"com_{a}"] - prev[f"com_ref_{a}"])
    return inputs


def obstacle_inputs(obstacles: Sequence[ObstacleSpec], n_inputs: int) -> dict[str, Any]:
    """The FMU's ``obstacleN_*`` inputs for the boxes (N = 1 .. ``n_inputs``; the rest inactive)."""
    if len(obstacles) > n_inputs:
        raise ValueError(f"at most {n_inputs} obstacles (the FMU's inputs), got {len(obstacles)}")
    vals: dict[str, Any] = {}
    for i in range(n_inputs):
        n = i + 1
        if i < len(obstacles):
            (cx, cy), (sx, sy, _) = obstacles[i]
            vals.update({f"obstacle{n}_active": True, f"obstacle{n}_x": cx, f"obstacle{n}_y": cy,
                         f"obstacle{n}_size_x": sx, f"obstacle{n}_size_y": sy})
        else:
            vals[f"obstacle{n}_active"] = False
    return vals


#: the crossing swing the DART HRP-4 is driven with unless a scenario's [params] sets
#: ``crossing_swing``: "tangent", the shortest route around the stance sole that keeps the soles
#: apart (ismpc_core.swing.crossing_route; the route a shortened step already takes). Measured on
#: push_recovery (tools/fidelity_probe.py, DART torque plant), tangent vs the library's "around":
#: nonconvex completes 0.78x and 0.80x with every QP optimal with both, with half the fidelity
#: metric (max per-single-support |dcm_err| sum 20 / 32 mm vs 50 / 57 mm), and falls from 0.85x
#: with both (7.70 s vs 6.64 s at 0.85x); standard completes 0.78-0.87x on fallback QPs (79-429
#: fallback samples) where around completes 0.78x only (778) and falls from 0.80x. "direct"
#: (straight over the stance sole's footprint) is executable in DART only because DART does not
#: collide the robot with itself: a real HRP-4's legs would collide, so it is an option to compare
#: with (README: Results), never the default.
DART_CROSSING_SWING = "tangent"
#: the swing acceleration limit [m/s^2] the DART HRP-4 is driven with unless a scenario's [params]
#: set ``swing_max_accel`` (the library's 0 = the paper's quintic, unlimited): the swing leg's
#: acceleration shifts the stance CoP by about 9 mm per m/s^2 (issue #17), and the tangent route's
#: quintics to rest at the corner peaked at 24 / 38 m/s^2 on the 0.87x crossing step. Measured on
#: push_recovery nonconvex (tools/fidelity_probe.py, torque plant; fallback samples, per-single-
#: support dcm_err max): 0.87x without a limit falls (5.69 s, 118, 237 mm); A = 10 / 12 / 14 / 16
#: / 20 m/s^2: completes (85, 17 mm) / completes (14, 21 mm) / completes (5, 20 mm) / completes
#: (0, 27 mm) / falls (6.29 s); 0.80x: 0 fallback samples from A = 12 on (A = 10: 2), max 9-15 mm
#: (31.6 mm without). 16 is the smallest limit with every QP optimal at 0.87x (the reach model cuts
#: the crossing footstep less than at 10-14); the ideal LIP with it keeps 0.87x (cosim.lip_run).
DART_SWING_MAX_ACCEL = 16.0


#: the FMU outputs of the plant's 3-vector references: CoM position, velocity, acceleration, then
#: left and right foot position and velocity
_REFERENCE_KEYS = tuple(tuple(f"{p}_{a}" for a in axes) for p, axes in (
    ("com_ref", "xyz"), ("com_ref", ("vx", "vy", "vz")), ("com_ref", ("ax", "ay", "az")),
    ("lfoot_ref", "xyz"), ("lfoot_ref", ("vx", "vy", "vz")), ("rfoot_ref", "xyz"), ("rfoot_ref", ("vx", "vy", "vz"))))


def references(out: dict[str, float], eta: float = 0.0) -> TaskReferences:
    """Plant references from the FMU outputs (torso yaw: mean of the feet yaws); with the LIP's
    ``eta`` [1/s], the CoM jerk over the period, eta^2 (com_ref_v - zmp_ref_v) (the ZMP velocity
    is the generator's input, constant over the period: issue #17), else 0."""
    v = [[out[k] for k in keys] for keys in _REFERENCE_KEYS]  # the names built once (module level)
    ly, ry = out["lfoot_ref_yaw"], out["rfoot_ref_yaw"]
    return TaskReferences(
        com_pos=v[0], com_vel=v[1], com_acc=v[2],
        lfoot_pos=v[3], lfoot_vel=v[4], lfoot_yaw=ly,
        rfoot_pos=v[5], rfoot_vel=v[6], rfoot_yaw=ry,
        torso_yaw=0.5 * (ly + ry),
        com_jerk=[eta * eta * (out["com_ref_vx"] - out["zmp_ref_vx"]),
                  eta * eta * (out["com_ref_vy"] - out["zmp_ref_vy"]), 0.0],
    )  # fmt: skip


def run_cosim(
    scenario: Scenario,
    mode: str | None = None,
    fmu_path: str | Path | None = None,
    plant_config: PlantConfig | None = None,
    progress: Callable[[float, float], None] | None = None,
    stop_on_fall: bool = True,
    fall_grace_s: float = 0.5,
    zmp_feedback: str = "reference",
    com_feedback_gain: float = 1.0,
    plant_factory: PlantFactory | None = None,
    observers: Sequence[Observer] = (),
) -> CosimRun:
    """Co-simulate ``scenario`` (``mode`` overrides the scenario's) and return the run.

    ``progress(t, duration)`` is called every sample. After a fall the run goes on for
    ``fall_grace_s`` (to show it) and stops if ``stop_on_fall``. ``plant_factory(config,
    obstacles)`` builds the plant (default: :class:`HRP4Plant`); ``observers`` get
    ``step_finished(t, plant, measurement, outputs)`` every sample after the built-in ones (one
    that returns True ends the run after that sample: the run is then not ``completed``), and
    ``finished(run)`` at the end if they have it (:mod:`cosim.observers`).
    """
    if zmp_feedback not in ("reference", "measured"):
        raise ValueError(f"zmp_feedback: must be 'reference' or 'measured', got {zmp_feedback!r}")
    sc = scenario.with_mode(mode)
    if plant_factory is None and "crossing_swing" not in sc.params:  # the route the DART plant follows
        sc = sc.with_settings(params={"crossing_swing": DART_CROSSING_SWING})  # (another plant: the library's)
    if plant_factory is None and "swing_max_accel" not in sc.params:  # the swing the DART plant can absorb
        sc = sc.with_settings(params={"swing_max_accel": DART_SWING_MAX_ACCEL})
    make_plant = plant_factory if plant_factory is not None else HRP4Plant
    fmu_file = ensure_fmu(fmu_path)
    wall0 = time.perf_counter()
    if plant_config is None:
        plant_config = plant_config_of(sc.plant)
    keep = getattr(plant_config, "keep_links", None)  # (a PlantConfig; a custom plant's config may have none)
    pushed = tuple(sorted({pu.body for pu in sc.pushes} - set(keep))) if keep is not None else ()
    if pushed:  # a pushed body stays a body of its own when welded links are merged (PlantConfig.keep_links)
        plant_config = dataclasses.replace(plant_config, keep_links=plant_config.keep_links + pushed)
    plant = make_plant(plant_config, ())
    m0 = plant.measure()
    rs = resolve(sc, (tuple(m0.lfoot_pos[:2]), tuple(m0.rfoot_pos[:2])), com_height=float(m0.com_pos[2]))
    if rs.obstacles:  # the boxes' places follow the plan, which starts from the plant's feet
        plant = make_plant(plant_config, rs.obstacles)
        m0 = plant.measure()
    settings = LoopSettings(sc.duration, rs.params.sampling_time, zmp_feedback, com_feedback_gain, stop_on_fall,
                            fall_grace_s)
    with tempfile.TemporaryDirectory(prefix="ismpc_cosim_") as tmp:
        fmu = FMUComponent(fmu_file, instance_name=f"ismpc_{sc.name}_{rs.mode}")
        try:
            parameters = {**rs.fmu_parameters, "plan_file": rs.plan_file(Path(tmp))}
            unknown = sorted(set(parameters) - set(fmu.names("parameter")))
            if unknown:  # e.g. --fmu of another build: its model description is what counts
                raise FMUParameterError(f"{', '.join(unknown)}: not parameters of {fmu.path.name} (its model "
                                        f"description; documentation/index.html inside it lists them)")
            fmu.set(parameters)
            fmu.initialize(0.0)
            fmu.watch(fmu.names("output"))
            fmu.set(obstacle_inputs(rs.obstacles, fmu.obstacle_inputs))
            return _loop(rs, settings, plant, fmu, m0, progress, observers, wall0, Path(fmu_file))
        finally:
            fmu.close()


def _loop(rs: ResolvedScenario, settings: LoopSettings, plant: Any, fmu: FMUComponent, m: Measurement,
          progress: Callable[[float, float], None] | None, extra_observers: Sequence[Observer], wall0: float,
          fmu_file: Path) -> CosimRun:
    h, n = settings.sampling_time_s, settings.samples
    pushes: dict[int, list] = {}
    for pu in rs.pushes:
        pushes.setdefault(int(round(pu.time / h)), []).append(pu)
    log, steps, joints = Recorder(m, h, rs.params.eta), FootstepLog(m, h), JointLimitMonitor()
    observers = (log, steps, joints, *extra_observers)
    setup_s = time.perf_counter() - wall0
    loop0 = time.perf_counter()
    fmu_s = plant_s = 0.0
    prev: dict[str, float] | None = None
    fall_time = None
    stop_at = n
    for k in range(n):
        if k >= stop_at:
            break
        t = k * h
        for pu in pushes.get(k, ()):
            plant.apply_push(pu.force, pu.duration, pu.body)
        fmu.set(feedback(m, prev, settings))
        t0 = time.perf_counter()
        fmu.do_step(t, h)
        out = fmu.outputs()
        t1 = time.perf_counter()
        try:
            m = plant.step(references(out, rs.params.eta))
        except (RuntimeError, ValueError) as e:
            if plant.fallen:
                break  # after a fall the plant may diverge or reject references: the run ends here
            if isinstance(e, ValueError):  # a reference outside the plant's sanity limits
                raise CosimError(
                    f"t = {t:.2f} s: the plant rejected the gait generator's references ({e}); the "
                    f"scenario's [params] (e.g. swing_max_speed, step_height) ask for more than the plant "
                    f"accepts, or the limit in PlantConfig is too tight for this robot") from e
            raise
        plant_s += time.perf_counter() - t1
        fmu_s += t1 - t0
        # an observer returns True when the run has answered its question (e.g. a sweep's LIP run
        # at its first fallback sample after the push): the loop ends after this sample
        answered = [ob.step_finished(t + h, plant, m, out) is True for ob in observers]
        prev = out
        if progress is not None:
            progress(t + h, settings.duration_s)
        if any(answered):
            break
        if plant.fallen and fall_time is None:
            fall_time = next((e.time for e in plant.events if e.kind == "fall"), t + h)
            if settings.stop_on_fall:
                stop_at = min(n, k + 1 + int(round(settings.fall_grace_s / h)))
    wall = time.perf_counter() - loop0
    if fall_time is None and plant.fallen:  # the plant stopped the run (diverged) as it recorded the fall
        fall_time = next((e.time for e in plant.events if e.kind == "fall"), len(log) * h)
    fell = fall_time is not None
    run = CosimRun(rs.scenario, rs.mode, rs.params, rs.plan, list(rs.obstacles), log, list(plant.events),
                   steps.footsteps, completed=(not fell) and len(log) == n, fell=fell, fall_time=fall_time,
                   extra={"zmp_feedback": settings.zmp_feedback, "controller": plant.config.controller,
                          "mass": plant.mass, "joint_limit_violation": joints.worst},
                   wall_s=wall, setup_s=setup_s, fmu_s=fmu_s, plant_s=plant_s, fmu_path=fmu_file, resolved=rs)
    for ob in extra_observers:
        finished = getattr(ob, "finished", None)
        if finished is not None:
            finished(run)
    return run
