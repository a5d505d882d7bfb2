"""The co-simulation master: the gait-generator FMU (fmpy) against the DART HRP-4 plant.

Every ``sampling_time`` (the FMU's communication step, 0.01 s):

1. pushes that start now are handed to the plant;
2. the plant's measurement at ``t_k`` goes to the FMU inputs (``com_*``,
   ``zmp_*``), with the detected obstacles (``obstacleN_*``);
3. ``doStep(t_k, h)``: the FMU returns the references for ``t_k + h``;
4. the plant advances one period tracking them (whole-body control + DART).

Signals are exchanged by the FMU's variable names (docs/fmu.md).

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
falls from 0.6; g = 0.2 survives s = 0.8 and falls from 0.85, in both modes. Three
separate pieces, as in fmpy's own master: the scenario's inputs
(:mod:`cosim.scenario`), the :class:`Recorder`, and the stepping loop
:func:`run_cosim`.
"""

from __future__ import annotations

import json
import math
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from ismpc_core import FootstepPlan, ISMPCParams

from .fmu_host import FMUComponent, ensure_fmu
from .id_wbc import IDGains
from .plant import HRP4Plant, Measurement, PlantConfig, PlantEvent, TaskReferences
from .scenario import Scenario

#: FMU outputs the master reads every step.
OUTPUTS: tuple[str, ...] = tuple(
    [f"com_ref_{a}" for a in ("x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az")]
    + ["zmp_ref_x", "zmp_ref_y"]
    + [f"{f}foot_ref_{a}" for f in "lr" for a in ("x", "y", "z", "yaw", "vx", "vy", "vz")]
    + ["support_foot", "phase", "step_index", "next_footstep_x", "next_footstep_y", "dcm_x", "dcm_y",
       "region_count", "feasible_count", "selected_region", "selected_region_kind",
       "feas_xu_min", "feas_xu_max", "feas_yu_min", "feas_yu_max", "feas_margin", "qp_status", "solve_time",
       "fallback_qp", "zmp_box_growth_x", "zmp_box_growth_y", "used_region_kind", "touchdown_time",
       "timing_adapted"]
)
N_OBSTACLE_INPUTS = 4


class CosimError(RuntimeError):
    """The run could not go on for a reason the user can fix; the message says which."""


class Recorder:
    """Column store of the run: one row per sample, written as ``log.csv``."""

    def __init__(self) -> None:
        self.columns: dict[str, list[float]] = {}

    def add(self, row: dict[str, float]) -> None:
        for k, v in row.items():
            self.columns.setdefault(k, []).append(float(v))

    def array(self, name: str) -> np.ndarray:
        return np.asarray(self.columns.get(name, []), dtype=float)

    def __len__(self) -> int:
        return len(next(iter(self.columns.values()), []))

    def write_csv(self, path: Path) -> None:
        names = list(self.columns)
        data = np.column_stack([self.columns[n] for n in names]) if names else np.zeros((0, 0))
        np.savetxt(path, data, delimiter=",", header=",".join(names), comments="", fmt="%.9g")


@dataclass
class Footstep:
    t: float  # touch-down time [s]
    x: float  # commanded footstep [m]
    y: float
    foot: str
    region_kind: int  # code of the sub-region in the QP at touch-down (KIND_CODES; selected or fallback's)
    fallback_qp: int  # 0 the paper's QP gave it, 1 / 2 a fallback QP (sole / relaxed, docs/fmu.md)
    measured: tuple[float, float]  # where the plant's sole actually is [m]
    adapted: bool = False  # its single support was shortened by the step-timing adaptation


@dataclass
class CosimRun:
    """Everything a run produced (plots and the summary are computed from it)."""

    scenario: Scenario
    mode: str
    params: ISMPCParams
    plan: FootstepPlan
    obstacles: list[tuple[tuple[float, float], tuple[float, float, float]]]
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


def plant_config_of(settings: dict[str, Any]) -> PlantConfig:
    """PlantConfig from a scenario's ``[plant]`` table (``qp_every`` goes into the torque gains)."""
    kw = dict(settings)
    if "qp_every" in kw:
        kw["id_gains"] = IDGains(qp_every=int(kw.pop("qp_every")))
    return PlantConfig(**kw)


def measurement_inputs(m: Measurement) -> dict[str, float]:
    return {
        "com_x": m.com_pos[0], "com_y": m.com_pos[1], "com_z": m.com_pos[2],
        "com_vx": m.com_vel[0], "com_vy": m.com_vel[1], "com_vz": m.com_vel[2],
        "zmp_x": m.zmp[0], "zmp_y": m.zmp[1],
    }  # fmt: skip


def obstacle_inputs(obstacles) -> dict[str, Any]:
    if len(obstacles) > N_OBSTACLE_INPUTS:
        raise ValueError(f"at most {N_OBSTACLE_INPUTS} obstacles (the FMU's inputs), got {len(obstacles)}")
    vals: dict[str, Any] = {}
    for i in range(N_OBSTACLE_INPUTS):
        n = i + 1
        if i < len(obstacles):
            (cx, cy), (sx, sy, _) = obstacles[i]
            vals.update({f"obstacle{n}_active": True, f"obstacle{n}_x": cx, f"obstacle{n}_y": cy,
                         f"obstacle{n}_size_x": sx, f"obstacle{n}_size_y": sy})
        else:
            vals[f"obstacle{n}_active"] = False
    return vals


def references(out: dict[str, float]) -> TaskReferences:
    """Plant references from the FMU outputs (torso yaw: mean of the feet yaws)."""
    v = lambda p: [out[f"{p}_{a}"] for a in ("x", "y", "z")]  # noqa: E731
    dv = lambda p: [out[f"{p}_{a}"] for a in ("vx", "vy", "vz")]  # noqa: E731
    ly, ry = out["lfoot_ref_yaw"], out["rfoot_ref_yaw"]
    return TaskReferences(
        com_pos=v("com_ref"), com_vel=dv("com_ref"), com_acc=[out["com_ref_ax"], out["com_ref_ay"], out["com_ref_az"]],
        lfoot_pos=v("lfoot_ref"), lfoot_vel=dv("lfoot_ref"), lfoot_yaw=ly,
        rfoot_pos=v("rfoot_ref"), rfoot_vel=dv("rfoot_ref"), rfoot_yaw=ry,
        torso_yaw=0.5 * (ly + ry),
    )  # fmt: skip


def fmu_parameters(scenario: Scenario, mode: str, m0: Measurement, plan_file: str) -> dict[str, Any]:
    """FMU parameters: the scenario's walk and [params]; the initial feet and, unless the scenario
    sets it, the CoM height from the plant's initial measurement."""
    p: dict[str, Any] = {
        "nonconvex": mode == "nonconvex",
        "com_height": float(m0.com_pos[2]),
        "initial_left_foot_x": float(m0.lfoot_pos[0]), "initial_left_foot_y": float(m0.lfoot_pos[1]),
        "initial_right_foot_x": float(m0.rfoot_pos[0]), "initial_right_foot_y": float(m0.rfoot_pos[1]),
        "stride_x": scenario.stride_x, "stride_y": scenario.stride_y, "n_steps": scenario.n_steps,
        "first_swing_right": scenario.first_swing == "right", "plan_file": plan_file,
    }  # fmt: skip
    p.update(scenario.params)
    return p


def _ismpc_params(fmu_params: dict[str, Any]) -> ISMPCParams:
    names = set(ISMPCParams.__dataclass_fields__)
    return ISMPCParams(**{k: v for k, v in fmu_params.items() if k in names})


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
    plant_factory: Callable[[PlantConfig, Sequence[Any]], Any] | None = None,
) -> CosimRun:
    """Co-simulate ``scenario`` (``mode`` overrides the scenario's) and return the run.

    ``progress(t, duration)`` is called every sample. After a fall the run
    goes on for ``fall_grace_s`` (to show it) and stops if ``stop_on_fall``.
    ``plant_factory(config, obstacles)`` builds the plant (default :class:`HRP4Plant`; e.g.
    :class:`cosim.lip_plant.LIPPlant` for the ideal LIP).
    """
    if zmp_feedback not in ("reference", "measured"):
        raise ValueError(f"zmp_feedback: must be 'reference' or 'measured', got {zmp_feedback!r}")
    sc = scenario.with_mode(mode)
    mode = sc.mode
    fmu_file = ensure_fmu(fmu_path)
    wall0 = time.perf_counter()
    if plant_config is None:
        plant_config = plant_config_of(sc.plant)
    make_plant = HRP4Plant if plant_factory is None else plant_factory
    plant = make_plant(plant_config, ())  # obstacles placed below, once resolved
    m0 = plant.measure()
    with tempfile.TemporaryDirectory(prefix="ismpc_cosim_") as tmp:
        plan_file = ""
        if sc.footsteps is not None:
            plan_file = str(Path(tmp) / "plan.json")
            Path(plan_file).write_text(json.dumps(
                {"footsteps": [{"x": x, "y": y, "foot": f} for x, y, f in sc.footsteps],
                 "left_foot": [float(m0.lfoot_pos[0]), float(m0.lfoot_pos[1])],
                 "right_foot": [float(m0.rfoot_pos[0]), float(m0.rfoot_pos[1])]}))
        params_fmu = fmu_parameters(sc, mode, m0, plan_file)
        gp = _ismpc_params(params_fmu)
        plan = sc.plan(gp, tuple(m0.lfoot_pos[:2]), tuple(m0.rfoot_pos[:2]))
        obstacles = [(ob.resolved_center(plan), ob.size) for ob in sc.obstacles]
        if obstacles:
            plant = make_plant(plant_config, obstacles)
            m0 = plant.measure()
        fmu = FMUComponent(fmu_file, instance_name=f"ismpc_{sc.name}_{mode}")
        try:
            fmu.set(params_fmu)
            fmu.initialize(0.0)
            fmu.watch(OUTPUTS)
            fmu.set(obstacle_inputs(obstacles))
            return _loop(sc, mode, gp, plan, obstacles, plant, fmu, m0, progress, stop_on_fall, fall_grace_s,
                         wall0, fmu_file, zmp_feedback, com_feedback_gain)
        finally:
            fmu.close()


def _loop(sc, mode, gp, plan, obstacles, plant, fmu, m, progress, stop_on_fall, fall_grace_s, wall0, fmu_file,
          zmp_feedback, com_feedback_gain):
    h = gp.sampling_time
    eta = gp.eta
    n = int(round(sc.duration / h))
    pushes = {}
    for pu in sc.pushes:
        pushes.setdefault(int(round(pu.time / h)), []).append(pu)
    setup_s = time.perf_counter() - wall0
    loop0 = time.perf_counter()
    log = Recorder()
    footsteps: list[Footstep] = []
    fmu_s = plant_s = 0.0
    prev: dict[str, float] | None = None
    fall_time = None
    stop_at = n
    joint_limit = (0.0, "", None)  # largest joint-limit excess [rad], its DoF, when [s]
    for k in range(n):
        if k >= stop_at:
            break
        t = k * h
        for pu in pushes.get(k, ()):
            plant.apply_push(pu.force, pu.duration, pu.body)
        inputs = measurement_inputs(m)
        if zmp_feedback == "reference" and prev is not None:
            inputs["zmp_x"], inputs["zmp_y"] = prev["zmp_ref_x"], prev["zmp_ref_y"]
        if com_feedback_gain != 1.0 and prev is not None:
            g = com_feedback_gain
            for a in ("x", "y", "vx", "vy"):
                inputs[f"com_{a}"] = prev[f"com_ref_{a}"] + g * (inputs[f"com_{a}"] - prev[f"com_ref_{a}"])
        fmu.set(inputs)
        t0 = time.perf_counter()
        fmu.do_step(t, h)
        out = fmu.outputs()
        t1 = time.perf_counter()
        try:
            m_next = plant.step(references(out))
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
        if not plant.fallen:  # (until a fall, like the obstacle clearance)
            excess, dof = plant.joint_limit_violation()
            if excess > joint_limit[0]:
                joint_limit = (excess, dof, t + h)
        if prev is not None and prev["phase"] == 1 and out["phase"] == 0:  # a touch-down at t
            swing = "right" if prev["support_foot"] == 1 else "left"
            meas = m.rfoot_pos if swing == "right" else m.lfoot_pos
            footsteps.append(Footstep(t, prev["next_footstep_x"], prev["next_footstep_y"], swing,
                                      int(prev["used_region_kind"]), int(prev["fallback_qp"]),
                                      (float(meas[0]), float(meas[1])), prev["timing_adapted"] == 1))
        log.add({"t": t, **_measured_row(m), **out, **dcm_prediction_error(m_next, out, eta)})
        prev = out
        m = m_next
        if progress is not None:
            progress(t + h, sc.duration)
        if plant.fallen and fall_time is None:
            fall_time = next((e.time for e in plant.events if e.kind == "fall"), t + h)
            if stop_on_fall:
                stop_at = min(n, k + 1 + int(round(fall_grace_s / h)))
    wall = time.perf_counter() - loop0
    if fall_time is None and plant.fallen:  # the plant stopped the run (diverged) as it recorded the fall
        fall_time = next((e.time for e in plant.events if e.kind == "fall"), len(log) * h)
    fell = fall_time is not None
    return CosimRun(sc, mode, gp, plan, obstacles, log, list(plant.events), footsteps,
                    completed=(not fell) and len(log) == n, fell=fell, fall_time=fall_time,
                    extra={"zmp_feedback": zmp_feedback, "controller": plant.config.controller, "mass": plant.mass,
                           "joint_limit_violation": joint_limit},
                    wall_s=wall, setup_s=setup_s, fmu_s=fmu_s, plant_s=plant_s, fmu_path=Path(fmu_file))



def dcm_prediction_error(m_next: Measurement, out: dict[str, float], eta: float) -> dict[str, float]:
    """How far the plant's DCM x_u = c + c_dot / eta at the end of a sample is from the gait
    generator's LIP prediction for it (its CoM references, integrated one sample from the measured
    state) [m]: the plant-model mismatch of that sample (a push shows up here too)."""
    return {
        f"dcm_err_{a}": float(m_next.com_pos[i] + m_next.com_vel[i] / eta - out[f"com_ref_{a}"] - out[f"com_ref_v{a}"] / eta)
        for i, a in enumerate("xy")
    }


def _measured_row(m: Measurement) -> dict[str, float]:
    return {
        "com_x": m.com_pos[0], "com_y": m.com_pos[1], "com_z": m.com_pos[2],
        "com_vx": m.com_vel[0], "com_vy": m.com_vel[1],
        "zmp_x": m.zmp[0], "zmp_y": m.zmp[1],
        "lfoot_x": m.lfoot_pos[0], "lfoot_y": m.lfoot_pos[1], "lfoot_z": m.lfoot_pos[2],
        "rfoot_x": m.rfoot_pos[0], "rfoot_y": m.rfoot_pos[1], "rfoot_z": m.rfoot_pos[2],
        "contact_left": float(m.contact_left), "contact_right": float(m.contact_right),
        "base_z": m.base_pos[2],
    }  # fmt: skip


def finite_or_none(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)
